// pump.cpp — Pressing Pump Head (paper Table III): a soap pump whose head is pressed down to dispense.
//
// Process model: a static housing box (the object's size, at its pose) with the head, a box of head_size and
// head_mass, on top; the head slides along the housing's z axis (ODE slider; 0 = at rest on the top stop,
// travel_max = the bottom stop). A spring-damper pushes it up: F = spring_k (preload + travel) + spring_c
// d(travel)/dt along +z, so the head starts to move at spring_k preload (4 N for the shipped pump).
// Dispensed-liquid proxy: the travel reaching dispense_travel.
// Outcome (PumpSpec): success "dispensed" once travel >= dispense_travel; failure "too_hard" as soon as the
// contact force pressing the head along its travel exceeds force_limit (at any time, also after dispensing: the
// press must stay gentle); final at that failure, or after the success once the head is released again (travel
// back under half the dispense travel). At the episode's end a press that never reached the dispensing travel
// is the failure "not_pressed" (criterion: the deepest travel). c_t: the robot (its pad) touches the head.
#include <sstream>

#include "tao/sim/sim.hpp"
#include "tasks.hpp"

namespace tao::sim {

namespace {

class PumpTask final : public Task {
 public:
  PumpTask() { outcome_.criterion = "head travel [m]"; }
  const char* name() const override { return "pump"; }

  bool build_object(int index, const ObjectSpec& spec, const Pose& pose, ObjectBuilder* b, std::string* err) override {
    if (spec.kind != ObjectKind::kPump || index_ >= 0) {
      if (err) *err = "object '" + spec.name + "': the pump task runs one object of kind pump";
      return false;
    }
    index_ = index;
    name_ = spec.name;
    p_ = spec.pump;
    axis_w_ = spec.pose.linear().col(2);
    outcome_.threshold = p_.dispense_travel;
    const dGeomID housing = dCreateBox(b->space(), spec.size.x(), spec.size.y(), spec.size.z());
    b->place(housing, nullptr, pose);
    b->geom = dCreateBox(b->space(), p_.head_size.x(), p_.head_size.y(), p_.head_size.z());
    b->body = dBodyCreate(b->world());
    dMass m;
    dMassSetBoxTotal(&m, p_.head_mass, p_.head_size.x(), p_.head_size.y(), p_.head_size.z());
    dBodySetMass(b->body, &m);
    Pose head = pose;
    head.translate(Eigen::Vector3d(0, 0, 0.5 * (spec.size.z() + p_.head_size.z())));
    b->place(b->geom, b->body, head);
    // The head slides on the pump's z axis; slider position 0 = at rest on the top stop, negative = pressed.
    slider_ = dJointCreateSlider(b->world(), nullptr);
    dJointAttach(slider_, b->body, nullptr);
    const Eigen::Vector3d ax = pose.linear().col(2);
    dJointSetSliderAxis(slider_, ax.x(), ax.y(), ax.z());
    dJointSetSliderParam(slider_, dParamHiStop, 0.0);
    dJointSetSliderParam(slider_, dParamLoStop, -p_.travel_max);
    return true;
  }

  void apply_forces(const Sim&) override {
    if (!slider_) return;
    // The spring along +axis on the head: preloaded against the top stop, plus damping.
    const double x = dJointGetSliderPosition(slider_);
    const double xd = dJointGetSliderPositionRate(slider_);
    dJointAddSliderForce(slider_, p_.spring_k * (-x + p_.preload) - p_.spring_c * xd);
  }

  void update(const Sim& sim) override {
    if (!slider_) return;
    const ObjectState& head = sim.objects()[static_cast<size_t>(index_)];
    travel_m_ = -dJointGetSliderPosition(slider_);
    force_N_ = -axis_w_.dot(head.force);
    contact_ = head.robot_contact;
  }

  void truth(std::vector<ObjectState>* objects) const override {
    if (!slider_) return;
    ObjectState& s = (*objects)[static_cast<size_t>(index_)];
    s.pump_travel = travel_m_;
    s.pump_force = force_N_;
    s.size = p_.head_size;  // the object's truth is its head (pose, size, mass)
    s.mass = p_.head_mass;
  }

  void finish() override {
    if (!slider_ || outcome_.status != TaskOutcome::Status::kPending) {
      outcome_.final = true;
      return;
    }
    std::ostringstream msg;
    msg << name_ << ": not pressed far enough (deepest travel " << outcome_.value * 1e3 << " mm < "
        << p_.dispense_travel * 1e3 << " mm)";
    decide(TaskOutcome::Status::kFailure, "not_pressed", msg.str(), true);
  }

  void evaluate() override {
    if (!slider_) return;
    if (!too_hard_ && travel_m_ > outcome_.value) outcome_.value = travel_m_;  // the deepest press so far
    std::ostringstream msg;
    if (!too_hard_ && force_N_ > p_.force_limit) {
      too_hard_ = true;
      msg << name_ << ": too hard (" << force_N_ << " N > " << p_.force_limit << " N)";
      decide(TaskOutcome::Status::kFailure, "too_hard", msg.str(), true);
      outcome_.criterion = "head force [N]";
      outcome_.value = force_N_;
      outcome_.threshold = p_.force_limit;
    } else if (!dispensed_ && !too_hard_ && travel_m_ >= p_.dispense_travel) {
      dispensed_ = true;
      msg << name_ << ": dispensed (travel " << travel_m_ * 1e3 << " mm)";
      decide(TaskOutcome::Status::kSuccess, "dispensed", msg.str(), false);
    } else if (dispensed_ && !too_hard_ && !released_ && travel_m_ < 0.5 * p_.dispense_travel) {
      released_ = true;
      outcome_.final = true;
    }
  }

 private:
  void decide(TaskOutcome::Status status, const char* code, const std::string& reason, bool final) {
    outcome_.status = status;
    outcome_.code = code;
    outcome_.reason = reason;
    outcome_.final = final;
  }

  // Parameters
  int index_ = -1;            // the pump's scene object
  std::string name_;
  PumpSpec p_;
  Eigen::Vector3d axis_w_ = Eigen::Vector3d::UnitZ();  // the head's travel axis (+ = up), world
  dJointID slider_ = nullptr;
  // States
  double travel_m_ = 0.0;     // head compression [m]
  double force_N_ = 0.0;      // contact force pressing the head down its axis [N]
  bool dispensed_ = false, too_hard_ = false, released_ = false;
};

}  // namespace

std::unique_ptr<Task> make_pump_task() { return std::make_unique<PumpTask>(); }

}  // namespace tao::sim
