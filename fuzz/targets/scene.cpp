// libFuzzer target: the emulator's scene loader (tao::sim::load_scene, sim_ode/include/tao/sim/scene.hpp) on any
// bytes. A scene is a file whose relative paths are taken from its own folder, so each input is written to
// <tmp>/sim_ode/scenes/fuzz.toml beside a link <tmp>/urdf -> the source tree's urdf/: the shipped scenes
// ("../../urdf/...") resolve as they do in the tree. A refusal must say why; an accepted scene must build the
// emulator (Sim::init, or a refusal with a message) and step it: what the loader lets through, the world takes.
#include <sys/stat.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "tao/sim/scene.hpp"
#include "tao/sim/sim.hpp"

namespace {

std::string g_dir, g_scene;

void cleanup() {
  std::remove(g_scene.c_str());
  std::remove((g_dir + "/urdf").c_str());
  rmdir((g_dir + "/sim_ode/scenes").c_str());
  rmdir((g_dir + "/sim_ode").c_str());
  rmdir(g_dir.c_str());
}

void make_dir() {
  // memory, not disk, where there is a tmpfs: every input is a file written and read back
  const char* tmp = std::getenv("TMPDIR");
  if (!tmp || !*tmp) tmp = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
  std::string templ = std::string(tmp) + "/tao_fuzz_scene_XXXXXX";
  if (!mkdtemp(templ.data())) std::abort();
  g_dir = templ;
  if (mkdir((g_dir + "/sim_ode").c_str(), 0700) != 0 || mkdir((g_dir + "/sim_ode/scenes").c_str(), 0700) != 0 ||
      symlink(TAO_SOURCE_DIR "/urdf", (g_dir + "/urdf").c_str()) != 0)
    std::abort();
  g_scene = g_dir + "/sim_ode/scenes/fuzz.toml";
  std::atexit(cleanup);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (g_dir.empty()) make_dir();
  FILE* f = std::fopen(g_scene.c_str(), "wb");
  if (!f || std::fwrite(data, 1, size, f) != size || std::fclose(f) != 0) std::abort();
  tao::sim::SceneSpec sc;
  std::string err;
  if (!tao::sim::load_scene(g_scene, &sc, &err)) {
    if (err.empty()) std::abort();  // a refusal must say why
    return 0;
  }
  tao::sim::Sim sim;
  if (!sim.init(sc, 1, &err)) {
    if (err.empty()) std::abort();
    return 0;
  }
  for (int k = 0; k < 5; ++k) sim.step(nullptr, false);
  return 0;
}
