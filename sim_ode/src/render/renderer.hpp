// renderer.hpp — draws a Frame (frame.hpp) for each camera with OpenGL 3.3 core and reads the images back.
//
// Camera model: the pinhole of cameras.hpp. The optical frame (z forward, x right, y down) becomes GL's eye
// frame by flipping y and z; the projection is the one that puts the point (x, y, z) of the optical frame at
// pixel u = fx x / z + cx, v = fy y / z + cy (row 0 at the top, pixel centres at +0.5), depth clipped to
// [near, far]. Shading, per light (frame.hpp LightState), in linear RGB written as is (no sRGB curve):
//   c = sum_l colour_l (albedo (ambient_l + diffuse_l max(n.l, 0)) + specular_l max(n.h, 0)^32 [n.l > 0])
// evaluated per vertex and interpolated (Gouraud): exact on flat faces under directional lights, smooth on the
// 32-slice curved primitives, and the fragment work is one multiply-add; per-fragment lighting cost llvmpipe
// 2.3x the time per frame (bench_render). Back faces are culled. No shadows. MSAA resolves into an 8-bit RGBA
// buffer; pixel-buffer objects read every camera back after all are drawn (a GPU overlaps them). An item whose
// bounding sphere lies wholly outside a camera's view frustum is not drawn by that camera: GL would clip all of
// it, so the image is the same bytes, without the draw's vertex work and llvmpipe's per-draw cost (most of a
// 96 x 96 tick; the wrist cameras see a small part of the scene).
// Everything here runs on the thread whose GL context is current.
#pragma once
#include <string>
#include <vector>

#include "frame.hpp"
#include "mesh.hpp"
#include "tao/sim/cameras.hpp"

namespace tao::sim::render {

class Renderer {
 public:
  Renderer() = default;
  ~Renderer();  // with the context still current
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Meshes: the primitives, then `files` (mesh i = Primitive::kCount + i); one framebuffer per camera.
  // cull: skip items wholly outside a camera's frustum (the same image bytes; false: draw everything).
  bool init(const std::vector<Mesh>& files, const std::vector<CameraSpec>& cameras, int msaa, bool cull,
            std::string* err);
  // Draw `f` from every camera into out[i] (width, height, rgb sized here; camera, cycle, utime set).
  void render(const Frame& f, std::vector<Image>* out);
  int msaa() const { return msaa_; }
  uint64_t draws() const { return draws_; }    // items drawn, summed over cameras and frames
  uint64_t culled() const { return culled_; }  // items a camera did not draw: outside its frustum

 private:
  struct GpuMesh {
    unsigned vao = 0, vbo = 0, ebo = 0;
    int count = 0;
    float centre[3] = {0, 0, 0};  // bounding sphere of the unit mesh (mesh frame) [m]
    float radius = 0;
  };
  struct Target {
    unsigned fbo_ms = 0, colour_ms = 0, depth_ms = 0;  // multisampled (msaa > 1)
    unsigned fbo = 0, colour = 0, depth = 0;           // resolved (or the only one)
    unsigned pbo = 0;
  };
  bool upload(const Mesh& m);
  void draw(const Frame& f, size_t cam);

  std::vector<CameraSpec> cameras_;
  std::vector<GpuMesh> meshes_;
  std::vector<Target> targets_;
  std::vector<unsigned> textures_;
  unsigned program_ = 0;
  int msaa_ = 1;
  bool cull_ = true;
  uint64_t draws_ = 0, culled_ = 0;
  struct {
    int model, normal, viewproj, colour, eye, tex, tex_surface, nlights, light_pos, light_colour, light_terms;
  } loc_{};
  std::vector<uint8_t> rgba_;
};

}  // namespace tao::sim::render
