// cut.hpp — Cutting Cucumber (paper Table III): a knife's edge sinks into the cucumber where it presses harder
// than the flesh's resistance, and that resistance falls with the slicing speed along the blade. Declared here
// (not only in cut.cpp) so that tests and the cameras' appearance hook can read the cut and its texture.
//
// The cucumber is rigid in ODE, and the knife's blade passes through its geom (kCategoryTask, contact.hpp): the
// flesh under the edge is this task's force element on the tool (Task::tool_force), with the cut as its state.
// A cut (a kerf) lies in the plane across the axis where the blade first entered, at axial position s_k. Its
// cross-section (a disk of radius r) is split into N columns of width du = 2r/N across it; column i (at u_i)
// holds the height of its cut front w_f,i (from w_top,i = sqrt(r^2 - u_i^2) down to w_bot,i = -w_top,i; w up).
// The blade's edge is the +z face's middle line of the tool's box, along its y (urdf/tools/knife.urdf: the blade
// presses along +z, slices along y); at column i it is at height w_e,i. Per physics step, over the columns the edge crosses (Winkler
// foundation with a rigid-plastic yield):
//     e_i  = w_f,i - w_e,i                                    the edge's indentation ahead of the front   [m]
//     f_i  = clamp(k' e_i + c' v_in, 0, rho(v_t)) du          the flesh's push back on that column        [N]
//     rho(v_t) = (rho_slice + (rho_push - rho_slice) v0^2 / (v0^2 + v_t^2)) firmness / sharpness          [N/m]
//     F_n  = sum f_i,   along the cut plane's up, at the columns' force-weighted point of the edge
//     F_t  = -mu_k F_n tanh(v_t / 5 mm/s)                      the flesh's drag on the blade, along the edge
//     F_s  = -k_side (s_blade - s_k) min(1, depth / r)         the two halves holding the blade in its cut
// with v_t the edge's speed along itself (slicing), v_in its speed into the flesh. Each control period the
// front yields where the flesh cannot hold the edge: w_f,i <- min(w_f,i, w_e,i + rho/k'), and a column is cut
// through once the edge is within through_gap of its bottom (the edge has reached the board). Success
// "cut_through": every column of one cut through (criterion: the cut's fraction of the cross-section, 1);
// final once the knife has been off the cucumber and the board for release_s. A blade that enters farther
// than kerf_tolerance from an existing cut starts a new one. At the episode's end a failure is named:
// "no_contact" (the edge never pressed on the cucumber), "unstable_contact" (after the cut began the edge left
// it max_separations times, lifted by separation_height, or the blade started a second cut), "no_slicing"
// (pressed, but the mean slicing speed while pressing stayed under slicing_ok: a push cut needs rho_push), else
// "too_little_force" (sliced, but pressed less than the resistance).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "cucumber.hpp"
#include "tao/sim/task.hpp"

namespace tao::sim {

struct CutParams {
  std::string cucumber = "cucumber";  // the cucumber object's name
  std::string board = "board";        // the cutting board's ("" none): the knife on it counts as contact (c_t)
  int columns = 64;                   // N across the cross-section [-]
  double flesh_stiffness = 1.5e5;     // k': per metre of edge [N/m per m]: 6 kN/m over a 40 mm chord
  double flesh_damping = 500.0;       // c' [N s/m per m]
  double push_resistance = 650.0;     // rho_push: push cut, no slicing [N per m of edge] (26 N over 40 mm)
  double slice_resistance = 100.0;    // rho_slice: fast slicing (the friction floor) [N/m] (4 N over 40 mm)
  double slice_speed = 0.04;          // v0: where slicing has halved the excess resistance [m/s]
  double firmness = 1.0;              // the cucumber's: scales the resistance [-]
  double sharpness = 1.0;             // the knife's: divides the resistance [-]
  double blade_friction = 0.3;        // mu_k [-]
  double side_stiffness = 3000.0;     // k_side [N/m]
  double kerf_tolerance = 0.003;      // [m]
  double through_gap = 0.001;         // [m]
  double slicing_ok = 0.03;           // diagnosis: mean slicing speed while pressing [m/s]
  int max_separations = 3;            // diagnosis [-]
  double separation_height = 0.003;   // diagnosis [m]
  double release_s = 0.25;            // [s]
  double skin_rgb[3] = {46, 96, 38};  // texture colours [0..255]
  double cut_rgb[3] = {120, 150, 90};
};

struct Kerf {
  double s = 0;                // axial position [m, from the centre]
  std::vector<double> front;   // w_f,i [m]
  double area = 0;             // fraction of the cross-section cut through [-]
};

class CutTask final : public Task {
 public:
  CutTask();
  const char* name() const override { return "cut"; }
  bool configure(const TaskSpec& spec, std::string* err) override;
  bool build_object(int index, const ObjectSpec& spec, const Pose& pose, ObjectBuilder* b, std::string* err) override;
  bool begin(const Sim& sim, std::string* err) override;
  bool tool_force(const Sim& sim, Eigen::Vector3d* f_w, Eigen::Vector3d* p_w) const override;
  void update(const Sim& sim) override;
  void truth(std::vector<ObjectState>* objects) const override;
  void evaluate() override;
  void finish() override;
  void appearance(std::vector<ObjectAppearance>* out) const override;  // the cut on the skin (texture())

  const Cucumber& cucumber() const { return cuc_; }
  const CutParams& params() const { return p_; }
  const std::vector<Kerf>& kerfs() const { return kerfs_; }
  int deepest() const;                  // index of the kerf cut furthest (-1: none yet)
  double column_u(int i) const;         // u_i [m]
  double column_top(int i) const;       // w_top,i [m]
  double resistance(double v_t) const;  // rho(v_t) [N/m]
  // The force element of the last period (post-step state): on the tool [N, world], the edge's normal force
  // [N], the slicing speed [m/s].
  const Eigen::Vector3d& force() const { return force_; }
  double normal_force() const { return f_n_; }
  double slicing_speed() const { return v_t_; }
  bool engaged() const { return f_n_ > 0; }
  int separations() const { return separations_; }
  // The side of the cucumber as rgb8 (SkinTexture layout): skin, the cut showing where the surface is cut.
  void texture(SkinTexture* t) const;

 private:
  struct Engagement;
  void engage(Engagement* g) const;  // from the blade geom's state now

  CutParams p_;
  Cucumber cuc_;
  dGeomID blade_ = nullptr;
  int board_ = -1;
  double dt_ = 1e-3, du_ = 0;
  std::vector<Kerf> kerfs_;
  Eigen::Vector3d force_ = Eigen::Vector3d::Zero();
  double f_n_ = 0, v_t_ = 0;
  // Diagnosis
  bool ever_engaged_ = false, through_ = false, separated_ = true;
  double t_engaged_ = 0, slice_path_ = 0, force_time_ = 0;
  int separations_ = 0;
  int64_t periods_off_ = 0;
};

}  // namespace tao::sim
