// peel.hpp — Peeling Cucumber (paper Table III): a strip of skin comes off where the peeler's blade slides along
// the cucumber pressing with a normal force inside a band. Declared here (not only in peel.cpp) so that tests and
// the cameras' appearance hook (CONTRACTS.md section 8) can read the peeled strips and their texture.
//
// The cucumber (cucumber.hpp) is rigid; its skin and flesh under the blade are the ODE contact's spring-damper
// (material "cucumber": ~1 mm at 6 N). Per control period, from the contacts of the robot with the cucumber:
//     F_n  = sum of the contact forces on the tool along the cucumber's outward radial direction   [N]
//     s    = the contacts' axial position (force-weighted, from the centre)                         [m]
//     v_s  = the blade's velocity along the axis at that point                                       [m/s]
//     peeling  <=>  F_lo <= F_n <= F_hi  and  |v_s| >= v_min
// A strip (a run) starts when the blade begins peeling and grows over the axial interval the blade sweeps while
// it peels in one direction; it breaks when the blade stops peeling for longer than break_s (lifted off or too
// light, dug in, stalled) or turns back. The peeled intervals are kept (the union: how much skin came off);
// the criterion is the longest single strip. Success "peeled": longest > success_fraction x length (final once
// the blade has left the cucumber for release_s). At the episode's end a failure is named by where the blade's
// path along the cucumber after its first touch mostly went: below the band (too light, or in the air within
// hover_height of the skin) "missed_surface", above it "dug_in", inside it (the strokes were right but short or
// broken) "short_peel"; never touched: "missed_surface".
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "cucumber.hpp"
#include "tao/sim/task.hpp"

namespace tao::sim {

struct PeelParams {
  std::string cucumber = "cucumber";      // the cucumber object's name
  double force_band[2] = {2.0, 9.0};      // [F_lo, F_hi]: the normal force that lifts a strip [N]
  double min_speed = 0.01;                // v_min along the axis [m/s]
  double break_s = 0.05;                  // a strip survives this long out of the band [s]
  double success_fraction = 0.5;          // longest strip > this x the cucumber's length [-]
  double hover_height = 0.03;             // diagnosis: the blade this close to the skin counts as stroking [m]
  double strip_width = 0.016;             // the strip's width across the skin (texture) [m]
  double release_s = 0.25;                // success becomes final after this long without contact [s]
  double skin_rgb[3] = {46, 96, 38};      // texture colours [0..255]
  double flesh_rgb[3] = {196, 222, 150};
};

struct PeelStrip {
  double s_lo = 0, s_hi = 0;  // axial interval [m, from the centre]
  double angle = 0;           // around the axis, object frame [rad] (where on the skin)
  double length() const { return s_hi - s_lo; }
};

class PeelTask final : public Task {
 public:
  PeelTask();
  const char* name() const override { return "peel"; }
  bool configure(const TaskSpec& spec, std::string* err) override;
  bool build_object(int index, const ObjectSpec& spec, const Pose& pose, ObjectBuilder* b, std::string* err) override;
  bool begin(const Sim& sim, std::string* err) override;
  void update(const Sim& sim) override;
  void truth(std::vector<ObjectState>* objects) const override;
  void evaluate() override;
  void finish() override;
  void appearance(std::vector<ObjectAppearance>* out) const override;  // the strips on the skin (texture())

  const Cucumber& cucumber() const { return cuc_; }
  const PeelParams& params() const { return p_; }
  // The finished strips and the one being peeled (if any).
  const std::vector<PeelStrip>& strips() const { return strips_; }
  bool peeling() const { return active_; }
  double longest() const;          // [m]
  double removed_fraction() const;  // union of the strips' intervals / length [-]
  double normal_force() const { return f_n_; }  // F_n of the last period [N]
  // Diagnosis accumulators (after the first touch): the blade's path along the cucumber [m] below / inside /
  // above the band.
  double path_light() const { return path_[0]; }
  double path_band() const { return path_[1]; }
  double path_hard() const { return path_[2]; }
  // The side of the cucumber as rgb8 (SkinTexture layout): skin, with the strips' flesh showing. What the
  // cameras' appearance hook maps onto the cucumber (CONTRACTS.md section 8, kSide).
  void texture(SkinTexture* t) const;

 private:
  void close_strip();

  PeelParams p_;
  Cucumber cuc_;
  double dt_ = 1e-3;
  std::vector<PeelStrip> strips_;  // finished ones
  PeelStrip run_;                  // the strip being peeled
  bool active_ = false;
  int run_dir_ = 0;                // +1 / -1: the direction along the axis it is peeled in
  double since_ok_ = 0;            // [s] since the blade last peeled (within a strip)
  double f_n_ = 0;
  bool touched_ = false, peeled_ = false;
  double path_[3] = {0, 0, 0};
  int64_t periods_off_ = 0;
};

}  // namespace tao::sim
