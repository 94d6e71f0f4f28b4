// tao_render — a scene's cameras without a bus: the Sim at the scene's q0 (or --q), held there by position
// commands for --cycles periods, each camera rendered on the cycles k % every == 0 and written as
// <out>/<camera>_<cycle>.ppm (binary P6, rgb8). For people (what does a scene look like from the robot) and for
// the projection tests (tests/sim_ode/test_cameras.py), which check these images against Pinocchio.
#include <getopt.h>

#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "tao/sim/cameras.hpp"

namespace {

void usage(FILE* out) {
  std::fprintf(out,
               "usage: tao_render --scene FILE [options]\n"
               "Render a scene's cameras (sim_ode/README.md \"Cameras\") into PPM files, no bus, no LCM.\n"
               "\n"
               "  --scene FILE        scene file (sim_ode/scenes/*.toml), required\n"
               "  --out DIR           where <camera>_<cycle>.ppm go (default .)\n"
               "  --seed N            the scene's seed (lights' flicker, pose noise); default 0\n"
               "  --q Q1,...,Q7       joint positions [rad] instead of the scene's robot.q0\n"
               "  --cycles N          hold the pose for N control periods (default 0: the initial state only)\n"
               "  --every N           render on cycles k %% N == 0 (default 33)\n"
               "  --cameras LIST      comma-separated camera names (default: every camera of the file)\n"
               "  --camera-size WxH   every camera at this size, intrinsics scaled (default: the file's)\n"
               "  --msaa N            samples per pixel (default 4)\n"
               "  --gl-device D       EGL device: auto, software, or an index (default auto)\n"
               "  --poses             print each camera's T_world_optical (row-major 4x4) at cycle 0\n");
}

bool write_ppm(const std::string& path, const tao::sim::Image& im) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return false;
  std::fprintf(f, "P6\n%d %d\n255\n", im.width, im.height);
  const bool ok = std::fwrite(im.rgb.data(), 1, im.rgb.size(), f) == im.rgb.size();
  return std::fclose(f) == 0 && ok;
}

}  // namespace

int main(int argc, char** argv) {
  std::string scene_path, out = ".", q_arg, cameras, size, device;
  uint64_t seed = 0;
  long cycles = 0;
  int every = 33, msaa = 4;
  bool poses = false;
  enum { O_SCENE = 256, O_OUT, O_SEED, O_Q, O_CYCLES, O_EVERY, O_CAMS, O_SIZE, O_MSAA, O_DEV, O_POSES, O_HELP };
  static const option opts[] = {{"scene", required_argument, nullptr, O_SCENE},
                                {"out", required_argument, nullptr, O_OUT},
                                {"seed", required_argument, nullptr, O_SEED},
                                {"q", required_argument, nullptr, O_Q},
                                {"cycles", required_argument, nullptr, O_CYCLES},
                                {"every", required_argument, nullptr, O_EVERY},
                                {"cameras", required_argument, nullptr, O_CAMS},
                                {"camera-size", required_argument, nullptr, O_SIZE},
                                {"msaa", required_argument, nullptr, O_MSAA},
                                {"gl-device", required_argument, nullptr, O_DEV},
                                {"poses", no_argument, nullptr, O_POSES},
                                {"help", no_argument, nullptr, O_HELP},
                                {nullptr, 0, nullptr, 0}};
  auto integer = [](const char* s, const char* what, long lo, long hi) {
    char* end = nullptr;
    const long v = std::strtol(s, &end, 10);
    if (!end || *end || v < lo || v > hi) {
      std::fprintf(stderr, "tao_render: bad %s '%s' (expected %ld .. %ld)\n", what, s, lo, hi);
      std::exit(2);
    }
    return v;
  };
  int c;
  while ((c = getopt_long(argc, argv, "", opts, nullptr)) != -1) {
    switch (c) {
      case O_SCENE: scene_path = optarg; break;
      case O_OUT: out = optarg; break;
      case O_SEED: seed = static_cast<uint64_t>(integer(optarg, "--seed", 0, 1L << 53)); break;
      case O_Q: q_arg = optarg; break;
      case O_CYCLES: cycles = integer(optarg, "--cycles", 0, 100000000); break;
      case O_EVERY: every = static_cast<int>(integer(optarg, "--every", 1, 1000000)); break;
      case O_CAMS: cameras = optarg; break;
      case O_SIZE: size = optarg; break;
      case O_MSAA: msaa = static_cast<int>(integer(optarg, "--msaa", 1, 64)); break;
      case O_DEV: device = optarg; break;
      case O_POSES: poses = true; break;
      case O_HELP: usage(stdout); return 0;
      default: usage(stderr); return 2;
    }
  }
  if (optind < argc || scene_path.empty()) {
    usage(stderr);
    return 2;
  }
  tao::sim::SceneSpec scene;
  std::string err;
  if (!tao::sim::load_scene(scene_path, &scene, &err)) {
    std::fprintf(stderr, "tao_render: %s\n", err.c_str());
    return 2;
  }
  if (!q_arg.empty()) {
    scene.robot.q0.clear();
    for (const std::string& v : tao::sim::split_commas(q_arg)) {
      char* end = nullptr;
      scene.robot.q0.push_back(std::strtod(v.c_str(), &end));
      if (v.empty() || *end) {
        std::fprintf(stderr, "tao_render: bad --q '%s'\n", q_arg.c_str());
        return 2;
      }
    }
  }
  scene.duration_s = 1e9;
  tao::sim::Sim sim;
  if (!sim.init(scene, seed, &err)) {
    std::fprintf(stderr, "tao_render: scene %s: %s\n", scene_path.c_str(), err.c_str());
    return 2;
  }
  tao::sim::CameraOptions opt;
  opt.mode = tao::sim::CameraOptions::Mode::kSync;
  opt.every = every;
  opt.msaa = msaa;
  opt.device = device;
  if (!cameras.empty()) opt.only = tao::sim::split_commas(cameras);
  if (!size.empty() && std::sscanf(size.c_str(), "%dx%d", &opt.width, &opt.height) != 2) {
    std::fprintf(stderr, "tao_render: bad --camera-size '%s' (WxH)\n", size.c_str());
    return 2;
  }
  std::vector<tao::sim::CameraSpec> cams;
  tao::sim::CameraRig rig;
  if (!tao::sim::load_cameras(tao::sim::cameras_file(scene), &cams, &err) || !rig.init(sim, cams, opt, seed, &err)) {
    std::fprintf(stderr, "tao_render: %s\n", err.c_str());
    return 2;
  }
  std::fprintf(stderr, "tao_render: %s\n", rig.renderer().c_str());
  if (poses) {
    for (const auto& cam : rig.cameras()) {
      const tao::sim::Pose T = sim.model().link_pose(sim.model().link_index(cam.frame));
      std::printf("%s", cam.name.c_str());
      for (int i = 0; i < 4; ++i)
        for (int k = 0; k < 4; ++k) std::printf(" %.17g", T.matrix()(i, k));
      std::printf("\n");
    }
  }
  int written = 0;
  bool ok = true;
  rig.set_sink([&](const tao::sim::Image& im) {
    char name[256];
    std::snprintf(name, sizeof name, "/%s_%06" PRId64 ".ppm", im.camera.c_str(), im.cycle);
    ok = write_ppm(out + name, im) && ok;
    ++written;
  });
  tao::sim::Command cmd;
  cmd.mode = tao::sim::ServoMode::kPosition;
  for (int i = 0; i < sim.num_joints(); ++i) cmd.q_cmd.push_back(sim.q(i));
  rig.on_period(sim);
  for (long k = 0; k < cycles && !sim.done(); ++k) {
    sim.step(&cmd, false);
    rig.on_period(sim);
  }
  if (!ok) {
    std::fprintf(stderr, "tao_render: cannot write into '%s'\n", out.c_str());
    return 2;
  }
  std::fprintf(stderr, "tao_render: %d images in %s\n", written, out.c_str());
  return 0;
}
