// cameras.hpp — the G1's three RGB cameras in the emulator (issue 14; sim_ode/README.md "Cameras"): frames in
// the URDF (<name>_camera_optical_frame), intrinsics in urdf/cameras.toml, rendered with OpenGL through EGL
// (headless; a GPU where there is one, Mesa's llvmpipe where not) from the state the Sim simulates: the arm's
// URDF visuals, the tools, the scene's objects in their colours, the floor, the task's textures
// (Task::appearance), the scene's lights with their flicker.
//
// When: on the control periods k with k % every == 0 (33: the cycles the firmware publishes TAO_STATE on,
// CONTRACTS.md section 1), showing the state after k periods (the one JOINT_STATE(k) carries); on_period() is
// called after every period and once before the first. The snapshot of the state (poses, colours, textures,
// light intensities at t = k dt) is taken on the calling (physics) thread; rendering runs:
//   kSync      in on_period() itself (tools, tests; the GL context is the calling thread's);
//   kLockstep  on the cameras' own thread, overlapping the next periods' physics; on_period() waits for the
//              previous frame only if it is still rendering (never drops: every frame of a seed, bit-identical);
//   kRealtime  on the cameras' own thread; on_period() never waits: a snapshot that finds the previous one not
//              yet taken up by the renderer replaces it, and the replaced one is counted as dropped.
// Images go to the sink (main.cpp: LCM tao.image_t) on the thread that rendered them.
#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "tao/sim/sim.hpp"

namespace tao::sim {

// One [[camera]] of urdf/cameras.toml (the file documents every key).
struct CameraSpec {
  std::string name;     // "head", "wrist_right", "wrist_left"
  std::string channel;  // LCM channel of its images
  std::string frame;    // URDF link: the optical frame (z forward, x right, y down)
  int width = 96, height = 96;          // [px]
  double fx = 0, fy = 0, cx = 0, cy = 0;  // [px], for width x height
  double near_m = 0.05, far_m = 6.0;    // clipping distances [m]
  // A new image size; the intrinsics scale with it (fx' = fx w'/w, cx' = cx w'/w; fy, cy by height).
  void resize(int w, int h);
};

// Read the intrinsics file; strict (unknown keys, missing name/channel/frame, sizes outside 1..4096, a field of
// view outside (0, 180) deg, neither hfov_deg nor fx/fy/cx/cy, near >= far are errors naming file and key).
bool load_cameras(const std::string& path, std::vector<CameraSpec>* out, std::string* err);
bool load_cameras_text(const std::string& text, const std::string& path, std::vector<CameraSpec>* out, std::string* err);
// The intrinsics file of a scene: its [render] cameras, else cameras.toml beside the robot's URDF.
std::string cameras_file(const SceneSpec& scene);
// "a,b,c" -> {"a", "b", "c"}: the command lines' comma lists (an empty field stays an empty entry).
std::vector<std::string> split_commas(const std::string& s);

struct Image {
  std::string camera, channel;
  int64_t cycle = 0;   // the control period whose state it shows
  int64_t utime = 0;   // cycle * dt_control [us]
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;  // width * height * 3, row-major, top row first
};

struct CameraOptions {
  enum class Mode { kSync, kLockstep, kRealtime };
  Mode mode = Mode::kSync;
  std::vector<std::string> only;  // the cameras to render, by name (empty: every camera of the file)
  int every = 33;                 // render on cycles k % every == 0
  int width = 0, height = 0;      // > 0: every camera at this size (intrinsics scaled)
  int msaa = 4;                   // samples per pixel (1 = none): edges without stair steps at 96 px
  std::string device;             // EGL device: "" / "auto", "software", "N" (render/gl_context.hpp)
  bool cull = true;               // skip, per camera, items wholly outside its frustum (same image bytes)
};

struct CameraStats {
  uint64_t ticks = 0;            // snapshots taken (render cycles)
  uint64_t frames = 0;           // ticks rendered and delivered (each: one image per camera)
  uint64_t dropped = 0;          // real time: ticks replaced before the renderer took them up
  uint64_t bad_appearance = 0;   // task textures refused (object out of range, wrong size): counted, not drawn
  uint64_t skipped_geoms = 0;    // scene geoms of a class the renderer has no mesh for (per tick)
  double snapshot_us_max = 0;    // the longest snapshot on the physics thread [us]
  uint64_t draws = 0;            // items drawn, summed over cameras and frames
  uint64_t culled = 0;           // items not drawn by a camera that could not see them (CameraOptions::cull)
};

class CameraRig {
 public:
  CameraRig();
  ~CameraRig();  // stops the thread after the frames already handed over
  CameraRig(const CameraRig&) = delete;
  CameraRig& operator=(const CameraRig&) = delete;

  // The cameras of `cams` the options select, for the robot of `sim` (its URDF has their frames). Opens the GL
  // context (in kSync on the calling thread, else on the cameras' thread) and loads the URDF's mesh files.
  // `seed` draws the lights' flicker (render/lights.hpp), never from the physics' random stream.
  bool init(const Sim& sim, std::vector<CameraSpec> cams, const CameraOptions& opt, uint64_t seed, std::string* err);
  void set_sink(std::function<void(const Image&)> sink);  // before the first on_period()

  // After every control period, and once before the first (cycle 0).
  void on_period(const Sim& sim);
  // Every frame handed over so far rendered and delivered.
  void flush();

  const std::vector<CameraSpec>& cameras() const;
  CameraStats stats() const;
  const std::string& renderer() const;  // GL renderer, version, EGL device

  // Test hook: textures applied on top of the task's on the next snapshots (render/scene_draw.hpp).
  void set_extra_appearance(std::vector<ObjectAppearance> extra);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tao::sim
