// model.hpp — URDF (urdfdom) -> ODE: bodies, inertias, joints with limits, collision primitives.
//
// Frames: "world" = the URDF root link's frame placed at T_world_base (z up, gravity -z). Every link keeps
// its URDF frame; an ODE body is centred on the CoM of the links it carries (ODE wants the body origin at
// the CoM), so each link stores the constant T_body_link.
//
// Which URDF joints become ODE joints:
//   - actuated joints (the command order of the bus)      -> dJointHinge / dJointSlider between parent and child;
//   - a gripper's finger joints (prismatic, of the tool)   -> dJointSlider: each finger its own body, driven by the
//     gripper's drive (gripper.hpp), not by the arm's servos;
//   - the F/T joint (a fixed joint: link 7 -> sensor/tool) -> by FtModel: merged, the sensor reading from the
//     Newton-Euler equations of the tool side (default), or a dJointFixed whose ODE feedback is the reading;
//   - every other joint (fixed, or movable but locked)     -> merged: the child's links join the parent's body.
// Links merged into the root form the static torso: no body, only static collision geoms.
// ODE's joint zero is the pose at attach time, so bodies are built at q = 0 (locked joints at their value)
// and moved afterwards by forward kinematics (set_configuration).
#pragma once
#include <ode/ode.h>

#include <Eigen/Geometry>
#include <map>
#include <string>
#include <vector>

namespace tao::sim {

using Pose = Eigen::Isometry3d;

// Mass [kg], CoM [m] and inertia about the CoM [kg m^2], both in a stated frame.
struct Inertial {
  double mass = 0.0;
  Eigen::Vector3d com = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();
};

enum class ShapeType { kBox, kSphere, kCylinder };
struct Shape {
  ShapeType type = ShapeType::kBox;
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  // box: full lengths x,y,z [m]; sphere: radius in x; cylinder: radius x, length y
  Pose T_link_shape = Pose::Identity();
};

// What a link looks like (URDF <visual>): a primitive (`shape`) or a mesh file, and the material's colour.
// Only the cameras use it (sim_ode/src/render); the physics never does.
struct Visual {
  Shape shape;                  // primitive type and size, and the visual's pose T_link_shape (meshes too)
  std::string mesh;             // mesh file (absolute path; render/mesh.hpp says which formats), "" = primitive
  Eigen::Vector3d mesh_scale = Eigen::Vector3d::Ones();
  Eigen::Vector3d rgb{-1, -1, -1};  // the URDF material's colour [0..1]; negative: none given (the renderer's default)
};

enum class JointType { kFixed, kRevolute, kPrismatic };

// A tree read from one URDF, optionally with a tool URDF grafted on. Plain data, independent of ODE.
struct Tree {
  struct Link {
    std::string name;
    int parent_joint = -1;  // index into joints, -1 for the root
    Inertial inertial;      // in the link frame
    std::vector<Shape> shapes;    // collision
    std::vector<Visual> visuals;  // none: the renderer draws the collision shapes
  };
  struct Joint {
    std::string name;
    JointType type = JointType::kFixed;
    int parent = -1, child = -1;  // link indices
    Pose origin = Pose::Identity();  // T_parent_joint at q = 0 (joint frame = child link frame)
    Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
    double lower = 0, upper = 0;  // [rad] or [m]
    double effort = 0;            // [Nm] or [N]
    double velocity = 0;          // [rad/s] or [m/s]
  };
  std::vector<Link> links;
  std::vector<Joint> joints;
  int root = -1;
  int skipped_meshes = 0;  // mesh collisions have no primitive: counted, not silently dropped

  int link_index(const std::string& name) const;
  int joint_index(const std::string& name) const;
  // Parse a URDF file; false with a message on a missing/broken file.
  bool load(const std::string& urdf_path, std::string* err);
  // Graft a tool URDF (urdf/README.md): every tool link and joint is renamed `prefix` + name; the tool's
  // root link must then name an existing link (the mount frame, e.g. right_tool_mount_link): the tool's
  // joints hang from it and the tool's root link itself (no inertial) is dropped.
  bool graft(const Tree& tool, const std::string& prefix, std::string* err);
};

// How the wrist F/T reading is formed. Both give the wrench the tool side transmits to link 7; the test
// sim_ode/tests/ft_model_test.cpp holds them to each other in contact.
//   kNewtonEuler:   the tool is rigidly part of link 7's ODE body; after each step the reading is what the
//                   tool side's own Newton-Euler equations leave for the sensor to carry: its mass times its
//                   acceleration (the body's, moved to the tool's CoM) minus gravity and the contact forces on
//                   the tool's geoms. No constraint rows: the LCP is 6 rows smaller (45 instead of 51 for the
//                   arm pressing a surface), and its dense factorization ~30 % cheaper.
//   kJointFeedback: a separate tool body held by an ODE fixed joint; the reading is that joint's feedback
//                   (its constraint force). The reference the Newton-Euler reading is tested against.
enum class FtModel { kNewtonEuler, kJointFeedback };

struct ModelOptions {
  std::vector<std::string> actuated;          // joint names, in bus order
  std::vector<std::string> fingers;           // a gripper's finger joints (prismatic): own bodies and sliders
  std::map<std::string, double> locked;       // other movable joints: value [rad|m] (default 0)
  std::string ft_joint;       // fixed joint that is the wrist F/T sensor ("" = none)
  FtModel ft_model = FtModel::kNewtonEuler;
  std::string ft_frame_link;  // link whose frame is the measurement frame ("" = the F/T joint's child)
  Pose T_world_base = Pose::Identity();
  unsigned long robot_category = 1;            // ODE collide bits of the robot's geoms
  unsigned long robot_collides = ~0ul;
};

// The robot in an ODE world. Owns its bodies, joints and geoms (destroyed with the world/space).
class Model {
 public:
  struct Body {
    dBodyID body = nullptr;  // nullptr: static (world)
    int root_link = -1;
    double mass = 0.0;
  };
  struct ActJoint {
    int tree_joint = -1;
    dJointID joint = nullptr;     // hinge or slider (body1 = child, body2 = parent or world)
    dJointFeedback feedback{};    // to read the actuator torque along the axis
    Eigen::Vector3d axis = Eigen::Vector3d::UnitZ(), anchor = Eigen::Vector3d::Zero(), p_child = Eigen::Vector3d::Zero();
    int child_body = -1, parent_body = -1;
  };

  bool build(dWorldID world, dSpaceID space, const Tree& tree, const ModelOptions& opt, std::string* err);

  const Tree& tree() const { return tree_; }
  int num_joints() const { return static_cast<int>(act_.size()); }
  const Tree::Joint& joint_def(int i) const { return tree_.joints[static_cast<size_t>(act_[static_cast<size_t>(i)].tree_joint)]; }
  ActJoint& act(int i) { return act_[static_cast<size_t>(i)]; }
  double q(int i) const { return joint_position(act_[static_cast<size_t>(i)]); }  // joint position [rad|m]
  double qd(int i) const { return joint_rate(act_[static_cast<size_t>(i)]); }     // joint velocity [rad/s|m/s]
  // Torque [Nm] (force [N]) the actuator and its stops apply to the child along the axis, last step.
  double tau(int i) const { return joint_effort(act_[static_cast<size_t>(i)]); }
  // The gripper's fingers (ModelOptions::fingers, in that order): slider position [m], rate [m/s], and the force
  // its drive and stops apply to the finger along the axis [N] (+ = opening), last step.
  int num_fingers() const { return static_cast<int>(fingers_.size()); }
  const Tree::Joint& finger_def(int i) const { return tree_.joints[static_cast<size_t>(fingers_[static_cast<size_t>(i)].tree_joint)]; }
  ActJoint& finger(int i) { return fingers_[static_cast<size_t>(i)]; }
  double finger_q(int i) const { return joint_position(fingers_[static_cast<size_t>(i)]); }
  double finger_qd(int i) const { return joint_rate(fingers_[static_cast<size_t>(i)]); }
  double finger_force(int i) const { return joint_effort(fingers_[static_cast<size_t>(i)]); }
  int finger_of_geom(dGeomID g) const;  // the finger a collision geom belongs to, or -1
  // The body that carries the tool's housing (the F/T joint's child link): link 7's body (kNewtonEuler) or the
  // separate tool body (kJointFeedback). nullptr without an F/T joint.
  dBodyID tool_body() const;
  // Before each dWorldStep: remember every joint's axis, anchor and child CoM, the configuration ODE forms its
  // constraint Jacobian in, so tau() projects the feedback on the axis it was computed for (the axis a fast
  // joint has after the step leaks the hinge's normal reaction torques into the reading); and the F/T body's
  // pose and velocities, from which ft_wrench() takes the step's accelerations.
  void capture_joint_frames();

  // Teleport every body to the forward kinematics of q (and the fingers' positions [m], default 0; locked joints
  // at their values), velocities zero.
  void set_configuration(const std::vector<double>& q, const std::vector<double>& fingers = {});
  // World pose of any link from the current ODE state (static links: from the build pose).
  Pose link_pose(int link) const;
  // Forward kinematics from joint values alone (same tree, no ODE): T_world_link for every link.
  std::vector<Pose> fk(const std::vector<double>& q, const std::vector<double>& fingers = {}) const;

  bool has_ft() const { return ft_link_ >= 0; }
  FtModel ft_model() const { return opt_.ft_model; }
  int ft_sensor_link() const { return ft_link_; }
  // Is g a collision geom of the tool side (beyond the F/T joint)? Contacts on those load the sensor.
  bool is_tool_geom(dGeomID g) const;
  // Wrench the tool side applies to link 7 through the F/T joint over the last step of length h_s [s]:
  // moments about the sensor origin; (f [N], tau [Nm]) in the sensor frame. kNewtonEuler needs the step's
  // external forces on the tool side (its geoms' contacts, a grasp constraint on its body): their sum
  // f_contact_w [N] and moment about the world origin m_contact_w [Nm], world frame (kJointFeedback ignores
  // them: the joint's feedback already holds them). The tool side is every body beyond the F/T joint: the part
  // of link 7's body that is tool, and a gripper's fingers on their own bodies with their own accelerations.
  void ft_wrench(const Eigen::Vector3d& f_contact_w, const Eigen::Vector3d& m_contact_w, double h_s,
                 double wrench_sensor[6]) const;
  // Inertial of everything beyond the F/T joint, CoM and inertia in the sensor frame.
  Inertial tool_inertial() const { return tool_inertial_sensor_; }
  bool is_robot_geom(dGeomID g) const;
  const std::vector<dGeomID>& geoms() const { return geoms_; }
  std::vector<dBodyID> bodies() const {
    std::vector<dBodyID> b;
    for (const auto& x : bodies_)
      if (x.body) b.push_back(x.body);
    return b;
  }
  int link_index(const std::string& name) const { return tree_.link_index(name); }
  double total_moving_mass() const;

 private:
  // A tool-side body of its own beyond the F/T joint (kNewtonEuler: a gripper's finger): its inertial in its body
  // frame and its state before the last step.
  struct ToolPiece {
    int body = -1;
    Inertial in_body;
    Pose pose0 = Pose::Identity();
    Eigen::Vector3d v0 = Eigen::Vector3d::Zero(), w0 = Eigen::Vector3d::Zero();
  };
  static double joint_position(const ActJoint& a);
  static double joint_rate(const ActJoint& a);
  static double joint_effort(const ActJoint& a);
  void create_joint(dWorldID world, ActJoint* a);

  Tree tree_;
  ModelOptions opt_;
  std::vector<Body> bodies_;
  std::vector<int> link_body_;        // link -> body index
  std::vector<Pose> T_body_link_;     // link -> constant pose in its body
  std::vector<Pose> T_world_link0_;   // build pose (q = 0)
  std::vector<ActJoint> act_;
  std::vector<ActJoint> fingers_;
  std::vector<dGeomID> geoms_;
  std::vector<char> geom_is_tool_;    // per geoms_ entry
  std::vector<int> geom_finger_;      // per geoms_ entry: its finger, or -1
  std::vector<ToolPiece> ft_pieces_;  // kNewtonEuler: the tool side's bodies of their own
  dJointID ft_joint_ = nullptr;       // kJointFeedback only
  dJointFeedback ft_feedback_{};
  int ft_link_ = -1, ft_parent_body_ = -1, ft_child_body_ = -1;  // kNewtonEuler: parent == child body
  Inertial tool_inertial_sensor_;
  Inertial tool_inertial_body_;       // kNewtonEuler: the tool side in its ODE body's frame
  Eigen::Vector3d gravity_w_ = Eigen::Vector3d::Zero();
  Pose ft_body_pose0_ = Pose::Identity();  // kNewtonEuler: the F/T body before the last step
  Eigen::Vector3d ft_body_v0_ = Eigen::Vector3d::Zero(), ft_body_w0_ = Eigen::Vector3d::Zero();
};

// Pose helpers shared with the scene code.
Pose pose_from_xyz_rpy(const double xyz[3], const double rpy[3]);
void pose_to_ode(const Pose& T, dReal pos[3], dMatrix3 R);
Pose pose_from_body(dBodyID b);
// Combine inertials given in their own frames (T_frame_i) into one about its CoM in `frame`.
Inertial combine_inertials(const std::vector<std::pair<Pose, Inertial>>& parts);

}  // namespace tao::sim
