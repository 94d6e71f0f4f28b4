// peel.cpp — Peeling Cucumber: strips of skin lifted by a blade pressing inside a force band (model: peel.hpp).
#include "peel.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "tao/sim/sim.hpp"
#include "tasks.hpp"

namespace tao::sim {

PeelTask::PeelTask() { outcome_.criterion = "longest continuous peel [m]"; }

bool PeelTask::configure(const TaskSpec& spec, std::string* err) {
  TaskParams r(spec, err);
  r.text("cucumber", &p_.cucumber);
  r.numbers("force_band", 2, p_.force_band, 0.0, 1e4);
  r.number("min_speed", &p_.min_speed, 0.0, 10.0);
  r.number("break_s", &p_.break_s, 0.0, 10.0);
  r.number("success_fraction", &p_.success_fraction, 0.0, 1.0);
  r.number("hover_height", &p_.hover_height, 0.0, 1.0);
  r.number("strip_width", &p_.strip_width, 1e-4, 1.0);
  r.number("release_s", &p_.release_s, 0.0, 100.0);
  r.numbers("skin_rgb", 3, p_.skin_rgb, 0.0, 255.0);
  r.numbers("flesh_rgb", 3, p_.flesh_rgb, 0.0, 255.0);
  if (!r.done()) return false;
  if (!(p_.force_band[0] < p_.force_band[1])) {
    if (err) *err = "task.params.force_band: F_lo must be below F_hi";
    return false;
  }
  return true;
}

bool PeelTask::build_object(int index, const ObjectSpec& spec, const Pose& pose, ObjectBuilder* b, std::string* err) {
  return cuc_.build(index, spec, pose, b, false, "peel", err);
}

bool PeelTask::begin(const Sim& sim, std::string* err) {
  if (cuc_.index < 0 || cuc_.name != p_.cucumber) {
    if (err) *err = "peel: no cucumber named '" + p_.cucumber + "' (task.params.cucumber)";
    return false;
  }
  dt_ = sim.scene().dt_control;
  outcome_.threshold = p_.success_fraction * cuc_.length;
  return true;
}

void PeelTask::update(const Sim& sim) {
  // The robot's contacts with the cucumber in the period's (last) physics step: the normal force the skin takes
  // and where (force-weighted).
  const Contacts& cs = sim.contacts();
  f_n_ = 0;
  contact_ = false;
  Eigen::Vector3d at = Eigen::Vector3d::Zero();
  double wsum = 0;
  dBodyID body = nullptr;
  for (size_t i = 0; i < cs.size(); ++i) {
    const ContactPoint c = cs.point(i);
    const bool robot1 = c.object1 < 0 && c.object2 == cuc_.index, robot2 = c.object2 < 0 && c.object1 == cuc_.index;
    if (!robot1 && !robot2) continue;
    contact_ = true;
    const Eigen::Vector3d f_tool = robot1 ? c.force : Eigen::Vector3d(-c.force);
    const double fn = f_tool.dot(cuc_.radial(c.pos));  // the skin pushes the blade outwards: + when pressing
    f_n_ += fn;
    const double w = std::max(fn, 1e-9);
    at += w * c.pos;
    wsum += w;
    body = dGeomGetBody(robot1 ? c.g1 : c.g2);
  }
  periods_off_ = contact_ ? 0 : periods_off_ + 1;
  // Where the blade is when it does not touch: the tool's box (the blade) at its point nearest the skin.
  const dGeomID blade = sim.has_robot() ? tool_box_geom(sim.model()) : nullptr;
  if (!contact_ && blade) {
    at = box_support(blade, -cuc_.radial(vec3(dGeomGetPosition(blade))));
    body = dGeomGetBody(blade);
  } else if (contact_) {
    at /= wsum;
  }
  if (!body) return;
  dVector3 v;
  dBodyGetPointVel(body, at.x(), at.y(), at.z(), v);
  const double v_s = vec3(v).dot(cuc_.axis());
  const double s = cuc_.axial(at);
  const bool over = std::fabs(s) <= 0.5 * cuc_.length;
  const double clearance = ((at - cuc_.centre()) - s * cuc_.axis()).norm() - cuc_.radius;
  const bool in_band = contact_ && f_n_ >= p_.force_band[0] && f_n_ <= p_.force_band[1];
  touched_ = touched_ || (contact_ && f_n_ > 0);
  // The strip being peeled: grows while the blade peels in one direction, breaks after break_s without peeling.
  if (in_band && over && std::fabs(v_s) >= p_.min_speed) {
    const int dir = v_s > 0 ? 1 : -1;
    if (active_ && dir != run_dir_) close_strip();  // turned back: that strip is done, a new one begins
    if (!active_) {
      active_ = true;
      run_dir_ = dir;
      run_.s_lo = run_.s_hi = s;
      run_.angle = cuc_.angle(at);
    }
    run_.s_lo = std::min(run_.s_lo, s);
    run_.s_hi = std::max(run_.s_hi, s);
    since_ok_ = 0;
  } else if (active_) {
    since_ok_ += dt_;
    if (since_ok_ > p_.break_s) close_strip();
  }
  // Diagnosis: the blade's path along the cucumber after the first touch, by force.
  if (touched_ && over && (contact_ || clearance < p_.hover_height)) {
    const double ds = std::fabs(v_s) * dt_;
    path_[!contact_ || f_n_ < p_.force_band[0] ? 0 : f_n_ > p_.force_band[1] ? 2 : 1] += ds;
  }
}

void PeelTask::close_strip() {
  if (!active_) return;
  if (strips_.size() < 256) strips_.push_back(run_);  // a bound on what is kept: then the last slot keeps the longer
  else if (run_.length() > strips_.back().length()) strips_.back() = run_;
  active_ = false;
  since_ok_ = 0;
}

double PeelTask::longest() const {
  double l = active_ ? run_.length() : 0.0;
  for (const PeelStrip& s : strips_) l = std::max(l, s.length());
  return l;
}

double PeelTask::removed_fraction() const {
  std::vector<std::pair<double, double>> iv;
  for (const PeelStrip& s : strips_) iv.emplace_back(s.s_lo, s.s_hi);
  if (active_) iv.emplace_back(run_.s_lo, run_.s_hi);
  std::sort(iv.begin(), iv.end());
  double total = 0, lo = -HUGE_VAL, hi = -HUGE_VAL;
  for (const auto& [a, b] : iv) {
    if (a > hi) {
      total += std::max(0.0, hi - lo);
      lo = a;
      hi = b;
    } else {
      hi = std::max(hi, b);
    }
  }
  total += std::max(0.0, hi - lo);
  return cuc_.length > 0 ? total / cuc_.length : 0.0;
}

void PeelTask::truth(std::vector<ObjectState>* objects) const {
  if (cuc_.index < 0) return;
  ObjectState& s = (*objects)[static_cast<size_t>(cuc_.index)];
  s.peel_longest = longest();
  s.peel_removed = removed_fraction();
}

void PeelTask::evaluate() {
  if (cuc_.index < 0) return;
  outcome_.value = longest();
  if (!peeled_ && outcome_.value > outcome_.threshold) {
    peeled_ = true;
    std::ostringstream msg;
    msg << cuc_.name << ": peeled (a continuous strip of " << outcome_.value * 1e3 << " mm, more than half its "
        << cuc_.length * 1e3 << " mm)";
    decide(&outcome_, TaskOutcome::Status::kSuccess, "peeled", msg.str(), false);
  }
  if (peeled_ && !outcome_.final && periods_off_ * dt_ >= p_.release_s) outcome_.final = true;  // blade lifted off
}

void PeelTask::finish() {
  if (cuc_.index < 0) return;
  close_strip();
  outcome_.value = longest();
  outcome_.final = true;
  if (peeled_) return;
  const double total = path_[0] + path_[1] + path_[2];
  const char* code = "missed_surface";
  std::ostringstream why;
  why.precision(3);
  if (!touched_) {
    why << "the blade never touched the cucumber";
  } else if (path_[2] > path_[0] && path_[2] >= path_[1]) {
    code = "dug_in";
    why << "the blade pressed above " << p_.force_band[1] << " N for " << 100 * path_[2] / total
        << " % of its path along the cucumber";
  } else if (path_[1] > path_[0]) {
    code = "short_peel";
    why << "strokes inside the force band, the longest strip " << outcome_.value * 1e3 << " mm";
  } else {
    why << "the blade was below " << p_.force_band[0] << " N (or off the skin) for "
        << (total > 0 ? 100 * path_[0] / total : 100.0) << " % of its path along the cucumber";
  }
  std::ostringstream msg;
  msg << cuc_.name << ": " << code << ", longest strip " << outcome_.value * 1e3 << " mm <= "
      << outcome_.threshold * 1e3 << " mm: " << why.str();
  decide(&outcome_, TaskOutcome::Status::kFailure, code, msg.str(), true);
}

void PeelTask::texture(SkinTexture* t) const {
  t->reset(72, 96, p_.skin_rgb);
  const double half = 0.5 * p_.strip_width / std::max(cuc_.radius, 1e-6);  // half the strip's angle [rad]
  auto paint = [&](const PeelStrip& s) {
    t->paint(s.angle - half, s.angle + half, s.s_lo, s.s_hi, cuc_.length, p_.flesh_rgb);
  };
  for (const PeelStrip& s : strips_) paint(s);
  if (active_) paint(run_);
}

void PeelTask::appearance(std::vector<ObjectAppearance>* out) const {
  SkinTexture t;
  texture(&t);
  cuc_.appearance(t, out);
}

std::unique_ptr<Task> make_peel_task() { return std::make_unique<PeelTask>(); }

}  // namespace tao::sim
