// wipe.cpp — Wiping Whiteboard Marks: ink cells on a board worn off by the eraser (model: wipe.hpp).
#include "wipe.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "tao/sim/sim.hpp"
#include "tasks.hpp"

namespace tao::sim {

namespace {
// Distance from point p to the segment a-b (2-D) [m].
double segment_distance(double px, double py, double ax, double ay, double bx, double by) {
  const double ux = bx - ax, uy = by - ay;
  const double L2 = ux * ux + uy * uy;
  const double t = L2 > 0 ? std::clamp(((px - ax) * ux + (py - ay) * uy) / L2, 0.0, 1.0) : 0.0;
  return std::hypot(px - ax - t * ux, py - ay - t * uy);
}
Eigen::Vector3d vec3(const dReal* v) { return Eigen::Vector3d(v[0], v[1], v[2]); }
}  // namespace

WipeTask::WipeTask() { outcome_.criterion = "target mark area wiped clean [-]"; }

bool WipeTask::configure(const TaskSpec& spec, std::string* err) {
  TaskParams r(spec, err);
  r.text("board", &p_.board);
  r.number("cell", &p_.cell, 1e-4, 0.05);
  r.rows("marks", 5, &p_.marks);
  r.numbers("marks_offset", 2, p_.marks_offset, -1.0, 1.0);
  r.number("wear_work", &p_.wear_work, 1e-3, 1e6);
  r.number("pressure_threshold", &p_.pressure_threshold, 0.0, 1e6);
  r.number("clean_below", &p_.clean_below, 0.0, 1.0);
  r.number("success_area", &p_.success_area, 0.0, 1.0);
  r.number("pressure_ok", &p_.pressure_ok, 0.0, 1e6);
  r.number("lost_contact_fraction", &p_.lost_contact_fraction, 0.0, 1.0);
  r.number("hover_height", &p_.hover_height, 0.0, 1.0);
  r.number("release_s", &p_.release_s, 0.0, 100.0);
  r.numbers("ink_rgb", 3, p_.ink_rgb, 0.0, 255.0);
  r.numbers("board_rgb", 3, p_.board_rgb, 0.0, 255.0);
  if (!r.done()) return false;
  for (size_t i = 4; i < p_.marks.size(); i += 5)
    if (!(p_.marks[i] > 0)) {
      if (err) *err = "task.params.marks[" + std::to_string(i / 5) + "]: width must be positive";
      return false;
    }
  if (p_.marks.empty()) {
    if (err) *err = "task.params.marks: the wipe task needs at least one mark [x0, y0, x1, y1, width]";
    return false;
  }
  return true;
}

bool WipeTask::build_object(int, const ObjectSpec& spec, const Pose&, ObjectBuilder*, std::string* err) {
  if (err) *err = "object '" + spec.name + "': the wipe task builds no objects (its board is a fixed box)";
  return false;
}

bool WipeTask::begin(const Sim& sim, std::string* err) {
  board_ = sim.object_index(p_.board);
  if (board_ < 0) {
    if (err) *err = "wipe: no object named '" + p_.board + "' (task.params.board)";
    return false;
  }
  const ObjectSpec& b = sim.scene().objects[static_cast<size_t>(board_)];
  if (b.kind != ObjectKind::kBox || !b.fixed) {
    if (err) *err = "wipe: the board '" + b.name + "' must be a fixed box";
    return false;
  }
  T_world_board_ = sim.objects()[static_cast<size_t>(board_)].pose;
  size_ = b.size;
  dt_ = sim.scene().dt_control;
  nx_ = std::max(1, static_cast<int>(std::floor(size_.x() / p_.cell)));
  ny_ = std::max(1, static_cast<int>(std::floor(size_.y() / p_.cell)));
  ink_.assign(static_cast<size_t>(nx_ * ny_), 0.0);
  target_.assign(ink_.size(), 0);
  target_box_[0] = target_box_[1] = HUGE_VAL;
  target_box_[2] = target_box_[3] = -HUGE_VAL;
  for (int iy = 0; iy < ny_; ++iy)
    for (int ix = 0; ix < nx_; ++ix) {
      const double x = (ix + 0.5) * p_.cell - 0.5 * nx_ * p_.cell, y = (iy + 0.5) * p_.cell - 0.5 * ny_ * p_.cell;
      bool on = false;
      for (size_t m = 0; m + 4 < p_.marks.size(); m += 5) {
        const double* k = &p_.marks[m];
        const double ox = p_.marks_offset[0], oy = p_.marks_offset[1];
        on = on || segment_distance(x, y, k[0] + ox, k[1] + oy, k[2] + ox, k[3] + oy) <= 0.5 * k[4];
      }
      if (!on) continue;
      const size_t c = static_cast<size_t>(ix + nx_ * iy);
      target_[c] = 1;
      ink_[c] = 1.0;
      target_box_[0] = std::min(target_box_[0], x - 0.5 * p_.cell);
      target_box_[1] = std::min(target_box_[1], y - 0.5 * p_.cell);
      target_box_[2] = std::max(target_box_[2], x + 0.5 * p_.cell);
      target_box_[3] = std::max(target_box_[3], y + 0.5 * p_.cell);
    }
  target_cells_ = 0;
  for (uint8_t t : target_) target_cells_ += t;
  ink0_ = target_cells_;
  if (target_cells_ == 0) {
    if (err) *err = "wipe: no mark lies on the board '" + b.name + "' (task.params.marks)";
    return false;
  }
  outcome_.threshold = p_.success_area;
  return true;
}

namespace {
// A box geom's face turned to a plane of normal n: its centre, outward normal m, and the two in-face axes.
struct Face {
  Eigen::Vector3d centre, box_centre, m, u, v;  // world
  double half_u = 0, half_v = 0, half_depth = 0;
  Eigen::Matrix3d R;
  int ax = 0, a1 = 1, a2 = 2;
};
Face face_towards(dGeomID g, const Eigen::Vector3d& n) {
  Face f;
  f.box_centre = vec3(dGeomGetPosition(g));
  const dReal* Rg = dGeomGetRotation(g);  // 3x4 row-major
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) f.R(a, b) = Rg[4 * a + b];
  dVector3 Ld;
  dGeomBoxGetLengths(g, Ld);
  for (int a = 1; a < 3; ++a)
    if (std::fabs(f.R.col(a).dot(n)) > std::fabs(f.R.col(f.ax).dot(n))) f.ax = a;
  f.a1 = (f.ax + 1) % 3;
  f.a2 = (f.ax + 2) % 3;
  f.m = (f.R.col(f.ax).dot(n) > 0 ? -1.0 : 1.0) * f.R.col(f.ax);
  f.half_depth = 0.5 * Ld[f.ax];
  f.centre = f.box_centre + f.half_depth * f.m;
  f.u = f.R.col(f.a1);
  f.v = f.R.col(f.a2);
  f.half_u = 0.5 * Ld[f.a1];
  f.half_v = 0.5 * Ld[f.a2];
  return f;
}
// The tool's pad: its first box geom (the eraser's block; the stem is a cylinder).
dGeomID tool_pad(const Model& model) {
  for (dGeomID g : model.geoms())
    if (model.is_tool_geom(g) && dGeomGetClass(g) == dBoxClass) return g;
  return nullptr;
}
}  // namespace

void WipeTask::update(const Sim& sim) {
  // The tool-board contacts of the period's (last) physics step. F_n: the normal force the board takes.
  const Contacts& cs = sim.contacts();
  const Eigen::Vector3d n = T_world_board_.linear().col(2);  // the board's top normal, world
  const Eigen::Vector3d top = T_world_board_ * Eigen::Vector3d(0, 0, 0.5 * size_.z());
  double f_n = 0;
  bool pad_touches = false;
  contact_ = false;
  const dGeomID pad = sim.has_robot() ? tool_pad(sim.model()) : nullptr;
  for (size_t i = 0; i < cs.size(); ++i) {
    const ContactPoint c = cs.point(i);
    const bool tool1 = c.object1 < 0 && c.object2 == board_, tool2 = c.object2 < 0 && c.object1 == board_;
    if (!tool1 && !tool2) continue;
    contact_ = true;
    f_n += (tool1 ? c.force : Eigen::Vector3d(-c.force)).dot(n);  // the board pushes the tool up: + when pressing
    pad_touches = pad_touches || (tool1 ? c.g1 : c.g2) == pad;
  }
  touched_ = touched_ || (contact_ && f_n > 0);
  periods_off_ = contact_ ? 0 : periods_off_ + 1;
  if (!pad) return;
  const Face f = face_towards(pad, n);
  const double mn = f.m.dot(n);
  const dBodyID body = dGeomGetBody(pad);
  double loaded_area = 0;
  if (pad_touches && f_n > 0 && mn < -1e-6) {
    // The cells the face's corners can cover (board frame), then the Winkler pad over them: the face's
    // compression d_c above each cell centre, pressure p_c = F_n d_c / (A sum d).
    double lo[2] = {HUGE_VAL, HUGE_VAL}, hi[2] = {-HUGE_VAL, -HUGE_VAL};
    for (int corner = 0; corner < 4; ++corner) {
      const Eigen::Vector3d w = f.centre + ((corner & 1) ? f.half_u : -f.half_u) * f.u + ((corner & 2) ? f.half_v : -f.half_v) * f.v;
      const Eigen::Vector3d bl = T_world_board_.inverse() * w;
      for (int k = 0; k < 2; ++k) {
        lo[k] = std::min(lo[k], bl[k]);
        hi[k] = std::max(hi[k], bl[k]);
      }
    }
    const double ox = 0.5 * nx_ * p_.cell, oy = 0.5 * ny_ * p_.cell;
    const int ix0 = std::max(0, static_cast<int>(std::floor((lo[0] + ox) / p_.cell)));
    const int ix1 = std::min(nx_ - 1, static_cast<int>(std::floor((hi[0] + ox) / p_.cell)));
    const int iy0 = std::max(0, static_cast<int>(std::floor((lo[1] + oy) / p_.cell)));
    const int iy1 = std::min(ny_ - 1, static_cast<int>(std::floor((hi[1] + oy) / p_.cell)));
    under_.clear();
    double dsum = 0;
    for (int iy = iy0; iy <= iy1; ++iy)
      for (int ix = ix0; ix <= ix1; ++ix) {
        const Eigen::Vector3d pc = T_world_board_ * Eigen::Vector3d((ix + 0.5) * p_.cell - ox, (iy + 0.5) * p_.cell - oy, 0.5 * size_.z());
        const double t = f.m.dot(f.centre - pc) / mn;  // height of the face above the surface at this cell
        if (t >= 0) continue;
        const Eigen::Vector3d q = pc + t * n;  // the face's point over the cell
        const Eigen::Vector3d d = q - f.centre;
        if (std::fabs(d.dot(f.u)) > f.half_u || std::fabs(d.dot(f.v)) > f.half_v) continue;
        under_.push_back(Under{static_cast<size_t>(ix + nx_ * iy), -t, q});
        dsum += -t;
      }
    const double area = p_.cell * p_.cell;
    loaded_area = static_cast<double>(under_.size()) * area;
    if (dsum > 0)
      for (const Under& u : under_) {
        if (!target_[u.index] || ink_[u.index] <= 0) continue;
        const double p = f_n * u.d / (area * dsum);
        dVector3 v;
        dBodyGetPointVel(body, u.q.x(), u.q.y(), u.q.z(), v);
        const Eigen::Vector3d vw = vec3(v);
        const double ds = (vw - vw.dot(n) * n).norm() * dt_;
        ink_[u.index] = std::max(0.0, ink_[u.index] - std::max(p - p_.pressure_threshold, 0.0) * ds / p_.wear_work);
      }
  }
  if (!touched_) return;
  // Diagnosis: the pad's path over the target marks (its footprint overlapping their box), in contact (with the
  // mean pressure over its loaded area) or in the air below hover_height.
  const Eigen::Vector3d bl = T_world_board_.inverse() * f.centre;
  const double reach = std::max(f.half_u, f.half_v);
  const bool over = bl.x() + reach >= target_box_[0] && bl.x() - reach <= target_box_[2] && bl.y() + reach >= target_box_[1] &&
                    bl.y() - reach <= target_box_[3];
  if (!over) return;
  dVector3 v;
  dBodyGetPointVel(body, f.centre.x(), f.centre.y(), f.centre.z(), v);
  const Eigen::Vector3d vw = vec3(v);
  const double ds = (vw - vw.dot(n) * n).norm() * dt_;
  if (contact_ && f_n > 0 && loaded_area > 0) {
    s_contact_ += ds;
    ps_contact_ += ds * f_n / loaded_area;
  } else if (!contact_ && (f.centre - top).dot(n) < p_.hover_height) {
    s_air_ += ds;
  }
}

double WipeTask::clean_fraction() const {
  double clean = 0;
  for (size_t c = 0; c < ink_.size(); ++c) clean += (target_[c] && ink_[c] <= p_.clean_below) ? 1.0 : 0.0;
  return target_cells_ > 0 ? clean / target_cells_ : 0.0;
}

double WipeTask::ink_left() const {
  double left = 0;
  for (size_t c = 0; c < ink_.size(); ++c) left += target_[c] ? ink_[c] : 0.0;
  return ink0_ > 0 ? left / ink0_ : 0.0;
}

void WipeTask::truth(std::vector<ObjectState>* objects) const {
  if (board_ < 0) return;
  ObjectState& s = (*objects)[static_cast<size_t>(board_)];
  s.ink_left = ink_left();
  double box[4] = {HUGE_VAL, HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
  for (int iy = 0; iy < ny_; ++iy)
    for (int ix = 0; ix < nx_; ++ix) {
      const size_t c = static_cast<size_t>(ix + nx_ * iy);
      if (!target_[c] || ink_[c] <= p_.clean_below) continue;
      const double x = ix * p_.cell - 0.5 * nx_ * p_.cell, y = iy * p_.cell - 0.5 * ny_ * p_.cell;
      box[0] = std::min(box[0], x);
      box[1] = std::min(box[1], y);
      box[2] = std::max(box[2], x + p_.cell);
      box[3] = std::max(box[3], y + p_.cell);
    }
  for (int k = 0; k < 4; ++k) s.ink_box[k] = box[0] <= box[2] ? box[k] : 0.0;
}

void WipeTask::evaluate() {
  if (board_ < 0) return;
  clean_ = clean_fraction();
  outcome_.value = clean_;
  if (!wiped_ && clean_ >= p_.success_area) {
    wiped_ = true;
    std::ostringstream msg;
    msg << p_.board << ": wiped (" << clean_ * 100 << " % of the mark area clean)";
    decide(TaskOutcome::Status::kSuccess, "wiped", msg.str(), false);
  }
  if (wiped_ && !outcome_.final && periods_off_ * dt_ >= p_.release_s) outcome_.final = true;  // eraser lifted off
}

void WipeTask::finish() {
  if (board_ < 0) return;
  outcome_.final = true;
  if (wiped_) return;
  const double over = s_contact_ + s_air_;
  const double p_mean = mean_pressure();
  const char* code = "incomplete";
  std::ostringstream why;
  if (!touched_) {
    code = "no_contact";
    why << "the eraser never touched the board";
  } else if (over > 0 && s_air_ > p_.lost_contact_fraction * over) {
    code = "lost_contact";
    why << "the eraser was off the board for " << 100 * s_air_ / over << " % of its path over the marks";
  } else if (s_contact_ <= 0) {
    code = "missed_marks";
    why << "the eraser never wiped over the marks";
  } else if (p_mean < p_.pressure_ok) {
    code = "insufficient_pressure";
    why << "mean wiping pressure " << p_mean << " Pa < " << p_.pressure_ok << " Pa";
  } else {
    why << "too few strokes (" << s_contact_ * 100 << " cm over the marks at " << p_mean << " Pa)";
  }
  std::ostringstream msg;
  msg << p_.board << ": " << code << ", " << clean_ * 100 << " % of the mark area clean: " << why.str();
  decide(TaskOutcome::Status::kFailure, code, msg.str(), true);
}

void WipeTask::decide(TaskOutcome::Status status, const char* code, const std::string& reason, bool final) {
  outcome_.status = status;
  outcome_.code = code;
  outcome_.reason = reason;
  outcome_.final = final;
}

void WipeTask::texture(std::vector<uint8_t>* rgb) const {
  rgb->resize(static_cast<size_t>(3 * nx_ * ny_));
  for (size_t c = 0; c < ink_.size(); ++c)
    for (int k = 0; k < 3; ++k) {
      const double a = std::clamp(ink_[c], 0.0, 1.0);
      (*rgb)[3 * c + static_cast<size_t>(k)] = static_cast<uint8_t>(std::lround((1 - a) * p_.board_rgb[k] + a * p_.ink_rgb[k]));
    }
}

void WipeTask::appearance(std::vector<ObjectAppearance>* out) const {
  if (board_ < 0) return;
  // The grid's cells tile the face (cell col ix along +x from -x/2, row iy along +y from -y/2: the hook's kTop
  // layout); where the board is not a whole number of cells long, the texture stretches by under one cell.
  ObjectAppearance a;
  a.object = board_;
  a.surface = ObjectAppearance::Surface::kTop;
  a.width = nx_;
  a.height = ny_;
  texture(&a.rgb);
  out->push_back(std::move(a));
}

std::unique_ptr<Task> make_wipe_task() { return std::make_unique<WipeTask>(); }

}  // namespace tao::sim
