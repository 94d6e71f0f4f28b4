// mesh.cpp — unit primitives and the OBJ / STL readers (mesh.hpp).
#include "mesh.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

namespace tao::sim::render {

namespace {

using V3 = Eigen::Vector3f;
constexpr float kPi = 3.14159265358979323846f;
constexpr float kTop = 1, kBottom = 2, kSide = 3;  // ObjectAppearance::Surface

void push(Mesh* m, const V3& p, const V3& n, float u, float v, float surface) {
  m->vertices.push_back(Mesh::Vertex{{p.x(), p.y(), p.z()}, {n.x(), n.y(), n.z()}, {u, v}, surface});
}

void tri(Mesh* m, uint32_t a, uint32_t b, uint32_t c) {
  m->indices.insert(m->indices.end(), {a, b, c});
}

// One face of the unit box: centre 0.5 n, u along a, v along b (task.hpp's texel layout), wound so that it is
// counter-clockwise seen from outside whichever way a x b points.
void box_face(Mesh* m, const V3& n, const V3& a, const V3& b, float surface) {
  const auto base = static_cast<uint32_t>(m->vertices.size());
  const float st[4][2] = {{-0.5f, -0.5f}, {0.5f, -0.5f}, {0.5f, 0.5f}, {-0.5f, 0.5f}};
  for (const auto& c : st) push(m, 0.5f * n + c[0] * a + c[1] * b, n, c[0] + 0.5f, c[1] + 0.5f, surface);
  if (a.cross(b).dot(n) > 0) {
    tri(m, base, base + 1, base + 2);
    tri(m, base, base + 2, base + 3);
  } else {
    tri(m, base, base + 2, base + 1);
    tri(m, base, base + 3, base + 2);
  }
}

Mesh make_box() {
  Mesh m;
  const V3 x = V3::UnitX(), y = V3::UnitY(), z = V3::UnitZ();
  box_face(&m, z, x, y, kTop);
  box_face(&m, -z, x, y, kBottom);
  box_face(&m, x, y, z, kSide);
  box_face(&m, -x, y, z, kSide);
  box_face(&m, y, x, z, kSide);
  box_face(&m, -y, x, z, kSide);
  return m;
}

constexpr int kSlices = 48;  // around the axis: a 96 px image sees no facets on the scene's small objects
constexpr int kStacks = 24;

Mesh make_cylinder() {
  Mesh m;
  // Lateral surface: kSlices + 1 columns (the seam twice, u = 0 and u = 1).
  for (int i = 0; i <= kSlices; ++i) {
    const float u = static_cast<float>(i) / kSlices, a = 2 * kPi * u;
    const V3 n(std::cos(a), std::sin(a), 0);
    push(&m, V3(n.x(), n.y(), -0.5f), n, u, 0.0f, kSide);
    push(&m, V3(n.x(), n.y(), 0.5f), n, u, 1.0f, kSide);
  }
  for (uint32_t i = 0; i < kSlices; ++i) {
    const uint32_t b0 = 2 * i, t0 = b0 + 1, b1 = b0 + 2, t1 = b0 + 3;
    tri(&m, b0, b1, t1);
    tri(&m, b0, t1, t0);
  }
  for (const float side : {1.0f, -1.0f}) {  // caps: uv over [-r, r] in x and y
    const V3 n(0, 0, side);
    const auto centre = static_cast<uint32_t>(m.vertices.size());
    push(&m, V3(0, 0, 0.5f * side), n, 0.5f, 0.5f, side > 0 ? kTop : kBottom);
    for (int i = 0; i < kSlices; ++i) {
      const float a = 2 * kPi * static_cast<float>(i) / kSlices, c = std::cos(a), s = std::sin(a);
      push(&m, V3(c, s, 0.5f * side), n, 0.5f * c + 0.5f, 0.5f * s + 0.5f, side > 0 ? kTop : kBottom);
    }
    for (uint32_t i = 0; i < kSlices; ++i) {
      const uint32_t a = centre + 1 + i, b = centre + 1 + (i + 1) % kSlices;
      if (side > 0) tri(&m, centre, a, b);
      else tri(&m, centre, b, a);
    }
  }
  return m;
}

Mesh make_sphere() {
  Mesh m;
  for (int j = 0; j <= kStacks; ++j) {
    const float v = static_cast<float>(j) / kStacks, lat = kPi * (v - 0.5f);
    for (int i = 0; i <= kSlices; ++i) {
      const float u = static_cast<float>(i) / kSlices, lon = 2 * kPi * u;
      const V3 p(std::cos(lat) * std::cos(lon), std::cos(lat) * std::sin(lon), std::sin(lat));
      push(&m, p, p, u, v, kSide);
    }
  }
  const uint32_t row = kSlices + 1;
  for (uint32_t j = 0; j < kStacks; ++j)
    for (uint32_t i = 0; i < kSlices; ++i) {
      const uint32_t a = j * row + i, b = a + 1, c = a + row + 1, d = a + row;
      if (j > 0) tri(&m, a, b, c);               // the pole rows have one real triangle per quad
      if (j + 1 < kStacks) tri(&m, a, c, d);
    }
  return m;
}

Mesh make_quad() {
  Mesh m;
  box_face(&m, V3::UnitZ(), V3::UnitX(), V3::UnitY(), kTop);
  for (auto& v : m.vertices) v.p[2] = 0.0f;
  return m;
}

bool fail(std::string* err, const std::string& name, const std::string& what) {
  if (err) *err = name + ": " + what;
  return false;
}

// A face's unit normal from its corners (Newell's method: robust for any planar polygon); zero if degenerate.
V3 face_normal(const std::vector<V3>& p) {
  V3 n = V3::Zero();
  for (size_t i = 0; i < p.size(); ++i) {
    const V3& a = p[i];
    const V3& b = p[(i + 1) % p.size()];
    n += V3((a.y() - b.y()) * (a.z() + b.z()), (a.z() - b.z()) * (a.x() + b.x()), (a.x() - b.x()) * (a.y() + b.y()));
  }
  const float len = n.norm();
  return len > 0 && std::isfinite(len) ? V3(n / len) : V3::Zero();
}

// A polygon as a triangle fan, flat or per-corner normals.
bool add_polygon(Mesh* m, const std::vector<V3>& p, const std::vector<V3>* normals, size_t max_tris) {
  if (p.size() < 3) return true;
  if (m->indices.size() / 3 + (p.size() - 2) > max_tris) return false;
  const V3 fn = face_normal(p);
  if (!normals && fn.isZero()) return true;  // a degenerate facet draws nothing
  const auto base = static_cast<uint32_t>(m->vertices.size());
  for (size_t i = 0; i < p.size(); ++i) push(m, p[i], normals ? (*normals)[i] : fn, 0, 0, kSide);
  for (uint32_t i = 1; i + 1 < p.size(); ++i) tri(m, base, base + i, base + i + 1);
  return true;
}

bool finite(const V3& v) { return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()); }

// Three floats from the rest of a line; false if absent or not finite.
bool read3(const char* s, V3* out) {
  char* end = nullptr;
  for (int k = 0; k < 3; ++k) {
    const double v = std::strtod(s, &end);
    if (end == s || !std::isfinite(v) || std::fabs(v) > 1e9) return false;
    (*out)[k] = static_cast<float>(v);
    s = end;
  }
  return true;
}

// An OBJ index (1-based, or negative: relative to the end) into a list of n; -1 if out of range.
long obj_index(const char* s, char** end, size_t n) {
  const long i = std::strtol(s, end, 10);
  if (*end == s) return -1;
  const long k = i > 0 ? i - 1 : static_cast<long>(n) + i;
  return (i != 0 && k >= 0 && static_cast<size_t>(k) < n) ? k : -1;
}

bool parse_obj(const std::string& bytes, const std::string& name, Mesh* out, std::string* err, size_t max_tris) {
  std::vector<V3> pos, nrm;
  Mesh m;
  std::istringstream in(bytes);
  std::string line;
  int line_no = 0;
  std::vector<V3> fp, fn;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string where = "line " + std::to_string(line_no) + ": ";
    const char* s = line.c_str();
    while (*s == ' ' || *s == '\t') ++s;
    if (s[0] == 'v' && (s[1] == ' ' || s[1] == '\t')) {
      V3 v;
      if (!read3(s + 2, &v)) return fail(err, name, where + "a vertex needs three finite numbers");
      pos.push_back(v);
    } else if (s[0] == 'v' && s[1] == 'n' && (s[2] == ' ' || s[2] == '\t')) {
      V3 v;
      if (!read3(s + 3, &v)) return fail(err, name, where + "a normal needs three finite numbers");
      const float len = v.norm();
      nrm.push_back(len > 0 ? V3(v / len) : V3::UnitZ());
    } else if (s[0] == 'f' && (s[1] == ' ' || s[1] == '\t')) {
      fp.clear();
      fn.clear();
      bool all_normals = true;
      const char* c = s + 2;
      while (true) {
        while (*c == ' ' || *c == '\t' || *c == '\r') ++c;
        if (!*c) break;
        char* end = nullptr;
        const long vi = obj_index(c, &end, pos.size());
        if (vi < 0) return fail(err, name, where + "face vertex index out of range");
        c = end;
        long ni = -1;
        if (*c == '/') {
          ++c;
          if (*c != '/' && *c != ' ' && *c && *c != '\r') {  // a texture index: checked, not used
            std::strtol(c, &end, 10);
            if (end == c) return fail(err, name, where + "bad texture index");
            c = end;
          }
          if (*c == '/') {
            ++c;
            ni = obj_index(c, &end, nrm.size());
            if (ni < 0) return fail(err, name, where + "face normal index out of range");
            c = end;
          }
        }
        if (*c && *c != ' ' && *c != '\t' && *c != '\r') return fail(err, name, where + "bad face corner");
        fp.push_back(pos[static_cast<size_t>(vi)]);
        if (ni >= 0) fn.push_back(nrm[static_cast<size_t>(ni)]);
        else all_normals = false;
      }
      if (fp.size() < 3) return fail(err, name, where + "a face needs three corners");
      if (!add_polygon(&m, fp, all_normals ? &fn : nullptr, max_tris))
        return fail(err, name, "more than " + std::to_string(max_tris) + " triangles");
    }
  }
  if (m.indices.empty()) return fail(err, name, "no faces");
  *out = std::move(m);
  return true;
}

bool parse_stl(const std::string& bytes, const std::string& name, Mesh* out, std::string* err, size_t max_tris) {
  Mesh m;
  std::vector<V3> p(3);
  if (bytes.size() >= 84) {
    uint32_t n = 0;
    std::memcpy(&n, bytes.data() + 80, 4);  // little-endian, as every STL writer and this machine
    if (84 + 50 * static_cast<uint64_t>(n) == bytes.size()) {
      if (n > max_tris) return fail(err, name, "more than " + std::to_string(max_tris) + " triangles");
      for (uint32_t t = 0; t < n; ++t) {
        const char* f = bytes.data() + 84 + 50 * static_cast<size_t>(t) + 12;  // skip the stored normal
        for (int k = 0; k < 3; ++k) {
          float v[3];
          std::memcpy(v, f + 12 * k, 12);
          p[static_cast<size_t>(k)] = V3(v[0], v[1], v[2]);
          if (!finite(p[static_cast<size_t>(k)])) return fail(err, name, "triangle " + std::to_string(t) + ": non-finite vertex");
        }
        add_polygon(&m, p, nullptr, max_tris);
      }
      if (m.indices.empty()) return fail(err, name, "no (non-degenerate) triangles");
      *out = std::move(m);
      return true;
    }
  }
  if (bytes.compare(0, 5, "solid") != 0)
    return fail(err, name, "neither a binary STL (size != 84 + 50 n) nor an ASCII one ('solid ...')");
  std::istringstream in(bytes);
  std::string word;
  size_t k = 0;
  while (in >> word) {
    if (word != "vertex") continue;
    std::string xyz[3];
    if (!(in >> xyz[0] >> xyz[1] >> xyz[2])) return fail(err, name, "a vertex needs three numbers");
    const std::string joined = xyz[0] + " " + xyz[1] + " " + xyz[2];
    if (!read3(joined.c_str(), &p[k]) ) return fail(err, name, "bad vertex '" + joined + "'");
    if (++k == 3) {
      k = 0;
      if (!add_polygon(&m, p, nullptr, max_tris)) return fail(err, name, "more than " + std::to_string(max_tris) + " triangles");
    }
  }
  if (k != 0) return fail(err, name, "vertex count not a multiple of 3");
  if (m.indices.empty()) return fail(err, name, "no (non-degenerate) triangles");
  *out = std::move(m);
  return true;
}

std::string lower_extension(const std::string& name) {
  const size_t dot = name.find_last_of('.');
  std::string e = dot == std::string::npos ? "" : name.substr(dot + 1);
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e;
}

}  // namespace

Mesh make_primitive(Primitive p) {
  switch (p) {
    case Primitive::kBox: return make_box();
    case Primitive::kSphere: return make_sphere();
    case Primitive::kCylinder: return make_cylinder();
    default: return make_quad();
  }
}

bool parse_mesh(const std::string& bytes, const std::string& name, Mesh* out, std::string* err, size_t max_tris) {
  const std::string ext = lower_extension(name);
  if (ext == "obj") return parse_obj(bytes, name, out, err, max_tris);
  if (ext == "stl") return parse_stl(bytes, name, out, err, max_tris);
  return fail(err, name, "unknown mesh format '." + ext + "' (the cameras read .obj and .stl)");
}

bool load_mesh(const std::string& path, Mesh* out, std::string* err, size_t max_tris) {
  if (path.find("://") != std::string::npos)
    return fail(err, path, "URIs (package://) are not resolved: give the mesh relative to the URDF");
  std::ifstream f(path, std::ios::binary);
  if (!f) return fail(err, path, "cannot open");
  std::stringstream ss;
  ss << f.rdbuf();
  return parse_mesh(ss.str(), path, out, err, max_tris);
}

}  // namespace tao::sim::render
