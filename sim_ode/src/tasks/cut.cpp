// cut.cpp — Cutting Cucumber: the knife's edge in the flesh as a force element and the cut as its state
// (model: cut.hpp).
#include "cut.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "tao/sim/sim.hpp"
#include "tasks.hpp"

namespace tao::sim {

namespace {
constexpr int kMaxKerfs = 16;          // cuts kept (each a separate slice position)
constexpr double kSlipSpeed = 0.005;   // [m/s] the drag's tanh: Coulomb-like above, smooth through zero
constexpr double kCutBegun = 0.05;     // [-] a cut with this much of the section through has begun
}  // namespace

// What the edge does to the cucumber now (from the bodies' state): computed alike for the force element (at a
// step's start) and the plastic update (after the step).
struct CutTask::Engagement {
  bool over = false;            // the edge crosses the cross-section within the cucumber's length
  int kerf = -1;                // the cut the blade is in (-1: none)
  double s_blade = 0;           // the edge's axial position at the section's centre [m]
  double w_centre = 0;          // the edge's height there [m]
  bool below_top = false;       // some column's edge point is under the skin's top
  double depth = 0;             // deepest the edge is under the top [m]
  std::vector<double> w_edge;   // per column: the edge's height, NaN where it does not cross
  double f_n = 0;               // [N]
  double rho = 0;               // [N/m]
  double v_t = 0, v_in = 0;     // [m/s]
  Eigen::Vector3d at = Eigen::Vector3d::Zero(), force = Eigen::Vector3d::Zero();  // world
};

CutTask::CutTask() { outcome_.criterion = "cross-section cut through [-]"; }

bool CutTask::configure(const TaskSpec& spec, std::string* err) {
  TaskParams r(spec, err);
  double columns = p_.columns, seps = p_.max_separations;
  r.text("cucumber", &p_.cucumber);
  r.text("board", &p_.board);
  r.number("columns", &columns, 4, 1024);
  r.number("flesh_stiffness", &p_.flesh_stiffness, 1.0, 1e9);
  r.number("flesh_damping", &p_.flesh_damping, 0.0, 1e7);
  r.number("push_resistance", &p_.push_resistance, 0.0, 1e6);
  r.number("slice_resistance", &p_.slice_resistance, 0.0, 1e6);
  r.number("slice_speed", &p_.slice_speed, 1e-6, 10.0);
  r.number("firmness", &p_.firmness, 1e-3, 1e3);
  r.number("sharpness", &p_.sharpness, 1e-3, 1e3);
  r.number("blade_friction", &p_.blade_friction, 0.0, 10.0);
  r.number("side_stiffness", &p_.side_stiffness, 0.0, 1e7);
  r.number("kerf_tolerance", &p_.kerf_tolerance, 1e-5, 0.1);
  r.number("through_gap", &p_.through_gap, 0.0, 0.1);
  r.number("slicing_ok", &p_.slicing_ok, 0.0, 10.0);
  r.number("max_separations", &seps, 1, 1e6);
  r.number("separation_height", &p_.separation_height, 0.0, 1.0);
  r.number("release_s", &p_.release_s, 0.0, 100.0);
  r.numbers("skin_rgb", 3, p_.skin_rgb, 0.0, 255.0);
  r.numbers("cut_rgb", 3, p_.cut_rgb, 0.0, 255.0);
  if (!r.done()) return false;
  p_.columns = static_cast<int>(columns);
  p_.max_separations = static_cast<int>(seps);
  if (!(p_.slice_resistance <= p_.push_resistance)) {
    if (err) *err = "task.params.slice_resistance: must not exceed push_resistance (slicing lowers the resistance)";
    return false;
  }
  return true;
}

bool CutTask::build_object(int index, const ObjectSpec& spec, const Pose& pose, ObjectBuilder* b, std::string* err) {
  return cuc_.build(index, spec, pose, b, true, "cut", err);  // the blade passes through its geom
}

bool CutTask::begin(const Sim& sim, std::string* err) {
  if (cuc_.index < 0 || cuc_.name != p_.cucumber) {
    if (err) *err = "cut: no cucumber named '" + p_.cucumber + "' (task.params.cucumber)";
    return false;
  }
  blade_ = sim.has_robot() ? tool_box_geom(sim.model()) : nullptr;
  if (sim.has_robot() && !blade_) {
    if (err) *err = "cut: the robot's tool has no blade (a box geom: urdf/tools/knife.urdf)";
    return false;
  }
  // The blade enters the cucumber: ODE must not push it out (its reaction is this task's force element).
  if (blade_) dGeomSetCollideBits(blade_, dGeomGetCollideBits(blade_) & ~kCategoryTask);
  board_ = p_.board.empty() ? -1 : sim.object_index(p_.board);
  if (!p_.board.empty() && board_ < 0) {
    if (err) *err = "cut: no object named '" + p_.board + "' (task.params.board)";
    return false;
  }
  dt_ = sim.scene().dt_control;
  du_ = 2 * cuc_.radius / p_.columns;
  outcome_.threshold = 1.0;
  return true;
}

double CutTask::column_u(int i) const { return -cuc_.radius + (i + 0.5) * du_; }

double CutTask::column_top(int i) const {
  const double u = column_u(i);
  return std::sqrt(std::max(0.0, cuc_.radius * cuc_.radius - u * u));
}

double CutTask::resistance(double v_t) const {
  const double v0 = p_.slice_speed;
  return (p_.slice_resistance + (p_.push_resistance - p_.slice_resistance) * v0 * v0 / (v0 * v0 + v_t * v_t)) *
         p_.firmness / p_.sharpness;
}

int CutTask::deepest() const {
  int best = -1;
  for (size_t k = 0; k < kerfs_.size(); ++k)
    if (best < 0 || kerfs_[k].area > kerfs_[static_cast<size_t>(best)].area) best = static_cast<int>(k);
  return best;
}

void CutTask::engage(Engagement* g) const {
  g->w_edge.assign(static_cast<size_t>(p_.columns), NAN);
  if (!blade_) return;
  // The edge: the blade box's +z face, its middle line along the box's y (world; urdf/tools/knife.urdf).
  dVector3 L;
  dGeomBoxGetLengths(blade_, L);
  const dReal* R = dGeomGetRotation(blade_);
  const Eigen::Vector3d c = vec3(dGeomGetPosition(blade_)), by(R[1], R[5], R[9]), bz(R[2], R[6], R[10]);
  const Eigen::Vector3d e0 = c + 0.5 * L[2] * bz - 0.5 * L[1] * by, e1 = c + 0.5 * L[2] * bz + 0.5 * L[1] * by;
  // The cut plane's frame: s along the axis, w up (across it), u = w x s.
  const Eigen::Vector3d ea = cuc_.axis(), ew = cuc_.up(), eu = ew.cross(ea), o = cuc_.centre();
  const double s0 = (e0 - o).dot(ea), s1 = (e1 - o).dot(ea), u0 = (e0 - o).dot(eu), u1 = (e1 - o).dot(eu);
  const double w0 = (e0 - o).dot(ew), w1 = (e1 - o).dot(ew);
  if (std::fabs(u1 - u0) < 1e-6) return;  // the edge along the axis or upright: it crosses no section
  const double lc = std::clamp(-u0 / (u1 - u0), 0.0, 1.0);
  g->s_blade = s0 + lc * (s1 - s0);
  g->w_centre = w0 + lc * (w1 - w0);
  g->over = std::fabs(g->s_blade) <= 0.5 * cuc_.length;
  if (!g->over) return;
  for (int i = 0; i < p_.columns; ++i) {
    const double l = (column_u(i) - u0) / (u1 - u0);
    if (l < 0 || l > 1) continue;
    const double w = w0 + l * (w1 - w0);
    g->w_edge[static_cast<size_t>(i)] = w;
    const double under = column_top(i) - w;
    if (under > 0) {
      g->below_top = true;
      g->depth = std::max(g->depth, under);
    }
  }
  for (size_t k = 0; k < kerfs_.size(); ++k)
    if (std::fabs(kerfs_[k].s - g->s_blade) < p_.kerf_tolerance &&
        (g->kerf < 0 || std::fabs(kerfs_[k].s - g->s_blade) < std::fabs(kerfs_[static_cast<size_t>(g->kerf)].s - g->s_blade)))
      g->kerf = static_cast<int>(k);
  // The edge's velocity at the section's centre: slicing along the edge, and into the flesh (down the plane).
  const Eigen::Vector3d pc = e0 + lc * (e1 - e0);
  Eigen::Vector3d te = (e1 - e0) - (e1 - e0).dot(ea) * ea;
  te.normalize();
  dVector3 v;
  dBodyGetPointVel(dGeomGetBody(blade_), pc.x(), pc.y(), pc.z(), v);
  g->v_t = vec3(v).dot(te);
  g->v_in = -vec3(v).dot(ew);
  g->rho = resistance(g->v_t);
  if (g->kerf < 0) return;
  const Kerf& K = kerfs_[static_cast<size_t>(g->kerf)];
  double lsum = 0;
  for (int i = 0; i < p_.columns; ++i) {
    const double w = g->w_edge[static_cast<size_t>(i)];
    if (std::isnan(w) || w <= -column_top(i) + p_.through_gap) continue;  // not crossed, or cut through there
    const double e = K.front[static_cast<size_t>(i)] - w;
    if (e <= 0) continue;
    const double f = std::clamp(p_.flesh_stiffness * e + p_.flesh_damping * g->v_in, 0.0, g->rho) * du_;
    g->f_n += f;
    lsum += f * (column_u(i) - u0) / (u1 - u0);
  }
  if (g->f_n > 0) {
    g->at = e0 + (lsum / g->f_n) * (e1 - e0);
    g->force = g->f_n * ew - p_.blade_friction * g->f_n * std::tanh(g->v_t / kSlipSpeed) * te;
  } else {
    g->at = pc;
  }
  if (g->depth > 0)  // inside the cut: its two halves hold the blade in the cut's plane
    g->force -= p_.side_stiffness * (g->s_blade - K.s) * std::min(1.0, g->depth / cuc_.radius) * ea;
}

bool CutTask::tool_force(const Sim&, Eigen::Vector3d* f_w, Eigen::Vector3d* p_w) const {
  Engagement g;
  engage(&g);
  if (g.kerf < 0 || g.force.squaredNorm() == 0) return false;
  *f_w = g.force;
  *p_w = g.at;
  return true;
}

void CutTask::update(const Sim& sim) {
  Engagement g;
  engage(&g);
  // A new cut where the edge goes under the skin away from every cut so far.
  if (g.over && g.kerf < 0 && g.below_top && static_cast<int>(kerfs_.size()) < kMaxKerfs) {
    Kerf k;
    k.s = g.s_blade;
    k.front.resize(static_cast<size_t>(p_.columns));
    for (int i = 0; i < p_.columns; ++i) k.front[static_cast<size_t>(i)] = column_top(i);
    kerfs_.push_back(k);
    g.kerf = static_cast<int>(kerfs_.size()) - 1;
  }
  force_ = g.force;
  f_n_ = g.f_n;
  v_t_ = g.v_t;
  if (g.kerf >= 0) {
    // The front yields where the flesh cannot hold the edge; a column whose bottom the edge reached is through.
    Kerf& K = kerfs_[static_cast<size_t>(g.kerf)];
    double cut = 0, all = 0;
    for (int i = 0; i < p_.columns; ++i) {
      double& wf = K.front[static_cast<size_t>(i)];
      const double w = g.w_edge[static_cast<size_t>(i)], top = column_top(i);
      if (!std::isnan(w)) {
        if (w <= -top + p_.through_gap) wf = -top;
        else wf = std::min(wf, w + g.rho / p_.flesh_stiffness);
      }
      cut += top - wf;
      all += 2 * top;
    }
    K.area = all > 0 ? cut / all : 0.0;
  }
  // c_t: the edge presses on the flesh, or the knife touches the cucumber or the board.
  contact_ = g.f_n > 0;
  const Contacts& cs = sim.contacts();
  for (size_t i = 0; i < cs.size() && !contact_; ++i) {
    const ContactPoint c = cs.point(i);
    const int other = c.object1 < 0 ? c.object2 : c.object2 < 0 ? c.object1 : -2;
    contact_ = other >= 0 && (other == cuc_.index || other == board_);
  }
  periods_off_ = contact_ ? 0 : periods_off_ + 1;
  // Diagnosis: how it pressed and sliced while engaged; how often it left a cut that had begun.
  if (g.f_n > 0) {
    ever_engaged_ = true;
    t_engaged_ += dt_;
    slice_path_ += std::fabs(g.v_t) * dt_;
    force_time_ += g.f_n * dt_;
    separated_ = false;
  } else if (!separated_ && !through_) {
    // Lifted off the flesh (out of the cut, or its edge above the front), once the cut had begun: a separation.
    const bool lifted = g.kerf < 0 || g.w_centre - kerfs_[static_cast<size_t>(g.kerf)].front[static_cast<size_t>(p_.columns / 2)] >
                                          p_.separation_height;
    const int d = deepest();
    if (lifted) {
      separated_ = true;
      if (d >= 0 && kerfs_[static_cast<size_t>(d)].area > kCutBegun) ++separations_;
    }
  }
}

void CutTask::truth(std::vector<ObjectState>* objects) const {
  if (cuc_.index < 0) return;
  ObjectState& s = (*objects)[static_cast<size_t>(cuc_.index)];
  s.force -= force_;  // the blade's push on the flesh (its contacts with ODE's geoms are in already)
  s.robot_contact = s.robot_contact || f_n_ > 0;
  s.in_contact = s.in_contact || f_n_ > 0;
  const int d = deepest();
  if (d < 0) return;
  const Kerf& K = kerfs_[static_cast<size_t>(d)];
  const int c = p_.columns / 2;
  s.cut_depth = column_top(c) - K.front[static_cast<size_t>(c)];
  s.cut_area = K.area;
  s.cut_position = K.s;
}

void CutTask::evaluate() {
  if (cuc_.index < 0) return;
  const int d = deepest();
  outcome_.value = d < 0 ? 0.0 : kerfs_[static_cast<size_t>(d)].area;
  if (!through_ && d >= 0) {
    const Kerf& K = kerfs_[static_cast<size_t>(d)];
    bool all = true;
    for (int i = 0; i < p_.columns && all; ++i) all = K.front[static_cast<size_t>(i)] <= -column_top(i);
    if (all) {
      through_ = true;
      outcome_.value = 1.0;
      std::ostringstream msg;
      msg << cuc_.name << ": cut through (" << 2e3 * cuc_.radius << " mm across, " << 1e3 * (K.s + 0.5 * cuc_.length)
          << " mm from its end)";
      decide(&outcome_, TaskOutcome::Status::kSuccess, "cut_through", msg.str(), false);
    }
  }
  if (through_ && !outcome_.final && periods_off_ * dt_ >= p_.release_s) outcome_.final = true;  // knife lifted
}

void CutTask::finish() {
  if (cuc_.index < 0) return;
  outcome_.final = true;
  if (through_) return;
  int begun = 0;
  for (const Kerf& k : kerfs_) begun += k.area > kCutBegun;
  const double v_mean = t_engaged_ > 0 ? slice_path_ / t_engaged_ : 0.0;
  const double f_mean = t_engaged_ > 0 ? force_time_ / t_engaged_ : 0.0;
  const char* code = "too_little_force";
  std::ostringstream why;
  why.precision(3);
  if (!ever_engaged_) {
    code = "no_contact";
    why << "the edge never pressed on the cucumber";
  } else if (separations_ >= p_.max_separations || begun > 1) {
    code = "unstable_contact";
    why << "the blade left the cut " << separations_ << " times and began " << begun << " cuts";
  } else if (v_mean < p_.slicing_ok) {
    code = "no_slicing";
    why << "mean slicing speed " << v_mean << " m/s while pressing (mean " << f_mean << " N): a push cut needs ~"
        << resistance(0) * 2 * cuc_.radius << " N";
  } else {
    why << "mean edge force " << f_mean << " N while slicing at " << v_mean << " m/s, short of the flesh's resistance";
  }
  std::ostringstream msg;
  msg << cuc_.name << ": " << code << ", " << 100 * outcome_.value << " % of the section cut: " << why.str();
  decide(&outcome_, TaskOutcome::Status::kFailure, code, msg.str(), true);
}

void CutTask::texture(SkinTexture* t) const {
  t->reset(72, 96, p_.skin_rgb);
  // Each cut shows where its plane meets the skin above the front: a surface point at angle a around the axis
  // lies at (u, w) in the cut plane; it is cut if it is above its column's front.
  const Eigen::Vector3d ea = cuc_.axis(), ew = cuc_.up(), eu = ew.cross(ea);
  const Eigen::Matrix3d Ro = cuc_.pose.linear();
  for (const Kerf& K : kerfs_) {
    const int row = static_cast<int>(std::floor((K.s / cuc_.length + 0.5) * t->h));
    for (int col = 0; col < t->w; ++col) {
      const double a = (col + 0.5) * 2 * M_PI / t->w;
      const Eigen::Vector3d d = Ro * Eigen::Vector3d(std::cos(a), std::sin(a), 0) * cuc_.radius;
      const int i = std::clamp(static_cast<int>(std::floor((d.dot(eu) + cuc_.radius) / du_)), 0, p_.columns - 1);
      if (d.dot(ew) > K.front[static_cast<size_t>(i)] + 1e-9) t->set(col, row, p_.cut_rgb);
    }
  }
}

void CutTask::appearance(std::vector<ObjectAppearance>* out) const {
  SkinTexture t;
  texture(&t);
  cuc_.appearance(t, out);
}

std::unique_ptr<Task> make_cut_task() { return std::make_unique<CutTask>(); }

}  // namespace tao::sim
