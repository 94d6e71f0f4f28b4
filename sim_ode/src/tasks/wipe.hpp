// wipe.hpp — Wiping Whiteboard Marks (paper Table III): marker ink on a board's cells, worn off by the eraser's
// pad with an Archard-like law. Declared here (not only in wipe.cpp) so that tests and the renderer's
// appearance hook (CONTRACTS.md section 8) can read the ink grid and its texture.
//
// Board: a fixed box object of the scene ([task.params] board = its name); its top face (+z of the object frame)
// carries a grid of square cells of side `cell`. Target marks: strokes (segments with a width) in the board frame;
// a cell whose centre lies on a stroke starts with ink 1, every other cell with 0.
// Wear, per control period and cell c under the eraser's pad (a box geom of the tool touching the board):
//     d_c  = penetration of the pad's face below the board's surface above the cell centre   [m]
//     p_c  = F_n d_c / (A_cell sum_j d_j)   (Winkler: pressure proportional to the local compression, summing
//            to the measured normal force F_n of the tool-board contacts)                    [Pa]
//     ds_c = |v_t| dt   (sliding distance of the pad's material point over the cell)          [m]
//     ink_c -= max(p_c - p_0, 0) ds_c / W                                                      (clamped at 0)
// i.e. the removed ink is proportional to (pressure above a threshold) x sliding distance, Archard's law
// (wear volume = k F_n s / H) with a threshold p_0 below which the felt slides over the dry ink film.
// A cell is clean at ink <= clean_below. Success "wiped": clean area >= success_area of the target area (final
// once the eraser has left the board for release_s). At the episode's end the failure is diagnosed from how the
// eraser moved over the target marks after its first touch: "no_contact" (never touched), "lost_contact" (more
// than lost_contact_fraction of its path over the marks was in the air, below hover_height), "missed_marks"
// (touched the board, never over the marks), "insufficient_pressure" (its mean pressure while sliding over the
// marks was under pressure_ok), else "incomplete" (pressure and contact fine, too few strokes).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "tao/sim/task.hpp"

namespace tao::sim {

struct WipeParams {
  std::string board = "board";        // the board object's name
  double cell = 0.004;                // cell side [m]
  std::vector<double> marks;          // rows x0, y0, x1, y1, width [m], board frame (top face centre)
  double marks_offset[2] = {0, 0};    // added to every mark [m] (the ID randomisation moves them)
  double wear_work = 150.0;           // W: (p - p_0) x sliding distance that removes a full layer [Pa m = N/m]
  double pressure_threshold = 500.0;  // p_0 [Pa]
  double clean_below = 0.1;           // a cell is clean at this ink or less [-]
  double success_area = 0.95;         // clean fraction of the target area for success [-]
  double pressure_ok = 1000.0;        // diagnosis: mean wiping pressure below this is "insufficient" [Pa]
  double lost_contact_fraction = 0.25;  // diagnosis: path over the marks in the air above this is "lost" [-]
  double hover_height = 0.03;         // diagnosis: the pad below this over the board counts as wiping motion [m]
  double release_s = 0.25;            // success becomes final after this long without board contact [s]
  double ink_rgb[3] = {30, 60, 200};  // marker colour for the texture [0..255]
  double board_rgb[3] = {245, 245, 240};
};

class WipeTask final : public Task {
 public:
  WipeTask();
  const char* name() const override { return "wipe"; }
  bool configure(const TaskSpec& spec, std::string* err) override;
  bool build_object(int index, const ObjectSpec& spec, const Pose& pose, ObjectBuilder* b, std::string* err) override;
  bool begin(const Sim& sim, std::string* err) override;
  void update(const Sim& sim) override;
  void truth(std::vector<ObjectState>* objects) const override;
  void evaluate() override;
  void finish() override;
  // The board's top face shows the ink: texture() on the board's +z face, every rendered frame.
  void appearance(std::vector<ObjectAppearance>* out) const override;

  // The ink grid: nx x ny cells, row-major (ix + nx iy), cell (0, 0) at the board's (-x, -y) corner.
  int nx() const { return nx_; }
  int ny() const { return ny_; }
  const std::vector<double>& ink() const { return ink_; }
  const std::vector<uint8_t>& target() const { return target_; }  // 1 = a target mark's cell
  double clean_fraction() const;  // clean target area / target area [-]
  double ink_left() const;        // remaining target ink / initial [-]
  int board_index() const { return board_; }
  // The board's top face as an RGB texture (nx x ny, rgb8, row-major from cell row 0): board colour blended to
  // the marker colour by each cell's ink. What the renderer maps onto the board (CONTRACTS.md section 8).
  void texture(std::vector<uint8_t>* rgb) const;
  // Diagnosis accumulators (after the first touch), exposed for tests: path over the marks in contact / in the
  // air [m], the pressure-weighted path in contact [Pa m].
  double path_contact() const { return s_contact_; }
  double path_air() const { return s_air_; }
  double mean_pressure() const { return s_contact_ > 0 ? ps_contact_ / s_contact_ : 0.0; }

 private:
  void decide(TaskOutcome::Status status, const char* code, const std::string& reason, bool final);

  struct Under {  // a cell under the pad this period
    size_t index;
    double d;           // the pad's compression there [m]
    Eigen::Vector3d q;  // the pad's point over it, world
  };
  std::vector<Under> under_;  // reused: nothing allocated per period after the first contacts

  WipeParams p_;
  int board_ = -1;
  Pose T_world_board_ = Pose::Identity();
  Eigen::Vector3d size_ = Eigen::Vector3d::Zero();
  int nx_ = 0, ny_ = 0;
  std::vector<double> ink_;
  std::vector<uint8_t> target_;
  double target_cells_ = 0, ink0_ = 0;
  double target_box_[4] = {0, 0, 0, 0};  // initial target bbox, board frame [m]
  double dt_ = 1e-3;
  // Diagnosis and state
  bool touched_ = false, wiped_ = false;
  double s_contact_ = 0, s_air_ = 0, ps_contact_ = 0;
  int64_t periods_off_ = 0;  // control periods since the eraser last touched the board
  double clean_ = 0;
};

}  // namespace tao::sim
