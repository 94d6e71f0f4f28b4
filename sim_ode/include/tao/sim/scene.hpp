// scene.hpp — a scene is data: one TOML file (sim_ode/scenes/*.toml) with the robot, physics, actuator and
// sensor parameters, materials, objects, perturbations and episode limits. New tasks add a file, not code.
// Every field, its unit and its default: sim_ode/README.md ("Scene files"). Paths are relative to the file.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "tao/sim/contact.hpp"
#include "tao/sim/ft_sensor.hpp"
#include "tao/sim/gripper.hpp"
#include "tao/sim/model.hpp"
#include "tao/sim/servo.hpp"

namespace tao::sim {

struct RobotSpec {
  std::string urdf;            // robot URDF (absolute after loading)
  std::string arm = "right";   // "right" | "left": which arm is actuated and on the bus
  std::string tool;            // tool URDF (absolute) or "" for the bare flange
  std::vector<std::string> actuated;  // default: the movable joints from the root to arm_<arm>_link7
  std::string flange_link;     // default arm_<arm>_link7
  std::string ft_joint;        // default <arm>_tool_mount_joint
  std::string ft_frame_link;   // default <arm>_ft_sensor_link
  FtModel ft_model = FtModel::kNewtonEuler;  // "newton_euler" | "joint_feedback" (model.hpp)
  std::map<std::string, double> locked;  // movable joints held at a value [rad|m]
  std::vector<double> q0;      // initial joint positions [rad], one per actuated joint (default 0)
  std::string material = "steel";        // material of every robot geom
  std::string tool_material;   // material of the tool's geoms (an eraser's felt); "" = `material`
  Pose T_world_base = Pose::Identity();
};

// kPump, kCucumber, kCan, kBin are tasks' objects: their task builds them (Task::build_object; a pump: the pump
// task, a cylinder of `size` radius x, length y along the pose's z; a cucumber: the peel or cut task; blind_box: a
// can of the task's mass, size = radius, height like a cylinder; an open bin, size = its outer box, walls of the
// task's thickness).
enum class ObjectKind { kBox, kSphere, kCylinder, kPlane, kPump, kCucumber, kCan, kBin };

struct PumpSpec {
  Eigen::Vector3d head_size{0.03, 0.03, 0.02};  // head box, full lengths [m]
  double head_mass = 0.05;       // [kg]
  double spring_k = 800.0;       // [N/m]
  double spring_c = 2.0;         // [N s/m]
  double preload = 0.005;        // spring pre-compression at rest [m]
  double travel_max = 0.015;     // hard stop: maximum compression [m]
  double dispense_travel = 0.010;  // compression that counts as "dispensed" [m]
  double force_limit = 25.0;     // contact force on the head that counts as "too hard" [N]
};

struct ObjectSpec {
  std::string name;
  ObjectKind kind = ObjectKind::kBox;
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  // box: full lengths; sphere: radius in x; cylinder, cucumber: radius x, length y [m]
  Pose pose = Pose::Identity();  // object frame in the world; plane: its z axis is the normal, through the origin
  bool fixed = true;             // static (no body) or free rigid body
  double mass = 0.0;             // [kg] (free bodies; uniform density inertia)
  std::string material = "default";
  Eigen::Vector3d colour{-1, -1, -1};  // what the cameras see [0..1]; negative: the material's, else render.default_colour
  PumpSpec pump;                 // kPump: base box of `size` at `pose`, head on top, moving along the pose's -z
};

struct PerturbationSpec {
  std::string kind;              // "pose_noise": at reset, object xyz += N(0, sigma^2) per axis
                                 // "push": constant external force on a free object during [t_start, t_end)
  std::string object;
  Eigen::Vector3d xyz_sigma = Eigen::Vector3d::Zero();  // [m]
  Eigen::Vector3d force = Eigen::Vector3d::Zero();      // world frame [N]
  double t_start = 0.0, t_end = 0.0;                    // [s]
};

// One of a task's own parameters ([task.params], read and checked by the task: Task::configure): a number,
// an array of numbers, an array of arrays of numbers (flattened row-major, `cols` per row), or a string.
struct TaskParam {
  std::vector<double> values;
  size_t cols = 0;               // arrays of arrays: the row length; 0 otherwise
  std::string text;
  bool is_text = false;
};

// One entry of the ID randomisation ([[task.id]]) or of the OOD perturbation ([[task.ood]]), applied to the
// scene before the world is built (tao/sim/variant.hpp). `params` are parameter paths ("object.pump.z",
// "material.felt.mu", "task.wear_work", "robot.tool": sim_ode/README.md "Variants"); one value (drawn once
// per entry: linked parameters move together) goes to each, times its gain (add only).
struct VaryEntry {
  enum class Op { kAdd = 0, kScale = 1, kSet = 2 };
  std::vector<std::string> params;
  std::vector<double> gains;     // one per param (default 1)
  Op op = Op::kAdd;
  double lo = 0.0, hi = 0.0;     // id: uniform in [lo, hi]; ood: lo = hi = the value
  std::string text;              // ood: set a text parameter (a tool URDF, a material name)
  bool is_text = false;
};

// The task the scene is (sim_ode/README.md "Tasks"): its process model and success criterion (tao/sim/task.hpp),
// its instruction, and the conditions of its trials as data.
struct TaskSpec {
  std::string name;              // "" = none (a physics scene: the episode ends at its duration); task_names()
  std::string instruction;       // the instruction text the policy gets
  std::string firmware_tool;     // the tool the firmware's config names for this task (its TCP, gravity
                                 // compensation); an OOD tool swap leaves it: the robot is not re-calibrated
  std::map<std::string, TaskParam> params;  // [task.params]: the task's own parameters
  std::vector<VaryEntry> id;     // [[task.id]]: the in-domain randomisation, drawn from the seed in file order
  std::vector<VaryEntry> ood;    // [[task.ood]]: the out-of-domain perturbation, applied on top of id
  // Set by apply_variant (variant.hpp): which variant the spec is and what was drawn ("param = value").
  std::string variant = "nominal";
  std::vector<std::string> conditions;
};

// A light of the cameras' scene ([[light]]; sim_ode/README.md "Cameras"). Its intensity over time:
// I(t) = I * f(t), f(t) = 1 - depth * (1 - cos(2 pi hz t + phase)) / 2 (between 1 and 1 - depth: a lamp that
// dims by `depth` at `hz`, the paper's "flickering light"); hz and depth are each drawn uniformly from their
// [lo, hi] range by the seed (lo == hi: fixed), the phase uniformly from [0, 2 pi) (render/lights.hpp: draw order).
struct LightSpec {
  bool point = false;                          // false: directional; true: a point light at `xyz` (no fall-off)
  Eigen::Vector3d direction{0.3, 0.2, -1.0};   // directional: the direction the light travels (world), normalised
  Eigen::Vector3d xyz{0.5, 0.0, 2.0};          // point: position [m], world
  Eigen::Vector3d colour{1, 1, 1};             // [0..1]
  double diffuse = 0.65;                       // Lambert term of this light [-]
  double ambient = 0.25;                       // its share of the ambient light [-] (it flickers with the light)
  double specular = 0.1;                       // Blinn-Phong highlight [-]
  double flicker_hz[2] = {0, 0};               // [Hz] range; 0: steady
  double flicker_depth[2] = {0, 0};            // [-] range in [0, 1]
};

// What the cameras see beyond the objects' colours ([render], [[light]]); only the renderer reads it.
struct RenderSpec {
  std::string cameras;                          // intrinsics file (absolute) or "": cameras.toml beside the URDF
  Eigen::Vector3d background{0.62, 0.66, 0.70}; // clear colour [0..1]
  bool floor = true;                            // a floor plane (visual only: the physics has none)
  double floor_z = -0.225;                      // [m] world: the bottom of the G1's base
  Eigen::Vector3d floor_colour{0.45, 0.42, 0.38};
  Eigen::Vector3d default_colour{0.6, 0.6, 0.6};  // objects and links without a colour
  std::map<std::string, Eigen::Vector3d> material_colour;  // [[material]] colour, by material name
  std::vector<LightSpec> lights;                // empty: a key light from above-front and a fill light
};

struct SceneSpec {
  std::string name;
  std::string path;              // the file it was read from
  double dt_control = 1e-3;      // control period [s]
  int substeps = 1;              // physics steps per control period
  Eigen::Vector3d gravity{0, 0, -9.81};  // [m/s^2]
  double joint_erp = 0.2;        // ODE global ERP for joints [-]
  double joint_cfm = 1e-9;       // ODE global CFM for joints [-]
  bool robot_contact_patch = true;  // robot/tool contacts: one point per pair at the patch centroid (contact.hpp)
  int solver_iterations = 0;     // 0: ODE's direct LCP solver (dWorldStep); N > 0: iterative (dWorldQuickStep, N sweeps)
  bool has_robot = true;
  RobotSpec robot;
  ServoParams servo;
  GripperParams gripper;         // the tool's fingers, if it has any (gripper.hpp)
  FtSensorParams ft;
  std::vector<Material> materials;
  std::vector<MaterialPair> pairs;
  std::vector<ObjectSpec> objects;
  std::vector<PerturbationSpec> perturbations;
  TaskSpec task;
  RenderSpec render;
  double duration_s = 10.0;      // episode limit [s]
  bool end_on_outcome = true;    // end the episode at the first success/failure event
  int cmd_timeout_cycles = 20;   // robot side: consecutive cycles without a command before the timeout fault
  double lockstep_timeout_s = 1.0;  // lockstep: wall time to wait for one command before faulting [s]
};

// Read a scene file. False with a message ("<file>: <key>: <problem>", or file:line:col for bad TOML) on a
// missing file, non-ASCII bytes, bad TOML, unknown keys, wrong types or out-of-range values; *out is then
// unspecified.
bool load_scene(const std::string& path, SceneSpec* out, std::string* err);
// The same from the file's text (fuzzing, tests): `path` names it in messages and is what relative paths in
// it resolve against.
bool load_scene_text(const std::string& text, const std::string& path, SceneSpec* out, std::string* err);

}  // namespace tao::sim
