// mesh.hpp — triangle meshes for the cameras: the unit primitives every scene is drawn from (box, sphere,
// cylinder, floor quad) and mesh files for URDF visuals. Plain data, no GL (renderer.hpp uploads them).
//
// Vertex: position, normal, texture coordinate (u, v) and the surface it lies on (task.hpp
// ObjectAppearance::Surface: 1 top, 2 bottom, 3 side), so that a task's texture lands on one surface only.
// Unit primitives (scaled by the draw's model matrix to the geom's size):
//   box       [-0.5, 0.5]^3; +z face top, -z bottom, the four others side; uv per face as task.hpp states
//   cylinder  radius 1, z in [-0.5, 0.5] (ODE's axis); caps top/bottom, lateral surface side, u around the axis
//   sphere    radius 1, side, u around z, v from the -z pole to the +z pole
//   quad      [-0.5, 0.5]^2 at z = 0, normal +z, top (the floor, ODE planes)
// Mesh files (URDF <mesh filename=...>), chosen by extension, case-insensitive:
//   .obj  Wavefront OBJ: `v x y z`, `vn x y z`, `vt`, `f` with v, v/vt, v//vn or v/vt/vn indices (1-based or
//         negative), polygons as fans; everything else (o, g, s, usemtl, mtllib, l, p) ignored. Faces without
//         normals get their face normal.
//   .stl  STL, binary or ASCII (`solid` ... `facet normal` ... `vertex` ...); normals from the vertices.
// A mesh file's surface is `side` with uv = (0, 0): textures are for primitives.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace tao::sim::render {

struct Mesh {
  struct Vertex {
    float p[3];
    float n[3];
    float uv[2];
    float surface;
  };
  std::vector<Vertex> vertices;
  std::vector<uint32_t> indices;  // triangles, counter-clockwise seen from outside
};

enum class Primitive { kBox = 0, kSphere = 1, kCylinder = 2, kQuad = 3, kCount = 4 };

Mesh make_primitive(Primitive p);

// Read a mesh file (see above). False with "<path>: <problem>" for a missing or malformed file, an index out of
// range, a non-finite number, or more than `max_triangles`.
bool load_mesh(const std::string& path, Mesh* out, std::string* err, size_t max_triangles = 2000000);
// The same from bytes in memory (fuzzing, tests); `name` is the file name (extension and messages).
bool parse_mesh(const std::string& bytes, const std::string& name, Mesh* out, std::string* err,
                size_t max_triangles = 2000000);

}  // namespace tao::sim::render
