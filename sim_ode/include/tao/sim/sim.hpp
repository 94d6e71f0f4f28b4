// sim.hpp — the emulated robot: one ODE world with the G1 arm (URDF), its servos and wrist F/T sensor, and the
// scene's objects and task (task.hpp); stepped one control period at a time. Contact handling: contact.hpp. Pure of I/O and clocks: the bus side
// (robot_bus.hpp) and the binary (main.cpp) feed it commands and read its state, so a replayed command stream
// gives bit-identical states (same seed, same binary).
//
// The robot's behaviour on the command stream (what a real drive does):
//   - a command for this period: follow its mode (disabled / position / hold / safe stop);
//   - no command (or an unusable one: NaN, bad mode): keep following the last good command ("hold"), count the
//     miss; after `cmd_timeout_cycles` consecutive misses raise FAULT_CMD_TIMEOUT;
//   - an emergency stop: FAULT_ESTOP, brake (safe stop);
//   - while any fault is active the servos hold the pose where the fault began (safe stop for the e-stop);
//     faults clear when the cause is gone (commands flowing again / e-stop released) AND a command in mode
//     DISABLED or HOLD arrives (the fault-reset handshake of industrial drives).
#pragma once
#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "tao/sim/contact.hpp"
#include "tao/sim/ft_sensor.hpp"
#include "tao/sim/gripper.hpp"
#include "tao/sim/model.hpp"
#include "tao/sim/rng.hpp"
#include "tao/sim/scene.hpp"
#include "tao/sim/servo.hpp"
#include "tao/sim/task.hpp"

namespace tao::sim {

// Robot fault bits; on the bus bit n is fault code n + 1 (FAULT_ROBOT.FAULT_ACTIVE of g1_arm.dbc).
enum RobotFault : uint32_t {
  kFaultCmdTimeout = 1u << 0,       // code 1: no usable command for cmd_timeout_cycles
  kFaultEstop = 1u << 1,            // code 2: emergency stop received
  kFaultLockstepTimeout = 1u << 2,  // code 3: lockstep: the command of the period never came (wall-clock timeout)
  kFaultPhysics = 1u << 3,          // code 4: the simulation state became non-finite (episode ends)
};
const char* fault_name(uint32_t bit);
std::string fault_names(uint32_t bits);

struct Command {
  ServoMode mode = ServoMode::kPosition;
  std::vector<double> q_cmd;  // [rad], one per actuated joint
};

struct ObjectState {
  std::string name;
  Pose pose = Pose::Identity();            // object frame in the world (pump: the head)
  Eigen::Vector3d v = Eigen::Vector3d::Zero();  // linear velocity [m/s], world
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  // geometry (ObjectSpec::size; pump: the head's) [m]
  double mass = 0.0;                       // [kg] (free bodies, the pump's head); 0 static
  bool in_contact = false;                 // any contact this period
  bool robot_contact = false;              // a contact with the robot or its tool this period
  Eigen::Vector3d force = Eigen::Vector3d::Zero();  // total contact force on the object [N], world
  double penetration = 0.0;                // deepest contact penetration this period [m]
  // The task's fields (Task::truth):
  double pump_travel = 0.0;                // pump: head compression [m]
  double pump_force = 0.0;                 // pump: contact force pressing the head along its travel [N]
  double ink_left = 0.0;                   // wipe (board): target ink left, fraction of the initial [-]
  double ink_box[4] = {0, 0, 0, 0};        // wipe: bounding box of the dirty target cells, board frame [m]
  double peel_longest = 0.0;               // peel (cucumber): longest continuous peel so far [m]
  double peel_removed = 0.0;               // peel: skin removed along the axis / length [-]
  double cut_depth = 0.0;                  // cut (cucumber): cut front below the top at the axis [m]
  double cut_area = 0.0;                   // cut: fraction of the cross-section cut through [-]
  double cut_position = 0.0;               // cut: the cut's place along the axis, from the centre [m]
  int can_full = -1;                       // blind_box: 1 full, 0 empty, -1 not a can
  int in_bin = -1;                         // blind_box: the scene object (a bin) the can rests in, -1 none
  bool grasped = false;                    // held by the gripper's grasp constraint (gripper.hpp)
};

struct Event {
  enum Kind { kStart = 0, kSuccess = 1, kFailure = 2, kFault = 3, kEnd = 4 };
  int64_t cycle = 0;
  Kind kind = kStart;
  std::string reason;
};

class Sim {
 public:
  Sim();
  ~Sim();
  Sim(const Sim&) = delete;
  Sim& operator=(const Sim&) = delete;

  bool init(const SceneSpec& scene, uint64_t seed, std::string* err);

  // One control period: the command that arrived for it (nullptr: none), and the e-stop input.
  void step(const Command* cmd, bool estop_active);
  // A gripper command that arrived for the coming period (GRIPPER_CMD, 100 Hz): applied by the next step() unless
  // a fault holds the gripper; the drive keeps it until the next one. Ignored without a gripper.
  void command_gripper(GripperMode mode, double opening_m);

  int64_t cycle() const { return cycle_; }
  double time_s() const { return static_cast<double>(cycle_) * scene_.dt_control; }
  const SceneSpec& scene() const { return scene_; }
  bool has_robot() const { return has_robot_; }
  int num_joints() const { return has_robot_ ? model_.num_joints() : 0; }
  double q(int i) const { return model_.q(i); }
  double qd(int i) const { return model_.qd(i); }
  double tau(int i) const { return model_.tau(i); }
  int joint_status(int i) const;  // 0 ok, 1 at limit, 2 disabled, 3 fault (CAN STATUS_Jn)
  const Wrench& wrench_sensor() const { return wrench_meas_; }  // F/T reading (noise model applied)
  const Wrench& wrench_true() const { return wrench_true_; }    // noise-free truth
  bool ft_saturated() const { return ft_saturated_; }
  uint32_t faults() const { return faults_; }
  int missed_cycles() const { return missed_; }
  uint64_t commands_missed_total() const { return missed_total_; }
  uint64_t commands_clamped_total() const { return clamped_total_; }
  uint64_t commands_rejected_total() const { return rejected_total_; }
  const std::vector<ObjectState>& objects() const { return obj_state_; }
  int contacts_last_step() const { return static_cast<int>(contacts_.size()); }  // contact points, last physics step
  const Contacts& contacts() const { return contacts_; }  // the last physics step's contact points (point(i))
  uint64_t contacts_dropped_total() const { return contacts_.dropped_total(); }  // beyond a step's capacity
  const Task* task() const { return task_.get(); }  // the scene's task (its outcome()), nullptr if it has none
  int object_index(const std::string& name) const;
  std::vector<Event> take_events();
  bool done() const { return done_; }
  // Raise a fault from outside (the bus side: lockstep timeout).
  void raise_fault(uint32_t bit);

  // For tests and tools.
  Model& model() { return model_; }
  const Model& model() const { return model_; }
  Servo& servo() { return servo_; }
  const Servo& servo() const { return servo_; }
  const Gripper& gripper() const { return gripper_; }
  dWorldID world() const { return world_; }
  dSpaceID env_space() const { return env_space_; }  // the scene objects' geoms (their data: GeomTag, object index)
  dBodyID object_body(int i) const;
  void set_external_force(int object, const Eigen::Vector3d& force_world);  // held until changed

 private:
  struct Obj {
    ObjectSpec spec;
    dBodyID body = nullptr;
    dGeomID geom = nullptr;      // its main geom (a task's object: the one its task says, e.g. the pump's head)
    Pose pose = Pose::Identity();  // where it was built (after pose noise): a static object's pose
    Eigen::Vector3d ext_force = Eigen::Vector3d::Zero();
  };
  void substep(double h);
  bool read_object_states();  // poses and velocities into obj_state_; false if one is not finite
  void apply_forces();  // servo set-points, explicit forces (ODE clears them every step)
  void save_bodies();
  void restore_bodies();
  void emit(Event::Kind k, const std::string& reason);
  void update_faults(uint32_t now);
  bool build_objects(std::string* err);
  void report_task(TaskOutcome::Status before);  // a change of the task's status is an event; final: outcome_

  SceneSpec scene_;
  Rng rng_;
  dWorldID world_ = nullptr;
  dSpaceID space_ = nullptr;        // owns the three below
  dSpaceID robot_space_ = nullptr;  // the arm's moving geoms: never tested against each other
  dSpaceID torso_space_ = nullptr;  // the robot's static geoms (torso, locked arm): against free objects only
  dSpaceID env_space_ = nullptr;    // scene objects
  bool env_has_bodies_ = false;     // a free object or pump head exists (torso contacts possible)
  dJointGroupID contact_group_ = nullptr;
  Contacts contacts_;
  bool has_robot_ = false;
  Model model_;
  Servo servo_;
  Gripper gripper_;
  bool gripper_cmd_new_ = false;
  GripperMode gripper_cmd_mode_ = GripperMode::kHold;
  double gripper_cmd_opening_ = 0.0;
  std::vector<dBodyID> object_bodies_;  // per scene object (nullptr: static): what the gripper can grasp
  FtSensor ft_;
  MaterialTable materials_;
  int robot_material_ = 0;
  std::deque<GeomTag> tags_;  // stable addresses: ODE geoms point at them
  std::vector<Obj> objs_;
  std::vector<ObjectState> obj_state_;
  std::unique_ptr<Task> task_;
  dBodyID tool_body_ = nullptr;     // the body the tool's geoms are on (link 7's, or the tool's own: FtModel)
  Eigen::Vector3d task_tool_f_ = Eigen::Vector3d::Zero();  // the task's force on the tool in the last solve [N]
  Eigen::Vector3d task_tool_m_ = Eigen::Vector3d::Zero();  // its moment about the world origin [N m]
  struct BodyState {
    dReal p[3], q[4], v[3], w[3];
  };
  std::vector<dBodyID> bodies_;   // every moving body (robot and objects)
  std::vector<BodyState> saved_;  // their state before a step that may be redone
  double h_ = 1e-3;
  int64_t cycle_ = 0;
  Wrench wrench_true_{}, wrench_meas_{};
  bool ft_saturated_ = false;
  Command last_cmd_;
  Command cmd_use_;  // step()'s checked copy of the command
  int missed_ = 0;
  uint64_t missed_total_ = 0, clamped_total_ = 0, rejected_total_ = 0;
  uint32_t faults_ = 0;
  bool done_ = false;
  bool outcome_ = false;  // the task's outcome is final (episode.end_on_outcome ends the episode)
  std::vector<Event> events_;
};

}  // namespace tao::sim
