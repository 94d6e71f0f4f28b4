// camera_spec.cpp — urdf/cameras.toml -> CameraSpec (cameras.hpp), strict like every file the project reads
// (common/toml): unknown keys, wrong types and values out of range are errors naming the file and the key.
#include <cmath>
#include <filesystem>

#include "tao/sim/cameras.hpp"
#include "tao/strict_toml.hpp"

namespace tao::sim {

namespace st = tao::strict_toml;

void CameraSpec::resize(int w, int h) {
  const double sx = static_cast<double>(w) / width, sy = static_cast<double>(h) / height;
  fx *= sx;
  cx *= sx;
  fy *= sy;
  cy *= sy;
  width = w;
  height = h;
}

bool load_cameras(const std::string& path, std::vector<CameraSpec>* out, std::string* err) {
  std::string text;
  return st::read_file(path, &text, err) && load_cameras_text(text, path, out, err);
}

bool load_cameras_text(const std::string& text, const std::string& path, std::vector<CameraSpec>* out,
                       std::string* err) {
  toml::table root;
  if (!st::parse(text, path, "camera file", &root, err)) return false;
  st::Fields f(path + ": ");
  f.only_keys(root, "", {"camera"});
  std::vector<CameraSpec> cams;
  const toml::node* list = root.get("camera");
  const toml::array* a = list ? list->as_array() : nullptr;
  if (!a || a->empty()) f.fail("camera", "expected [[camera]] tables (at least one)");
  for (size_t i = 0; a && i < a->size(); ++i) {
    const std::string w = "camera[" + std::to_string(i) + "]";
    const toml::table* t = f.table(*a->get(i), w);
    if (!t) continue;
    f.only_keys(*t, w, {"name", "channel", "frame", "width", "height", "hfov_deg", "fx", "fy", "cx", "cy", "near", "far"});
    CameraSpec c;
    auto str = [&](const char* key, std::string* v) {
      if (const toml::node* n = t->get(key)) f.string(*n, st::key_path(w, key), v);
      if (v->empty()) f.missing(st::key_path(w, key), "a non-empty string");
    };
    str("name", &c.name);
    str("channel", &c.channel);
    str("frame", &c.frame);
    auto size = [&](const char* key, int* v) {
      int64_t x = *v;
      if (const toml::node* n = t->get(key); n && f.integer(*n, st::key_path(w, key), 1, 4096, &x)) *v = static_cast<int>(x);
    };
    size("width", &c.width);
    size("height", &c.height);
    auto num = [&](const char* key, double* v, double lo, double hi) {
      const st::Range r{lo, hi};
      const toml::node* n = t->get(key);
      return n && f.number(*n, st::key_path(w, key), "", v, &r);
    };
    double hfov = 0;
    const bool has_hfov = t->contains("hfov_deg");
    const int explicit_k = t->contains("fx") + t->contains("fy") + t->contains("cx") + t->contains("cy");
    if (has_hfov && explicit_k > 0) f.fail(w + ".hfov_deg", "give hfov_deg or fx, fy, cx, cy, not both");
    if (has_hfov) {
      if (num("hfov_deg", &hfov, 1e-3, 179.0)) {
        c.fx = c.fy = 0.5 * c.width / std::tan(0.5 * hfov * M_PI / 180.0);
        c.cx = 0.5 * c.width;
        c.cy = 0.5 * c.height;
      }
    } else if (explicit_k == 4) {
      num("fx", &c.fx, 1e-3, 1e6);
      num("fy", &c.fy, 1e-3, 1e6);
      num("cx", &c.cx, -1e6, 1e6);
      num("cy", &c.cy, -1e6, 1e6);
    } else {
      f.missing(w + ".hfov_deg", "a field of view, or all of fx, fy, cx, cy [px]");
    }
    num("near", &c.near_m, 1e-4, 1e3);
    num("far", &c.far_m, 1e-3, 1e5);
    if (c.near_m >= c.far_m) f.fail(w + ".near", "must be less than far");
    for (const CameraSpec& o : cams)
      if (o.name == c.name) f.fail(w + ".name", "duplicate camera '" + c.name + "'");
    cams.push_back(c);
  }
  if (!f.ok()) {
    if (err) *err = f.error();
    return false;
  }
  *out = cams;
  return true;
}

std::string cameras_file(const SceneSpec& scene) {
  if (!scene.render.cameras.empty()) return scene.render.cameras;
  return (std::filesystem::path(scene.robot.urdf).parent_path() / "cameras.toml").string();
}

std::vector<std::string> split_commas(const std::string& s) {
  std::vector<std::string> out;
  size_t a = 0;
  while (a <= s.size()) {
    const size_t b = s.find(',', a);
    out.push_back(s.substr(a, b == std::string::npos ? std::string::npos : b - a));
    if (b == std::string::npos) break;
    a = b + 1;
  }
  return out;
}

}  // namespace tao::sim
