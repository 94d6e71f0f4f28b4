// frame.hpp — one camera tick's snapshot of the scene, everything the renderer draws and nothing it has to ask
// the Sim for: taken on the physics thread (scene_draw.hpp), drawn on the cameras' thread (renderer.hpp).
#pragma once
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

namespace tao::sim::render {

struct DrawItem {
  int mesh = 0;          // renderer mesh: a Primitive (mesh.hpp), or Primitive::kCount + i for mesh file i
  float model[16];       // world <- unit mesh, column-major, scale included
  float normal[9];       // its 3x3's inverse transpose, column-major (normals under non-uniform scale)
  float colour[3];       // albedo [0..1]
  int texture = -1;      // index into Frame::textures, -1: none
  int surface = 0;       // the surface it goes on (ObjectAppearance::Surface; 4 = all)
};

struct Texture {
  int width = 0, height = 0;
  size_t offset = 0;     // its first byte in Frame::texels (rgb8, row 0 first)
};

struct LightState {
  float pos[4];          // w = 0: direction towards the light (world); w = 1: position [m]
  float colour[3];       // colour x intensity now (the flicker applied)
  float diffuse, ambient, specular;
};

struct Frame {
  int64_t cycle = 0, utime = 0;
  std::vector<DrawItem> items;
  std::vector<Texture> textures;
  std::vector<uint8_t> texels;          // the textures' bytes, one after the other
  std::vector<LightState> lights;
  std::vector<Eigen::Isometry3d> cameras;  // T_world_optical, in the rig's camera order
  float background[3] = {0, 0, 0};
};

}  // namespace tao::sim::render
