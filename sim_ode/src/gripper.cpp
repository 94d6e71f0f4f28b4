// gripper.cpp — the parallel gripper's drive and grasp constraint (gripper.hpp).
#include "tao/sim/gripper.hpp"

#include <algorithm>
#include <cmath>

namespace tao::sim {

void Gripper::init(Model* model, dWorldID world, const GripperParams& p) {
  release();
  model_ = model;
  world_ = world;
  p_ = p;
  mode_ = GripperMode::kHold;
  opening_sp_ = present() ? opening() : 0.0;
}

void Gripper::command(GripperMode mode, double opening_m) {
  if (!present()) return;
  if (mode == GripperMode::kHold && mode_ != GripperMode::kHold) opening_sp_ = opening();
  if (mode == GripperMode::kPosition && std::isfinite(opening_m)) opening_sp_ = opening_m;
  mode_ = mode;
}

void Gripper::fault_stop() {
  if (present()) command(GripperMode::kHold, 0.0);
}

double Gripper::opening() const {
  double o = 0.0;
  for (int i = 0; present() && i < model_->num_fingers(); ++i) o += model_->finger_q(i);
  return o;
}

double Gripper::force() const {
  if (!present()) return 0.0;
  double f = 0.0;  // finger_force is along the axis (+ = opening): squeezing pushes the other way
  for (int i = 0; i < model_->num_fingers(); ++i) f -= model_->finger_force(i);
  return f / model_->num_fingers();
}

bool Gripper::object_detected() const {
  if (!present() || mode_ == GripperMode::kDisabled || opening_sp_ > opening() - 1e-3) return false;
  for (int i = 0; i < model_->num_fingers(); ++i)
    if (-model_->finger_force(i) < 0.8 * model_->finger_def(i).effort * p_.effort_scale) return false;
  return true;
}

void Gripper::apply() {
  if (weld_) {  // the step's constraint forces are formed at this pose: the weld's moment arm is taken here
    const dReal* p = dBodyGetPosition(dJointGetBody(weld_, 0));
    housing_p0_ = Eigen::Vector3d(p[0], p[1], p[2]);
  }
  for (int i = 0; present() && i < model_->num_fingers(); ++i) {
    const Tree::Joint& jd = model_->finger_def(i);
    const double x = model_->finger_q(i);
    const double x_sp = std::clamp(0.5 * opening_sp_, jd.lower, jd.upper);
    const double v_max = jd.velocity * p_.velocity_scale;
    double v_sp = 0.0, f_max = jd.effort * p_.effort_scale;
    if (mode_ == GripperMode::kDisabled) f_max = p_.coulomb;
    else v_sp = std::clamp(p_.kp * (x_sp - x), -v_max, v_max);
    // At a stop ODE's limit row replaces the motor row and fakes the motor by an explicit F_max
    // (dxJointLimitMotor): driven away from the stop, that impulse (20 N on 50 g: 0.4 m/s in one step) beats
    // the rate limit. So a stop is on only while the finger is at it and driven into it (the servo's hinges
    // lift theirs the same way); set hi first so that lo <= hi holds at every call.
    const dJointID j = model_->finger(i).joint;
    const bool lo_on = x <= jd.lower && v_sp <= 0.0, hi_on = x >= jd.upper && v_sp >= 0.0;
    dJointSetSliderParam(j, dParamHiStop, hi_on ? jd.upper : dInfinity);
    dJointSetSliderParam(j, dParamLoStop, lo_on ? jd.lower : -dInfinity);
    dJointSetSliderParam(j, dParamVel, v_sp);
    dJointSetSliderParam(j, dParamFMax, f_max);
  }
}

void Gripper::update_grasp(const Contacts& contacts, const std::vector<dBodyID>& object_bodies) {
  if (!present()) return;
  // Normal force of each finger on each object in the last physics step.
  const int nf = model_->num_fingers();
  std::vector<double> press(object_bodies.size() * static_cast<size_t>(nf), 0.0);
  for (size_t k = 0; k < contacts.size(); ++k) {
    const ContactPoint c = contacts.point(k);
    const int f1 = model_->finger_of_geom(c.g1), f2 = model_->finger_of_geom(c.g2);
    const int finger = f1 >= 0 ? f1 : f2, object = f1 >= 0 ? c.object2 : c.object1;
    if (finger < 0 || object < 0) continue;
    press[static_cast<size_t>(object * nf + finger)] += std::fabs(c.force.dot(c.normal));
  }
  auto min_press = [&](int object) {
    double m = press[static_cast<size_t>(object * nf)];
    for (int f = 1; f < nf; ++f) m = std::min(m, press[static_cast<size_t>(object * nf + f)]);
    return m;
  };
  if (grasped_ >= 0 && min_press(grasped_) < p_.release_force) release();
  if (grasped_ >= 0 || nf < 2) return;
  const dBodyID housing = model_->tool_body();
  for (size_t o = 0; o < object_bodies.size() && housing; ++o) {
    if (!object_bodies[o] || min_press(static_cast<int>(o)) < p_.grasp_force) continue;
    // Welded where it is: the joint keeps the object's pose relative to the housing at this instant.
    weld_ = dJointCreateFixed(world_, nullptr);
    dJointAttach(weld_, housing, object_bodies[o]);
    dJointSetFixed(weld_);
    dJointSetFeedback(weld_, &weld_fb_);
    weld_fb_ = dJointFeedback{};
    grasped_ = static_cast<int>(o);
    return;
  }
}

void Gripper::release() {
  if (weld_) dJointDestroy(weld_);
  weld_ = nullptr;
  grasped_ = -1;
  weld_fb_ = dJointFeedback{};
}

void Gripper::grasp_wrench(Eigen::Vector3d* f_w, Eigen::Vector3d* m_w) const {
  f_w->setZero();
  m_w->setZero();
  if (!weld_) return;
  // Body 1 of the weld is the housing's: f1 acts on it, t1 about its centre of mass.
  const Eigen::Vector3d f(weld_fb_.f1[0], weld_fb_.f1[1], weld_fb_.f1[2]);
  const Eigen::Vector3d t(weld_fb_.t1[0], weld_fb_.t1[1], weld_fb_.t1[2]);
  *f_w = f;
  *m_w = t + housing_p0_.cross(f);
}

}  // namespace tao::sim
