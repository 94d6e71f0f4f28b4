// scene.cpp — TOML scene file -> SceneSpec, strict: unknown keys, wrong types and bad values are errors.
#include "tao/sim/scene.hpp"

#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>
#include <toml++/toml.h>

namespace tao::sim {

namespace {

namespace fs = std::filesystem;

// Collects the first error with the key path; every getter leaves the default when the key is absent.
class Reader {
 public:
  explicit Reader(std::string* err) : err_(err) {}
  bool ok() const { return ok_; }
  void error(const std::string& where, const std::string& msg) {
    if (!ok_) return;
    ok_ = false;
    if (err_) *err_ = where + ": " + msg;
  }
  void keys(const toml::table& t, const std::string& where, const std::set<std::string>& allowed) {
    for (const auto& [k, v] : t) {
      (void)v;
      if (!allowed.count(std::string(k.str()))) error(where + "." + std::string(k.str()), "unknown key");
    }
  }
  void num(const toml::table& t, const std::string& where, const char* key, double* out, double lo = -INFINITY,
           double hi = INFINITY) {
    const toml::node* n = t.get(key);
    if (!n) return;
    std::optional<double> v = n->value<double>();
    if (!v || n->is_boolean()) return error(where + "." + key, "expected a number");
    if (!std::isfinite(*v) || *v < lo || *v > hi) {
      std::ostringstream s;
      s << "value " << *v << " outside [" << lo << ", " << hi << "]";
      return error(where + "." + key, s.str());
    }
    *out = *v;
  }
  void integer(const toml::table& t, const std::string& where, const char* key, int* out, int lo, int hi) {
    const toml::node* n = t.get(key);
    if (!n) return;
    if (!n->is_integer()) return error(where + "." + key, "expected an integer");
    const int64_t v = *n->value<int64_t>();
    if (v < lo || v > hi) return error(where + "." + key, "value " + std::to_string(v) + " out of range");
    *out = static_cast<int>(v);
  }
  void boolean(const toml::table& t, const std::string& where, const char* key, bool* out) {
    const toml::node* n = t.get(key);
    if (!n) return;
    if (!n->is_boolean()) return error(where + "." + key, "expected true/false");
    *out = *n->value<bool>();
  }
  void str(const toml::table& t, const std::string& where, const char* key, std::string* out) {
    const toml::node* n = t.get(key);
    if (!n) return;
    if (!n->is_string()) return error(where + "." + key, "expected a string");
    *out = *n->value<std::string>();
  }
  void vec(const toml::table& t, const std::string& where, const char* key, double* out, size_t n_expected,
           double lo = -INFINITY, double hi = INFINITY) {
    const toml::node* n = t.get(key);
    if (!n) return;
    const toml::array* a = n->as_array();
    if (!a || a->size() != n_expected)
      return error(where + "." + key, "expected an array of " + std::to_string(n_expected) + " numbers");
    for (size_t i = 0; i < n_expected; ++i) {
      std::optional<double> v = (*a)[i].value<double>();
      if (!v || !std::isfinite(*v) || *v < lo || *v > hi)
        return error(where + "." + key + "[" + std::to_string(i) + "]", "not a number in range");
      out[i] = *v;
    }
  }
  void vec3(const toml::table& t, const std::string& where, const char* key, Eigen::Vector3d* out, double lo = -INFINITY,
            double hi = INFINITY) {
    vec(t, where, key, out->data(), 3, lo, hi);
  }
  void wrench(const toml::table& t, const std::string& where, const char* key, Wrench* out, double lo = -INFINITY) {
    vec(t, where, key, out->data(), 6, lo);
  }
  void pose(const toml::table& t, const std::string& where, Pose* out) {
    double xyz[3] = {0, 0, 0}, rpy[3] = {0, 0, 0};
    vec(t, where, "xyz", xyz, 3);
    vec(t, where, "rpy", rpy, 3);
    *out = pose_from_xyz_rpy(xyz, rpy);
  }
  const toml::table* table(const toml::table& t, const std::string& where, const char* key) {
    const toml::node* n = t.get(key);
    if (!n) return nullptr;
    if (!n->is_table()) {
      error(where + "." + key, "expected a table");
      return nullptr;
    }
    return n->as_table();
  }

 private:
  std::string* err_;
  bool ok_ = true;
};

std::string resolve(const fs::path& base, const std::string& p) {
  if (p.empty()) return p;
  fs::path q(p);
  return (q.is_absolute() ? q : (base / q)).lexically_normal().string();
}

}  // namespace

bool load_scene(const std::string& path, SceneSpec* out, std::string* err) {
  toml::table root;
  try {
    root = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << path << ":" << e.source().begin.line << ": " << e.description();
    if (err) *err = s.str();
    return false;
  }
  Reader r(err);
  SceneSpec sc;
  sc.path = path;
  const fs::path base = fs::path(path).parent_path();
  r.keys(root, path, {"scene", "physics", "robot", "servo", "ft_sensor", "material", "material_pair", "object",
                      "perturbation", "episode"});
  if (const toml::table* t = r.table(root, path, "scene")) {
    r.keys(*t, "scene", {"name"});
    r.str(*t, "scene", "name", &sc.name);
  }
  if (const toml::table* t = r.table(root, path, "physics")) {
    r.keys(*t, "physics", {"dt_control", "substeps", "gravity", "joint_erp", "joint_cfm", "solver_iterations",
                            "robot_contact_patch"});
    r.boolean(*t, "physics", "robot_contact_patch", &sc.robot_contact_patch);
    r.integer(*t, "physics", "solver_iterations", &sc.solver_iterations, 0, 10000);
    r.num(*t, "physics", "dt_control", &sc.dt_control, 1e-5, 0.1);
    r.integer(*t, "physics", "substeps", &sc.substeps, 1, 100);
    r.vec3(*t, "physics", "gravity", &sc.gravity, -100, 100);
    r.num(*t, "physics", "joint_erp", &sc.joint_erp, 0.0, 1.0);
    r.num(*t, "physics", "joint_cfm", &sc.joint_cfm, 0.0, 1.0);
  }
  sc.has_robot = root.contains("robot");
  if (const toml::table* t = r.table(root, path, "robot")) {
    RobotSpec& rb = sc.robot;
    r.keys(*t, "robot", {"urdf", "arm", "tool", "actuated", "flange_link", "ft_joint", "ft_frame_link", "ft_model", "locked",
                         "q0", "material", "base_xyz", "base_rpy"});
    r.str(*t, "robot", "urdf", &rb.urdf);
    rb.urdf = resolve(base, rb.urdf);
    r.str(*t, "robot", "arm", &rb.arm);
    if (rb.arm != "right" && rb.arm != "left") r.error("robot.arm", "must be \"right\" or \"left\"");
    r.str(*t, "robot", "tool", &rb.tool);
    rb.tool = resolve(base, rb.tool);
    rb.flange_link = "arm_" + rb.arm + "_link7";
    rb.ft_joint = rb.arm + "_tool_mount_joint";
    rb.ft_frame_link = rb.arm + "_ft_sensor_link";
    r.str(*t, "robot", "flange_link", &rb.flange_link);
    r.str(*t, "robot", "ft_joint", &rb.ft_joint);
    r.str(*t, "robot", "ft_frame_link", &rb.ft_frame_link);
    std::string ft_model = "newton_euler";
    r.str(*t, "robot", "ft_model", &ft_model);
    if (ft_model == "joint_feedback") rb.ft_model = FtModel::kJointFeedback;
    else if (ft_model != "newton_euler") r.error("robot.ft_model", "must be \"newton_euler\" or \"joint_feedback\"");
    r.str(*t, "robot", "material", &rb.material);
    if (const toml::node* n = t->get("actuated")) {
      const toml::array* a = n->as_array();
      if (!a) r.error("robot.actuated", "expected an array of joint names");
      for (size_t i = 0; a && i < a->size(); ++i) {
        std::optional<std::string> s = (*a)[i].value<std::string>();
        if (!s) r.error("robot.actuated", "expected joint names");
        else rb.actuated.push_back(*s);
      }
    }
    if (const toml::table* l = r.table(*t, "robot", "locked")) {
      for (const auto& [k, v] : *l) {
        std::optional<double> d = v.value<double>();
        if (!d || !std::isfinite(*d)) r.error("robot.locked." + std::string(k.str()), "expected a number");
        else rb.locked[std::string(k.str())] = *d;
      }
    }
    if (const toml::node* n = t->get("q0")) {
      const toml::array* a = n->as_array();
      if (!a) r.error("robot.q0", "expected an array of numbers [rad]");
      for (size_t i = 0; a && i < a->size(); ++i) {
        std::optional<double> d = (*a)[i].value<double>();
        if (!d || !std::isfinite(*d)) r.error("robot.q0", "expected numbers [rad]");
        else rb.q0.push_back(*d);
      }
    }
    double xyz[3] = {0, 0, 0}, rpy[3] = {0, 0, 0};
    r.vec(*t, "robot", "base_xyz", xyz, 3);
    r.vec(*t, "robot", "base_rpy", rpy, 3);
    rb.T_world_base = pose_from_xyz_rpy(xyz, rpy);
    if (rb.urdf.empty()) r.error("robot.urdf", "missing");
  }
  if (const toml::table* t = r.table(root, path, "servo")) {
    r.keys(*t, "servo", {"kp", "effort_scale", "velocity_scale", "coulomb", "viscous", "latency_cycles"});
    r.num(*t, "servo", "kp", &sc.servo.kp, 0.0, 1e4);
    r.num(*t, "servo", "effort_scale", &sc.servo.effort_scale, 0.0, 10.0);
    r.num(*t, "servo", "velocity_scale", &sc.servo.velocity_scale, 0.0, 10.0);
    r.num(*t, "servo", "coulomb", &sc.servo.coulomb, 0.0, 1e3);
    r.num(*t, "servo", "viscous", &sc.servo.viscous, 0.0, 1e3);
    r.integer(*t, "servo", "latency_cycles", &sc.servo.latency_cycles, 0, 1000);
  }
  if (const toml::table* t = r.table(root, path, "ft_sensor")) {
    r.keys(*t, "ft_sensor", {"bias", "noise_sigma", "drift_sigma", "resolution", "range"});
    r.wrench(*t, "ft_sensor", "bias", &sc.ft.bias);
    r.wrench(*t, "ft_sensor", "noise_sigma", &sc.ft.noise_sigma, 0.0);
    r.wrench(*t, "ft_sensor", "drift_sigma", &sc.ft.drift_sigma, 0.0);
    r.wrench(*t, "ft_sensor", "resolution", &sc.ft.resolution, 0.0);
    r.wrench(*t, "ft_sensor", "range", &sc.ft.range, 0.0);
  }
  auto each = [&](const char* key, auto&& fn) {
    const toml::node* n = root.get(key);
    if (!n) return;
    const toml::array* a = n->as_array();
    if (!a) return r.error(key, "expected [[" + std::string(key) + "]] tables");
    for (size_t i = 0; i < a->size(); ++i) {
      const toml::table* t = (*a)[i].as_table();
      const std::string where = std::string(key) + "[" + std::to_string(i) + "]";
      if (!t) return r.error(where, "expected a table");
      fn(*t, where);
    }
  };
  each("material", [&](const toml::table& t, const std::string& w) {
    Material m;
    r.keys(t, w, {"name", "stiffness", "damping", "mu"});
    r.str(t, w, "name", &m.name);
    r.num(t, w, "stiffness", &m.stiffness, 1.0, 1e12);
    r.num(t, w, "damping", &m.damping, 1e-6, 1e9);
    r.num(t, w, "mu", &m.mu, 0.0, 10.0);
    if (m.name.empty()) r.error(w + ".name", "missing");
    sc.materials.push_back(m);
  });
  each("material_pair", [&](const toml::table& t, const std::string& w) {
    MaterialPair p;
    r.keys(t, w, {"a", "b", "mu"});
    r.str(t, w, "a", &p.a);
    r.str(t, w, "b", &p.b);
    r.num(t, w, "mu", &p.mu, 0.0, 10.0);
    sc.pairs.push_back(p);
  });
  each("object", [&](const toml::table& t, const std::string& w) {
    ObjectSpec o;
    r.keys(t, w, {"name", "kind", "size", "xyz", "rpy", "fixed", "mass", "material", "head_size", "head_mass",
                  "spring_k", "spring_c", "preload", "travel_max", "dispense_travel", "force_limit"});
    r.str(t, w, "name", &o.name);
    std::string kind = "box";
    r.str(t, w, "kind", &kind);
    static const std::map<std::string, ObjectKind> kinds = {{"box", ObjectKind::kBox},
                                                            {"sphere", ObjectKind::kSphere},
                                                            {"cylinder", ObjectKind::kCylinder},
                                                            {"plane", ObjectKind::kPlane},
                                                            {"pump", ObjectKind::kPump}};
    if (!kinds.count(kind)) r.error(w + ".kind", "unknown kind '" + kind + "' (box, sphere, cylinder, plane, pump)");
    else o.kind = kinds.at(kind);
    r.vec3(t, w, "size", &o.size, 0.0, 100.0);
    r.pose(t, w, &o.pose);
    r.boolean(t, w, "fixed", &o.fixed);
    r.num(t, w, "mass", &o.mass, 0.0, 1e4);
    r.str(t, w, "material", &o.material);
    PumpSpec& p = o.pump;
    r.vec3(t, w, "head_size", &p.head_size, 1e-4, 1.0);
    r.num(t, w, "head_mass", &p.head_mass, 1e-3, 10.0);
    r.num(t, w, "spring_k", &p.spring_k, 0.0, 1e6);
    r.num(t, w, "spring_c", &p.spring_c, 0.0, 1e4);
    r.num(t, w, "preload", &p.preload, 0.0, 1.0);
    r.num(t, w, "travel_max", &p.travel_max, 1e-4, 1.0);
    r.num(t, w, "dispense_travel", &p.dispense_travel, 0.0, 1.0);
    r.num(t, w, "force_limit", &p.force_limit, 0.0, 1e5);
    if (o.name.empty()) r.error(w + ".name", "missing");
    if (o.kind != ObjectKind::kPlane && o.kind != ObjectKind::kPump && o.size.minCoeff() <= 0 &&
        !(o.kind == ObjectKind::kSphere && o.size.x() > 0) && !(o.kind == ObjectKind::kCylinder && o.size.x() > 0 && o.size.y() > 0))
      r.error(w + ".size", "must be positive");
    if (!o.fixed && o.mass <= 0) r.error(w + ".mass", "a free object needs a positive mass");
    if (o.kind == ObjectKind::kPump && p.dispense_travel > p.travel_max)
      r.error(w + ".dispense_travel", "beyond travel_max: the pump could never dispense");
    for (const auto& other : sc.objects)
      if (other.name == o.name) r.error(w + ".name", "duplicate object name '" + o.name + "'");
    sc.objects.push_back(o);
  });
  each("perturbation", [&](const toml::table& t, const std::string& w) {
    PerturbationSpec p;
    r.keys(t, w, {"kind", "object", "xyz_sigma", "force", "t_start", "t_end"});
    r.str(t, w, "kind", &p.kind);
    r.str(t, w, "object", &p.object);
    r.vec3(t, w, "xyz_sigma", &p.xyz_sigma, 0.0, 10.0);
    r.vec3(t, w, "force", &p.force, -1e4, 1e4);
    r.num(t, w, "t_start", &p.t_start, 0.0);
    r.num(t, w, "t_end", &p.t_end, 0.0);
    if (p.kind != "pose_noise" && p.kind != "push") r.error(w + ".kind", "unknown perturbation '" + p.kind + "'");
    bool found = false;
    for (const auto& o : sc.objects) found = found || o.name == p.object;
    if (!found) r.error(w + ".object", "no object named '" + p.object + "'");
    sc.perturbations.push_back(p);
  });
  if (const toml::table* t = r.table(root, path, "episode")) {
    r.keys(*t, "episode", {"duration_s", "end_on_outcome", "cmd_timeout_cycles", "lockstep_timeout_s"});
    r.num(*t, "episode", "duration_s", &sc.duration_s, 0.0, 1e6);
    r.boolean(*t, "episode", "end_on_outcome", &sc.end_on_outcome);
    r.integer(*t, "episode", "cmd_timeout_cycles", &sc.cmd_timeout_cycles, 1, 1000000);
    r.num(*t, "episode", "lockstep_timeout_s", &sc.lockstep_timeout_s, 1e-3, 3600);
  }
  if (!r.ok()) return false;
  *out = sc;
  return true;
}

}  // namespace tao::sim
