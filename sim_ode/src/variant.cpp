// variant.cpp — a task's trial conditions applied to its scene (variant.hpp; parameter paths: sim_ode/README.md
// "Variants").
#include "tao/sim/variant.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>

#include <Eigen/Geometry>

#include "tao/sim/rng.hpp"

namespace tao::sim {

namespace {

// "size[2]" -> ("size", 2); "mass" -> ("mass", -1); false on a malformed index.
bool split_index(const std::string& s, std::string* name, int* index) {
  const size_t b = s.find('[');
  *index = -1;
  *name = s.substr(0, b);
  if (b == std::string::npos) return true;
  if (s.back() != ']' || s.size() < b + 3) return false;
  const std::string digits = s.substr(b + 1, s.size() - b - 2);
  for (char c : digits)
    if (c < '0' || c > '9') return false;
  *index = std::stoi(digits);
  return true;
}

std::vector<std::string> split_path(const std::string& p) {
  std::vector<std::string> parts;
  size_t a = 0;
  for (size_t b; (b = p.find('.', a)) != std::string::npos; a = b + 1) parts.push_back(p.substr(a, b - a));
  parts.push_back(p.substr(a));
  return parts;
}

// Where a parameter path points: a number, a rotation about a world axis (objects' roll/pitch/yaw), or a text.
struct Target {
  double* number = nullptr;
  Pose* rotate = nullptr;
  int axis = -1;  // rotate: 0 x (roll), 1 y (pitch), 2 z (yaw), about the object's origin
  std::string* text = nullptr;
  bool text_is_path = false;  // a file path: relative to the scene file
};

bool resolve(SceneSpec* sc, const std::string& path, Target* t, std::string* err) {
  auto fail = [&](const std::string& what) {
    if (err) *err = path + ": " + what;
    return false;
  };
  const std::vector<std::string> p = split_path(path);
  std::string field;
  int index = -1;
  if (p.size() < 2 || !split_index(p.back(), &field, &index)) return fail("not a parameter path");
  auto element = [&](double* base, int n) -> double* {
    if (index < 0 && n == 1) return base;
    if (index < 0 || index >= n) return nullptr;
    return base + index;
  };
  if (p[0] == "object" && p.size() == 3) {
    ObjectSpec* o = nullptr;
    for (auto& obj : sc->objects)
      if (obj.name == p[1]) o = &obj;
    if (!o) return fail("no object named '" + p[1] + "'");
    static const char* const kAxes[] = {"x", "y", "z"};
    static const char* const kRot[] = {"roll", "pitch", "yaw"};
    for (int k = 0; k < 3; ++k) {
      if (field == kAxes[k] && index < 0) t->number = &o->pose.translation()[k];
      if (field == kRot[k] && index < 0) {
        t->rotate = &o->pose;
        t->axis = k;
      }
    }
    PumpSpec& pu = o->pump;
    const struct {
      const char* name;
      double* base;
      int n;
    } fields[] = {{"mass", &o->mass, 1},          {"size", o->size.data(), 3},
                  {"head_size", pu.head_size.data(), 3}, {"head_mass", &pu.head_mass, 1},
                  {"spring_k", &pu.spring_k, 1},  {"spring_c", &pu.spring_c, 1},
                  {"preload", &pu.preload, 1},    {"travel_max", &pu.travel_max, 1},
                  {"dispense_travel", &pu.dispense_travel, 1}, {"force_limit", &pu.force_limit, 1}};
    for (const auto& f : fields)
      if (field == f.name) t->number = element(f.base, f.n);
  } else if (p[0] == "material" && p.size() == 3 && index < 0) {
    Material* m = nullptr;
    for (auto& mat : sc->materials)
      if (mat.name == p[1]) m = &mat;
    if (!m) return fail("no [[material]] named '" + p[1] + "' in the scene");
    if (field == "stiffness") t->number = &m->stiffness;
    if (field == "damping") t->number = &m->damping;
    if (field == "mu") t->number = &m->mu;
  } else if (p[0] == "pair" && p.size() == 4 && field == "mu" && index < 0) {
    for (auto& mp : sc->pairs)
      if ((mp.a == p[1] && mp.b == p[2]) || (mp.a == p[2] && mp.b == p[1])) t->number = &mp.mu;
    if (!t->number) return fail("no [[material_pair]] " + p[1] + " / " + p[2] + " in the scene");
  } else if (p[0] == "robot" && p.size() == 2 && index < 0) {
    if (field == "tool") {
      t->text = &sc->robot.tool;
      t->text_is_path = true;
    }
    if (field == "tool_material") t->text = &sc->robot.tool_material;
  } else if (p[0].rfind("light[", 0) == 0 && p.size() == 2) {
    // light[i].flicker_hz[0 | 1], light[i].flicker_depth[0 | 1]: the cameras' lights (the flickering-light OOD)
    std::string lights;
    int li = -1;
    if (!split_index(p[0], &lights, &li) || li < 0 || li >= static_cast<int>(sc->render.lights.size()))
      return fail("no [[light]] " + p[0] + " in the scene");
    LightSpec& l = sc->render.lights[static_cast<size_t>(li)];
    if (field == "flicker_hz") t->number = element(l.flicker_hz, 2);
    if (field == "flicker_depth") t->number = element(l.flicker_depth, 2);
  } else if (p[0] == "task" && p.size() == 2) {
    auto it = sc->task.params.find(field);
    if (it == sc->task.params.end()) return fail("no [task.params] key '" + field + "'");
    TaskParam& tp = it->second;
    if (tp.is_text && index < 0) t->text = &tp.text;
    else if (!tp.is_text) t->number = element(tp.values.data(), static_cast<int>(tp.values.size()));
  }
  if (!t->number && !t->rotate && !t->text) return fail("names no parameter (or its index is out of range)");
  return true;
}

std::string format_number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

// What a parameter can take after the variant: positive sizes, masses and stiffnesses, a pump that can dispense.
bool check(const SceneSpec& sc, std::string* err) {
  auto bad = [&](const std::string& what) {
    if (err) *err = what;
    return false;
  };
  for (const auto& m : sc.materials)
    if (!(m.stiffness > 0 && m.damping > 0 && m.mu >= 0)) return bad("material." + m.name + ": stiffness, damping must be positive, mu >= 0");
  for (const auto& mp : sc.pairs)
    if (!(mp.mu >= 0)) return bad("pair." + mp.a + "." + mp.b + ".mu: must be >= 0");
  for (size_t i = 0; i < sc.render.lights.size(); ++i) {
    const LightSpec& l = sc.render.lights[i];
    if (!(l.flicker_hz[0] >= 0 && l.flicker_hz[0] <= l.flicker_hz[1] && l.flicker_depth[0] >= 0 &&
          l.flicker_depth[0] <= l.flicker_depth[1] && l.flicker_depth[1] <= 1))
      return bad("light[" + std::to_string(i) + "]: flicker ranges need 0 <= lo <= hi (depth <= 1)");
  }
  for (const auto& o : sc.objects) {
    const std::string w = "object." + o.name;
    if (o.kind != ObjectKind::kPlane && o.kind != ObjectKind::kPump) {
      const int n = o.kind == ObjectKind::kSphere ? 1
                    : (o.kind == ObjectKind::kCylinder || o.kind == ObjectKind::kCucumber || o.kind == ObjectKind::kCan) ? 2
                                                                                                                  : 3;
      for (int k = 0; k < n; ++k)
        if (!(o.size[k] > 0)) return bad(w + ".size[" + std::to_string(k) + "] = " + format_number(o.size[k]) + ": must be positive");
    }
    if (!o.fixed && !(o.mass > 0)) return bad(w + ".mass = " + format_number(o.mass) + ": must be positive");
    if (o.kind == ObjectKind::kPump) {
      const PumpSpec& p = o.pump;
      if (!(o.size.minCoeff() > 0 && p.head_size.minCoeff() > 0 && p.head_mass > 0 && p.spring_k >= 0 && p.spring_c >= 0 &&
            p.preload >= 0 && p.travel_max > 0 && p.force_limit >= 0))
        return bad(w + ": pump sizes, head mass and travel must be positive, spring, preload, limit >= 0");
      if (p.dispense_travel > p.travel_max || p.dispense_travel < 0) return bad(w + ".dispense_travel: must lie in [0, travel_max]");
    }
  }
  return true;
}

}  // namespace

const char* variant_name(Variant v) {
  switch (v) {
    case Variant::kId: return "id";
    case Variant::kOod: return "ood";
    default: return "nominal";
  }
}

bool parse_variant(const std::string& name, Variant* out) {
  for (Variant v : {Variant::kNominal, Variant::kId, Variant::kOod})
    if (name == variant_name(v)) {
      *out = v;
      return true;
    }
  return false;
}

bool apply_variant(SceneSpec* sc, Variant v, uint64_t seed, std::string* err) {
  sc->task.variant = variant_name(v);
  sc->task.conditions.clear();
  std::string why;
  auto apply = [&](const VaryEntry& e, double value, bool ood) {
    for (size_t i = 0; i < e.params.size(); ++i) {
      Target t;
      if (!resolve(sc, e.params[i], &t, &why)) return false;
      const std::string& path = e.params[i];
      if (e.is_text != (t.text != nullptr)) {
        why = path + (e.is_text ? ": a number, not a text" : ": a text, set = \"...\" only");
        return false;
      }
      if (t.text) {
        *t.text = e.text;
        if (t.text_is_path && !e.text.empty() && !std::filesystem::path(e.text).is_absolute())
          *t.text = (std::filesystem::path(sc->path).parent_path() / e.text).lexically_normal().string();
        sc->task.conditions.push_back(path + " = \"" + e.text + "\"" + (ood ? " (ood)" : ""));
        continue;
      }
      const double x = e.op == VaryEntry::Op::kAdd ? value * e.gains[i] : value;
      if (t.rotate) {
        if (e.op != VaryEntry::Op::kAdd) {
          why = path + ": a rotation takes add only";
          return false;
        }
        const Eigen::Vector3d p = t.rotate->translation();
        const Eigen::Matrix3d R = Eigen::AngleAxisd(x, Eigen::Vector3d::Unit(t.axis)).toRotationMatrix() * t.rotate->linear();
        t.rotate->linear() = R;
        t.rotate->translation() = p;
      } else if (e.op == VaryEntry::Op::kAdd) {
        *t.number += x;
      } else if (e.op == VaryEntry::Op::kScale) {
        *t.number *= x;
      } else {
        *t.number = x;
      }
      static const char* const kOps[] = {" += ", " *= ", " = "};
      sc->task.conditions.push_back(path + kOps[static_cast<int>(e.op)] + format_number(x) + (ood ? " (ood)" : ""));
    }
    return true;
  };
  bool ok = true;
  if (v != Variant::kNominal) {
    Rng rng(seed ^ kConditionStream);
    for (const VaryEntry& e : sc->task.id) {
      const double u = rng.uniform();  // one draw per entry, whatever its range: the order never shifts
      ok = ok && apply(e, e.lo + (e.hi - e.lo) * u, false);
    }
  }
  if (ok && v == Variant::kOod)
    for (const VaryEntry& e : sc->task.ood) ok = ok && apply(e, e.lo, true);
  if (ok) ok = check(*sc, &why);
  if (!ok && err) *err = std::string("variant ") + variant_name(v) + ": " + why;
  return ok;
}

}  // namespace tao::sim
