// task.cpp — the emulator's tasks by name (tao/sim/task.hpp): a scene's [task] name selects one.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "tasks.hpp"

namespace tao::sim {

namespace {
struct Entry {
  const char* name;
  std::unique_ptr<Task> (*make)();
};
const Entry kTasks[] = {
    {"pump", make_pump_task},
    {"wipe", make_wipe_task},
    {"peel", make_peel_task},
    {"cut", make_cut_task},
    {"blind_box", make_blind_box_task},
};
}  // namespace

std::unique_ptr<Task> make_task(const std::string& name) {
  for (const Entry& e : kTasks)
    if (name == e.name) return e.make();
  return nullptr;
}

const TaskParam* TaskParams::get(const char* key) {
  read_.emplace_back(key);
  const auto it = spec_.params.find(key);
  return it == spec_.params.end() ? nullptr : &it->second;
}

bool TaskParams::fail(const std::string& key, const std::string& what) {
  if (ok_ && err_) *err_ = "task.params." + key + ": " + what;
  ok_ = false;
  return false;
}

bool TaskParams::number(const char* key, double* out, double lo, double hi) {
  return numbers(key, 1, out, lo, hi);
}

bool TaskParams::numbers(const char* key, size_t n, double* out, double lo, double hi) {
  const TaskParam* p = get(key);
  if (!p) return true;
  if (p->is_text || p->cols != 0 || p->values.size() != n)
    return fail(key, n == 1 ? "expected a number" : "expected an array of " + std::to_string(n) + " numbers");
  for (size_t i = 0; i < n; ++i) {
    const double v = p->values[i];
    if (!(v >= lo && v <= hi)) {
      std::ostringstream m;
      m << v << ": allowed [" << lo << ", " << hi << "]";
      return fail(key, m.str());
    }
    out[i] = v;
  }
  return true;
}

bool TaskParams::rows(const char* key, size_t cols, std::vector<double>* out) {
  const TaskParam* p = get(key);
  if (!p) return true;
  if (p->is_text || p->cols != cols) return fail(key, "expected an array of rows of " + std::to_string(cols) + " numbers");
  *out = p->values;
  return true;
}

bool TaskParams::text(const char* key, std::string* out) {
  const TaskParam* p = get(key);
  if (!p) return true;
  if (!p->is_text) return fail(key, "expected a string");
  *out = p->text;
  return true;
}

bool TaskParams::done() {
  for (const auto& [k, v] : spec_.params) {
    (void)v;
    if (std::find(read_.begin(), read_.end(), k) == read_.end()) return fail(k, "unknown parameter of task '" + spec_.name + "'");
  }
  return ok_;
}

dGeomID tool_box_geom(const Model& model) {
  for (dGeomID g : model.geoms())
    if (model.is_tool_geom(g) && dGeomGetClass(g) == dBoxClass) return g;
  return nullptr;
}

Eigen::Vector3d box_support(dGeomID g, const Eigen::Vector3d& d) {
  dVector3 L;
  dGeomBoxGetLengths(g, L);
  const dReal* R = dGeomGetRotation(g);  // 3x4 row-major: column k = the box's axis k in the world
  Eigen::Vector3d p = vec3(dGeomGetPosition(g));
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d axis(R[k], R[4 + k], R[8 + k]);
    const double c = axis.dot(d);
    p += (c > 1e-12 ? 0.5 : c < -1e-12 ? -0.5 : 0.0) * L[k] * axis;
  }
  return p;
}

const std::vector<const char*>& task_names() {
  static const std::vector<const char*> names = [] {
    std::vector<const char*> n;
    for (const Entry& e : kTasks) n.push_back(e.name);
    return n;
  }();
  return names;
}

}  // namespace tao::sim
