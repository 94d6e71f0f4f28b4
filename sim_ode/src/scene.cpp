// scene.cpp — TOML scene file -> SceneSpec, strict: unknown keys, wrong types and bad values are errors. The
// TOML rules and messages are the project's strict reader (common/toml, tao/strict_toml.hpp); the policy here:
// every key is optional (absent: SceneSpec's documented default stays), every number finite and in its range.
#include "tao/sim/scene.hpp"

#include <cmath>
#include <filesystem>
#include <set>

#include "tao/sim/task.hpp"
#include "tao/sim/variant.hpp"
#include "tao/strict_toml.hpp"

namespace tao::sim {

namespace {

namespace fs = std::filesystem;
namespace st = tao::strict_toml;

// Optional keys of a table, read into their defaults' places; the first error (with the key path) is kept.
class Reader {
 public:
  explicit Reader(const std::string& path) : fields_(path + ": ") {}
  bool ok() const { return fields_.ok(); }
  const std::string& message() const { return fields_.error(); }
  void error(const std::string& where, const std::string& msg) { fields_.fail(where, msg); }
  void keys(const toml::table& t, const std::string& where, const std::set<std::string>& allowed) {
    fields_.only_keys(t, where, allowed);
  }
  void num(const toml::table& t, const std::string& where, const char* key, double* out, double lo = -INFINITY,
           double hi = INFINITY) {
    const st::Range range{lo, hi};
    if (const toml::node* n = t.get(key)) fields_.number(*n, st::key_path(where, key), "", out, &range);
  }
  void integer(const toml::table& t, const std::string& where, const char* key, int* out, int lo, int hi) {
    int64_t v = 0;
    if (const toml::node* n = t.get(key); n && fields_.integer(*n, st::key_path(where, key), lo, hi, &v))
      *out = static_cast<int>(v);
  }
  void boolean(const toml::table& t, const std::string& where, const char* key, bool* out) {
    if (const toml::node* n = t.get(key)) fields_.boolean(*n, st::key_path(where, key), out);
  }
  void str(const toml::table& t, const std::string& where, const char* key, std::string* out) {
    if (const toml::node* n = t.get(key)) fields_.string(*n, st::key_path(where, key), out);
  }
  // One of `names`; *out keeps its default when the key is absent.
  template <size_t N>
  void choice(const toml::table& t, const std::string& where, const char* key, const char* const (&names)[N], int* out) {
    if (const toml::node* n = t.get(key)) fields_.choice(*n, st::key_path(where, key), names, N, out);
  }
  void choice(const toml::node& n, const std::string& field, const std::vector<const char*>& names, int* out) {
    fields_.choice(n, field, names.data(), names.size(), out);
  }
  void vec(const toml::table& t, const std::string& where, const char* key, double* out, size_t n_expected,
           double lo = -INFINITY, double hi = INFINITY) {
    const st::Range range{lo, hi};
    if (const toml::node* n = t.get(key)) fields_.numbers(*n, st::key_path(where, key), n_expected, "", out, &range);
  }
  void vec3(const toml::table& t, const std::string& where, const char* key, Eigen::Vector3d* out, double lo = -INFINITY,
            double hi = INFINITY) {
    vec(t, where, key, out->data(), 3, lo, hi);
  }
  void wrench(const toml::table& t, const std::string& where, const char* key, Wrench* out, double lo = -INFINITY) {
    vec(t, where, key, out->data(), 6, lo);
  }
  // A list of any length: numbers (finite) or strings.
  void list(const toml::table& t, const std::string& where, const char* key, std::vector<double>* out) {
    const toml::node* n = t.get(key);
    if (!n) return;
    const std::string f = st::key_path(where, key);
    const toml::array* a = n->as_array();
    if (!a) return error(f, "expected an array of numbers, got " + st::type_name(*n));
    const st::Range finite;
    for (size_t i = 0; i < a->size(); ++i) {
      double v = 0;
      if (fields_.number(*a->get(i), f + "[" + std::to_string(i) + "]", "", &v, &finite)) out->push_back(v);
    }
  }
  void list(const toml::table& t, const std::string& where, const char* key, std::vector<std::string>* out) {
    const toml::node* n = t.get(key);
    if (!n) return;
    const std::string f = st::key_path(where, key);
    const toml::array* a = n->as_array();
    if (!a) return error(f, "expected an array of strings, got " + st::type_name(*n));
    for (size_t i = 0; i < a->size(); ++i) {
      std::string v;
      if (fields_.string(*a->get(i), f + "[" + std::to_string(i) + "]", &v)) out->push_back(v);
    }
  }
  void pose(const toml::table& t, const std::string& where, Pose* out) {
    double xyz[3] = {0, 0, 0}, rpy[3] = {0, 0, 0};
    vec(t, where, "xyz", xyz, 3);
    vec(t, where, "rpy", rpy, 3);
    *out = pose_from_xyz_rpy(xyz, rpy);
  }
  // A task parameter: a number, a string, an array of numbers, or an array of equally long arrays of numbers.
  void task_param(const toml::node& n, const std::string& f, TaskParam* out) {
    double v = 0;
    if (n.is_string()) {
      out->is_text = fields_.string(n, f, &out->text);
    } else if (st::number(n, &v)) {
      const st::Range finite;
      if (fields_.number(n, f, "", &v, &finite)) out->values.push_back(v);
    } else if (const toml::array* a = n.as_array()) {
      const st::Range finite;
      for (size_t i = 0; i < a->size(); ++i) {
        const std::string fi = f + "[" + std::to_string(i) + "]";
        if (const toml::array* row = a->get(i)->as_array()) {
          if (i == 0) out->cols = row->size();
          if (row->size() != out->cols || out->cols == 0)
            return error(fi, "rows of " + std::to_string(out->cols) + " numbers expected, got " + std::to_string(row->size()));
          for (size_t j = 0; j < row->size(); ++j)
            if (fields_.number(*row->get(j), fi + "[" + std::to_string(j) + "]", "", &v, &finite)) out->values.push_back(v);
        } else if (out->cols > 0) {
          return error(fi, "expected an array (a row), got " + st::type_name(*a->get(i)));
        } else if (fields_.number(*a->get(i), fi, "", &v, &finite)) {
          out->values.push_back(v);
        }
      }
    } else {
      error(f, "expected a number, a string or an array of numbers, got " + st::type_name(n));
    }
  }
  // A [[task.id]] (id: ranges [lo, hi]) or [[task.ood]] (values) entry: param(s), one of add / scale / set, gain.
  void vary(const toml::table& t, const std::string& w, bool id, VaryEntry* e) {
    keys(t, w, {"param", "add", "scale", "set", "gain"});
    if (const toml::node* p = t.get("param")) {
      if (p->is_string()) {
        std::string s;
        if (fields_.string(*p, w + ".param", &s)) e->params.push_back(s);
      } else {
        list(t, w, "param", &e->params);
      }
    }
    if (e->params.empty()) return error(w + ".param", "missing (a parameter path or an array of them)");
    const char* ops[] = {"add", "scale", "set"};
    int found = 0;
    for (int i = 0; i < 3; ++i) {
      const toml::node* v = t.get(ops[i]);
      if (!v) continue;
      ++found;
      e->op = static_cast<VaryEntry::Op>(i);
      const std::string f = w + "." + ops[i];
      const st::Range finite;
      if (!id && v->is_string() && e->op == VaryEntry::Op::kSet) {
        e->is_text = fields_.string(*v, f, &e->text);
      } else if (id) {
        double lh[2] = {0, 0};
        if (fields_.numbers(*v, f, 2, "", lh, &finite)) {
          if (lh[0] > lh[1]) error(f, "a range [lo, hi] with lo <= hi");
          e->lo = lh[0];
          e->hi = lh[1];
        }
      } else if (fields_.number(*v, f, "", &e->lo, &finite)) {
        e->hi = e->lo;
      }
    }
    if (found != 1) return error(w, "exactly one of add, scale, set");
    e->gains.assign(e->params.size(), 1.0);
    if (t.get("gain")) {
      if (e->op != VaryEntry::Op::kAdd) return error(w + ".gain", "only with add");
      e->gains.clear();
      list(t, w, "gain", &e->gains);
      if (e->gains.size() != e->params.size()) error(w + ".gain", "one gain per param");
    }
  }
  const toml::table* table(const toml::table& t, const std::string& where, const char* key) {
    const toml::node* n = t.get(key);
    return n ? fields_.table(*n, st::key_path(where, key)) : nullptr;
  }
  // Element i of an array of tables ([[key]]), named `where` ("object[2]").
  const toml::table* table(const toml::array& a, const std::string& where, size_t i) {
    return fields_.table(*a.get(i), where);
  }

 private:
  st::Fields fields_;
};

std::string resolve(const fs::path& base, const std::string& p) {
  if (p.empty()) return p;
  fs::path q(p);
  return (q.is_absolute() ? q : (base / q)).lexically_normal().string();
}

// The cameras' part of a scene: [render] and [[light]] (scene.hpp RenderSpec, LightSpec).
void read_render(const toml::table& root, const fs::path& base, Reader* rd, RenderSpec* out) {
  Reader& r = *rd;
  if (const toml::table* t = r.table(root, "", "render")) {
    r.keys(*t, "render", {"cameras", "background", "floor", "floor_z", "floor_colour", "default_colour"});
    r.str(*t, "render", "cameras", &out->cameras);
    out->cameras = resolve(base, out->cameras);
    r.vec3(*t, "render", "background", &out->background, 0.0, 1.0);
    r.boolean(*t, "render", "floor", &out->floor);
    r.num(*t, "render", "floor_z", &out->floor_z, -100.0, 100.0);
    r.vec3(*t, "render", "floor_colour", &out->floor_colour, 0.0, 1.0);
    r.vec3(*t, "render", "default_colour", &out->default_colour, 0.0, 1.0);
  }
  const toml::node* n = root.get("light");
  if (!n) return;
  const toml::array* a = n->as_array();
  if (!a) return r.error("light", "expected [[light]] tables, got " + st::type_name(*n));
  if (a->size() > 4) r.error("light", std::to_string(a->size()) + " lights: the renderer takes at most 4");
  for (size_t i = 0; i < a->size(); ++i) {
    const std::string w = "light[" + std::to_string(i) + "]";
    const toml::table* t = r.table(*a, w, i);
    if (!t) continue;
    LightSpec l;
    r.keys(*t, w, {"kind", "direction", "xyz", "colour", "diffuse", "ambient", "specular", "flicker_hz", "flicker_depth"});
    static const char* const kKinds[] = {"directional", "point"};
    int kind = 0;
    r.choice(*t, w, "kind", kKinds, &kind);
    l.point = kind == 1;
    r.vec3(*t, w, "direction", &l.direction, -1e3, 1e3);
    r.vec3(*t, w, "xyz", &l.xyz, -1e3, 1e3);
    r.vec3(*t, w, "colour", &l.colour, 0.0, 1.0);
    r.num(*t, w, "diffuse", &l.diffuse, 0.0, 10.0);
    r.num(*t, w, "ambient", &l.ambient, 0.0, 10.0);
    r.num(*t, w, "specular", &l.specular, 0.0, 10.0);
    // A number (fixed) or [lo, hi] (drawn by the seed).
    auto range = [&](const char* key, double* lohi, double hi) {
      const toml::node* v = t->get(key);
      if (!v) return;
      if (v->is_array()) {
        r.vec(*t, w, key, lohi, 2, 0.0, hi);
      } else {
        r.num(*t, w, key, &lohi[0], 0.0, hi);
        lohi[1] = lohi[0];
      }
      if (lohi[0] > lohi[1]) r.error(w + "." + key, "range [lo, hi] with lo > hi");
    };
    range("flicker_hz", l.flicker_hz, 1000.0);
    range("flicker_depth", l.flicker_depth, 1.0);
    if (!l.point && l.direction.norm() < 1e-9) r.error(w + ".direction", "must not be zero");
    if (l.direction.norm() > 0) l.direction.normalize();
    out->lights.push_back(l);
  }
}

}  // namespace

bool load_scene(const std::string& path, SceneSpec* out, std::string* err) {
  std::string text;
  return st::read_file(path, &text, err) && load_scene_text(text, path, out, err);
}

bool load_scene_text(const std::string& text, const std::string& path, SceneSpec* out, std::string* err) {
  toml::table root;
  if (!st::parse(text, path, "scene file", &root, err)) return false;
  Reader r(path);
  SceneSpec sc;
  sc.path = path;
  const fs::path base = fs::path(path).parent_path();
  r.keys(root, "", {"scene", "physics", "robot", "servo", "gripper", "ft_sensor", "material", "material_pair",
                    "object", "perturbation", "task", "episode", "render", "light"});
  if (const toml::table* t = r.table(root, "", "scene")) {
    r.keys(*t, "scene", {"name"});
    r.str(*t, "scene", "name", &sc.name);
  }
  if (const toml::table* t = r.table(root, "", "physics")) {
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
  if (const toml::table* t = r.table(root, "", "robot")) {
    RobotSpec& rb = sc.robot;
    r.keys(*t, "robot", {"urdf", "arm", "tool", "tool_material", "actuated", "flange_link", "ft_joint", "ft_frame_link",
                         "ft_model", "locked", "q0", "material", "base_xyz", "base_rpy"});
    r.str(*t, "robot", "urdf", &rb.urdf);
    rb.urdf = resolve(base, rb.urdf);
    static const char* const kArms[] = {"right", "left"};
    int arm = 0;
    r.choice(*t, "robot", "arm", kArms, &arm);
    rb.arm = kArms[arm];
    r.str(*t, "robot", "tool", &rb.tool);
    rb.tool = resolve(base, rb.tool);
    rb.flange_link = "arm_" + rb.arm + "_link7";
    rb.ft_joint = rb.arm + "_tool_mount_joint";
    rb.ft_frame_link = rb.arm + "_ft_sensor_link";
    r.str(*t, "robot", "flange_link", &rb.flange_link);
    r.str(*t, "robot", "ft_joint", &rb.ft_joint);
    r.str(*t, "robot", "ft_frame_link", &rb.ft_frame_link);
    static const char* const kFtModels[] = {"newton_euler", "joint_feedback"};  // FtModel's order
    int ft_model = static_cast<int>(rb.ft_model);
    r.choice(*t, "robot", "ft_model", kFtModels, &ft_model);
    rb.ft_model = static_cast<FtModel>(ft_model);
    r.str(*t, "robot", "material", &rb.material);
    r.str(*t, "robot", "tool_material", &rb.tool_material);
    r.list(*t, "robot", "actuated", &rb.actuated);
    if (const toml::table* l = r.table(*t, "robot", "locked"))
      for (const auto& [k, v] : *l) {
        (void)v;
        double value = 0;
        const std::string key(k.str());
        r.num(*l, "robot.locked", key.c_str(), &value);
        rb.locked[key] = value;
      }
    r.list(*t, "robot", "q0", &rb.q0);
    double xyz[3] = {0, 0, 0}, rpy[3] = {0, 0, 0};
    r.vec(*t, "robot", "base_xyz", xyz, 3);
    r.vec(*t, "robot", "base_rpy", rpy, 3);
    rb.T_world_base = pose_from_xyz_rpy(xyz, rpy);
    if (rb.urdf.empty()) r.error("robot.urdf", "missing");
  }
  // What the arm's servos and the gripper's finger drive share: the position gain [1/s], the scales of the URDF's
  // effort and velocity limits, the dry friction when disabled.
  auto drive = [&r](const toml::table& t, const char* w, double* kp, double* effort, double* velocity, double* coulomb) {
    r.num(t, w, "kp", kp, 0.0, 1e4);
    r.num(t, w, "effort_scale", effort, 0.0, 10.0);
    r.num(t, w, "velocity_scale", velocity, 0.0, 10.0);
    r.num(t, w, "coulomb", coulomb, 0.0, 1e3);
  };
  if (const toml::table* t = r.table(root, "", "servo")) {
    r.keys(*t, "servo", {"kp", "effort_scale", "velocity_scale", "coulomb", "viscous", "latency_cycles"});
    drive(*t, "servo", &sc.servo.kp, &sc.servo.effort_scale, &sc.servo.velocity_scale, &sc.servo.coulomb);
    r.num(*t, "servo", "viscous", &sc.servo.viscous, 0.0, 1e3);
    r.integer(*t, "servo", "latency_cycles", &sc.servo.latency_cycles, 0, 1000);
  }
  if (const toml::table* t = r.table(root, "", "gripper")) {
    r.keys(*t, "gripper", {"kp", "effort_scale", "velocity_scale", "coulomb", "opening0", "grasp_force",
                           "release_force"});
    drive(*t, "gripper", &sc.gripper.kp, &sc.gripper.effort_scale, &sc.gripper.velocity_scale, &sc.gripper.coulomb);
    r.num(*t, "gripper", "opening0", &sc.gripper.opening0, 0.0, 1.0);
    r.num(*t, "gripper", "grasp_force", &sc.gripper.grasp_force, 0.0, 1e3);
    r.num(*t, "gripper", "release_force", &sc.gripper.release_force, 0.0, 1e3);
    if (sc.gripper.release_force > sc.gripper.grasp_force)
      r.error("gripper.release_force", "must not exceed gripper.grasp_force (the grasp would release as it engages)");
  }
  if (const toml::table* t = r.table(root, "", "ft_sensor")) {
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
    if (!a) return r.error(key, "expected [[" + std::string(key) + "]] tables, got " + st::type_name(*n));
    for (size_t i = 0; i < a->size(); ++i) {
      const std::string where = std::string(key) + "[" + std::to_string(i) + "]";
      if (const toml::table* t = r.table(*a, where, i)) fn(*t, where);
    }
  };
  each("material", [&](const toml::table& t, const std::string& w) {
    Material m;
    r.keys(t, w, {"name", "stiffness", "damping", "mu", "colour"});
    r.str(t, w, "name", &m.name);
    if (t.contains("colour")) {
      Eigen::Vector3d c(-1, -1, -1);
      r.vec3(t, w, "colour", &c, 0.0, 1.0);
      sc.render.material_colour[m.name] = c;
    }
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
    r.keys(t, w, {"name", "kind", "size", "xyz", "rpy", "fixed", "mass", "material", "colour", "head_size", "head_mass",
                  "spring_k", "spring_c", "preload", "travel_max", "dispense_travel", "force_limit"});
    r.vec3(t, w, "colour", &o.colour, 0.0, 1.0);
    r.str(t, w, "name", &o.name);
    static const char* const kKinds[] = {"box", "sphere", "cylinder", "plane", "pump", "cucumber", "can", "bin"};  // ObjectKind's order
    int kind = static_cast<int>(o.kind);
    r.choice(t, w, "kind", kKinds, &kind);
    o.kind = static_cast<ObjectKind>(kind);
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
        !(o.kind == ObjectKind::kSphere && o.size.x() > 0) &&
        !((o.kind == ObjectKind::kCylinder || o.kind == ObjectKind::kCucumber || o.kind == ObjectKind::kCan) &&
          o.size.x() > 0 && o.size.y() > 0))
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
  if (const toml::table* t = r.table(root, "", "task")) {
    r.keys(*t, "task", {"name", "instruction", "firmware_tool", "params", "id", "ood"});
    const std::vector<const char*>& names = task_names();
    int task = -1;
    if (const toml::node* n = t->get("name")) r.choice(*n, "task.name", names, &task);
    else r.error("task.name", "missing (one of the tasks: " + st::quoted_list(names.data(), names.size()) + ")");
    if (task >= 0) sc.task.name = names[static_cast<size_t>(task)];
    r.str(*t, "task", "instruction", &sc.task.instruction);
    r.str(*t, "task", "firmware_tool", &sc.task.firmware_tool);
    if (const toml::table* p = r.table(*t, "task", "params"))
      for (const auto& [k, v] : *p) r.task_param(v, "task.params." + std::string(k.str()), &sc.task.params[std::string(k.str())]);
    for (const char* list : {"id", "ood"}) {
      const toml::node* n = t->get(list);
      if (!n) continue;
      const std::string where = std::string("task.") + list;
      const toml::array* a = n->as_array();
      if (!a) {
        r.error(where, "expected [[" + where + "]] tables, got " + st::type_name(*n));
        continue;
      }
      for (size_t i = 0; i < a->size(); ++i) {
        const std::string w = where + "[" + std::to_string(i) + "]";
        if (const toml::table* e = r.table(*a, w, i))
          r.vary(*e, w, list[0] == 'i', list[0] == 'i' ? &sc.task.id.emplace_back() : &sc.task.ood.emplace_back());
      }
    }
    // The task checks its own parameters (names, ranges): a bad one is an error of the scene file.
    if (task >= 0 && r.ok()) {
      std::string terr;
      if (!make_task(sc.task.name)->configure(sc.task, &terr)) r.error("task", terr);
    }
  }
  // A pump is the pump task's object (its spring head and outcome are the task's process model): one pump,
  // in a scene that names the task.
  int pumps = 0;
  for (size_t i = 0; i < sc.objects.size(); ++i)
    if (sc.objects[i].kind == ObjectKind::kPump) {
      if (sc.task.name != "pump") r.error("object[" + std::to_string(i) + "].kind", "a pump needs [task] name = \"pump\"");
      else if (++pumps > 1) r.error("object[" + std::to_string(i) + "].kind", "the pump task runs one pump");
    }
  if (sc.task.name == "pump" && pumps == 0) r.error("task.name", "the pump task needs an object of kind \"pump\"");
  // A cucumber is the peel or the cut task's object (its skin, its flesh are their process models): one, in a
  // scene that names one of them.
  const bool knife_or_peeler = sc.task.name == "peel" || sc.task.name == "cut";
  int cucumbers = 0;
  for (size_t i = 0; i < sc.objects.size(); ++i)
    if (sc.objects[i].kind == ObjectKind::kCucumber) {
      if (!knife_or_peeler) r.error("object[" + std::to_string(i) + "].kind", "a cucumber needs [task] name = \"peel\" or \"cut\"");
      else if (++cucumbers > 1) r.error("object[" + std::to_string(i) + "].kind", "the " + sc.task.name + " task runs one cucumber");
    }
  if (knife_or_peeler && cucumbers == 0) r.error("task.name", "the " + sc.task.name + " task needs an object of kind \"cucumber\"");
  // Cans and bins are blind_box's objects (the task builds them with its masses and walls).
  for (size_t i = 0; i < sc.objects.size(); ++i)
    if ((sc.objects[i].kind == ObjectKind::kCan || sc.objects[i].kind == ObjectKind::kBin) && sc.task.name != "blind_box")
      r.error("object[" + std::to_string(i) + "].kind", "cans and bins need [task] name = \"blind_box\"");
  read_render(root, base, &r, &sc.render);
  if (const toml::table* t = r.table(root, "", "episode")) {
    r.keys(*t, "episode", {"duration_s", "end_on_outcome", "cmd_timeout_cycles", "lockstep_timeout_s"});
    r.num(*t, "episode", "duration_s", &sc.duration_s, 0.0, 1e6);
    r.boolean(*t, "episode", "end_on_outcome", &sc.end_on_outcome);
    r.integer(*t, "episode", "cmd_timeout_cycles", &sc.cmd_timeout_cycles, 1, 1000000);
    r.num(*t, "episode", "lockstep_timeout_s", &sc.lockstep_timeout_s, 1e-3, 3600);
  }
  // Every parameter path of [[task.id]] / [[task.ood]] must name something: try them once (seed 0).
  if (r.ok() && !(sc.task.id.empty() && sc.task.ood.empty())) {
    SceneSpec probe = sc;
    std::string verr;
    if (!apply_variant(&probe, Variant::kOod, 0, &verr)) r.error("task", verr);
  }
  if (!r.ok()) {
    if (err) *err = r.message();
    return false;
  }
  *out = sc;
  return true;
}

}  // namespace tao::sim
