// gripper.hpp — the parallel gripper of the G1 (urdf/tools/gripper.urdf): its finger drive and its grasp.
//
// Drive, per finger and physics step (the fingers are the Model's finger sliders, each its own body):
//   x_sp  = opening_sp / 2, within the joint's limits              both fingers the same set-point (symmetric)
//   v_sp  = clamp(kp (x_sp - x), -v_max, v_max)                    position loop -> velocity set-point [m/s]
//   ODE slider motor: drive the finger's rate to v_sp with |F| <= F_max (dParamVel / dParamFMax), the URDF's
//   effort limit: the force limit. A finger stopped by an object before its set-point pushes with exactly F_max
//   (the grasp force); one that is free reaches its set-point at v_max = the URDF's velocity limit.
// Modes follow the bus (GRIPPER_CMD.GRIP_CMD_MODE): disabled (the motor only as dry friction `coulomb`), position
// (track the commanded opening), hold (track the opening latched on entering hold). A robot fault holds.
//
// Grasp: a documented grasp constraint, not friction alone. ODE's friction on two finger patches holds a can's
// weight, but each robot patch is one merged contact point (contact.hpp) and two points leave the can free to turn
// about the line through them: a held can swings as an undamped pendulum, and its inertial forces would be on the
// wrist F/T signal the policy reads. So: when both fingers press one free object with at least `grasp_force` each
// (normal force of their contacts in the last physics step), a fixed joint welds it to the gripper's housing (the
// F/T joint's child body) where it is; it is released as soon as either finger's normal force on it falls below
// `release_force` (the fingers open, or lose it). The drive keeps squeezing at F_max meanwhile (20 N per finger:
// by friction, mu 0.6, 24 N, six times the heaviest can; the constraint carries no more than the fingers could,
// in this task). The weight still reaches the sensor through the physics: the joint's force acts on the housing's
// body, and the F/T reading's Newton-Euler sum (model.hpp) takes it as an external force on the tool side (the
// fixed-joint F/T model has it in the joint's feedback).
#pragma once
#include <ode/ode.h>

#include <Eigen/Core>
#include <vector>

#include "tao/sim/contact.hpp"
#include "tao/sim/model.hpp"

namespace tao::sim {

struct GripperParams {          // [gripper] of the scene (sim_ode/README.md "Gripper")
  double kp = 50.0;             // finger position loop gain [1/s]
  double effort_scale = 1.0;    // fraction of the URDF effort limit (the force limit) the drive may use [-]
  double velocity_scale = 1.0;  // fraction of the URDF velocity limit [-]
  double coulomb = 0.5;         // dry friction of a finger's slide when the drive is disabled [N]
  double opening0 = 0.0;        // opening at the start [m] (0 = closed)
  double grasp_force = 5.0;     // both fingers press one free object with at least this [N]: the grasp engages
  double release_force = 2.0;   // either finger's normal force on the held object below this [N]: released
};

enum class GripperMode { kDisabled = 0, kPosition = 1, kHold = 2 };

class Gripper {
 public:
  // The model's fingers (none: every call is a no-op and present() is false).
  void init(Model* model, dWorldID world, const GripperParams& p);
  bool present() const { return model_ != nullptr && model_->num_fingers() > 0; }
  // A command from the bus (GRIPPER_CMD): mode and opening target [m]; kept until the next one.
  void command(GripperMode mode, double opening_m);
  // The robot's fault reaction: hold the opening it has (a held object stays held).
  void fault_stop();
  // Every physics step, before the solve: the fingers' motor set-points.
  void apply();
  // After each control period's physics: the grasp engages or releases on the last step's contacts.
  // object_bodies[i] = the body of scene object i (nullptr: static).
  void update_grasp(const Contacts& contacts, const std::vector<dBodyID>& object_bodies);

  GripperMode mode() const { return mode_; }
  double opening_sp() const { return opening_sp_; }  // the set-point in force [m]
  double opening() const;                           // measured: the sum of the fingers' positions [m]
  double force() const;                             // the drives' mean force on the fingers [N], + = squeezing
  bool object_detected() const;                     // both fingers at the force limit short of their set-point
  int grasped() const { return grasped_; }          // the scene object the grasp constraint holds, -1 = none
  // The grasp constraint's force on the housing's body [N] and its moment about the world origin [Nm], world
  // frame, in the last physics step (zeros when nothing is held).
  void grasp_wrench(Eigen::Vector3d* f_w, Eigen::Vector3d* m_w) const;

 private:
  void release();
  Model* model_ = nullptr;
  dWorldID world_ = nullptr;
  GripperParams p_;
  GripperMode mode_ = GripperMode::kHold;
  double opening_sp_ = 0.0;
  int grasped_ = -1;
  dJointID weld_ = nullptr;  // the grasp constraint; the world owns it (dWorldDestroy frees it with the Sim's)
  dJointFeedback weld_fb_{};
  Eigen::Vector3d housing_p0_ = Eigen::Vector3d::Zero();  // the housing body's CoM before the last step [m]
};

}  // namespace tao::sim
