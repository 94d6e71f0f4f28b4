// bench_render — the cameras' cost (issue 14): the arm swinging over the HIL scene's pad (tools/hil_scenes/
// press_pad.toml), the G1's three cameras at 96 x 96.
//   1. render time per frame (one camera) and per 30 Hz tick (three cameras), in line: snapshot, draw, MSAA
//      resolve, read-back; p50/p99/p99.9/max; also without MSAA;
//   2. the physics thread's share in real time: one snapshot and hand-over (what on_period() costs the 1 kHz loop);
//   3. lockstep over the udp CAN bus against a firmware stand-in, cameras off and on (their own thread, as tao_sim):
//      real-time factor and period times;
//   4. real time, 3 s each, cameras off and on: deadline misses, frames dropped by the renderer.
// Targets: 3 cameras <= 3 ms per tick at 96 x 96; lockstep with cameras >= 5x real time.
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <thread>
#include <vector>

#include "../tests/fw_standin.hpp"
#include "tao/sim/cameras.hpp"
#include "tao/sim/runner.hpp"

#ifndef TAO_SOURCE_DIR
#error TAO_SOURCE_DIR
#endif

namespace {

using tao::sim::monotonic_ns;

struct Pct {
  double p50, p99, p999, max;
};

Pct percentiles(std::vector<int64_t> ns) {
  std::sort(ns.begin(), ns.end());
  auto at = [&](double p) { return static_cast<double>(ns[static_cast<size_t>(p * static_cast<double>(ns.size() - 1))]) * 1e-3; };
  return {at(0.5), at(0.99), at(0.999), static_cast<double>(ns.back()) * 1e-3};
}

void print(const char* what, const std::vector<int64_t>& ns, const char* unit_note = "") {
  const Pct p = percentiles(ns);
  std::printf("%-44s n %5zu  [us] p50 %7.1f  p99 %7.1f  p99.9 %7.1f  max %7.1f%s\n", what, ns.size(), p.p50, p.p99,
              p.p999, p.max, unit_note);
}

const char* met(bool ok) { return ok ? "MET" : "NOT met"; }

constexpr int kWarmup = 5;  // ticks rendered before the measured ones (llvmpipe compiles shader variants then)

tao::sim::Command swing(const std::vector<double>& q0, int64_t k) {
  tao::sim::Command c;
  c.mode = tao::sim::ServoMode::kPosition;
  c.q_cmd = q0;
  const double s = std::sin(2 * M_PI * 0.5 * static_cast<double>(k) * 1e-3);
  c.q_cmd[0] += 0.3 * s;
  c.q_cmd[3] -= 0.3 * s;
  return c;
}

// CPU time of the whole process [ns] (llvmpipe's rasterizer threads included): what a render costs on a
// shared machine, where wall time also counts the other processes' turns.
int64_t process_cpu_ns() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

// In-line rendering of `ticks` ticks (every 33 periods of the swing): the wall time of each on_period() that
// renders; *cpu_us: the process CPU time per render, mean [us].
std::vector<int64_t> inline_ticks(const tao::sim::SceneSpec& sc, const std::vector<tao::sim::CameraSpec>& cams,
                                  tao::sim::CameraOptions opt, int ticks, std::string* renderer, double* cpu_us,
                                  tao::sim::CameraStats* stats = nullptr) {
  tao::sim::Sim sim;
  std::string err;
  tao::sim::CameraRig rig;
  if (!sim.init(sc, 1, &err) || !rig.init(sim, cams, opt, 1, &err)) {
    std::fprintf(stderr, "bench_render: %s\n", err.c_str());
    std::exit(1);
  }
  *renderer = rig.renderer();
  std::vector<int64_t> ns;
  int64_t cpu = 0;
  for (int64_t k = 1; static_cast<int>(ns.size()) < ticks; ++k) {
    const tao::sim::Command c = swing(sc.robot.q0, k);
    sim.step(&c, false);
    const int64_t t = monotonic_ns(), c0 = process_cpu_ns();
    rig.on_period(sim);
    if (k % opt.every == 0 && k > kWarmup * opt.every) {
      ns.push_back(monotonic_ns() - t);
      cpu += process_cpu_ns() - c0;
    }
  }
  *cpu_us = static_cast<double>(cpu) * 1e-3 / static_cast<double>(ns.size());
  if (stats) *stats = rig.stats();
  return ns;
}

struct BusRun {
  std::vector<int64_t> period_ns;
  tao::sim::RunResult r;
  tao::sim::CameraStats cams;
  double snapshot_us_max = 0;
};

// run_episode over the udp bus against the firmware stand-in, with the cameras in `mode` (or none).
BusRun bus_run(const tao::sim::SceneSpec& sc, const std::vector<tao::sim::CameraSpec>& cams, bool cameras, bool lockstep,
               int periods, const std::string& spec) {
  BusRun out;
  tao::sim::Firmware fw;
  tao::sim::Sim sim;
  tao::sim::RobotBus bus;
  std::string err;
  if (!fw.open(spec) || !sim.init(sc, 1, &err) || !bus.open(spec, &err)) {
    std::fprintf(stderr, "bench_render: cannot open the udp bus (run inside scripts/netns.sh) %s\n", err.c_str());
    std::exit(1);
  }
  std::unique_ptr<tao::sim::CameraRig> rig;
  if (cameras) {
    tao::sim::CameraOptions opt;
    opt.mode = lockstep ? tao::sim::CameraOptions::Mode::kLockstep : tao::sim::CameraOptions::Mode::kRealtime;
    rig = std::make_unique<tao::sim::CameraRig>();
    if (!rig->init(sim, cams, opt, 1, &err)) {
      std::fprintf(stderr, "bench_render: %s\n", err.c_str());
      std::exit(1);
    }
    rig->on_period(sim);
  }
  tao::sim::RunOptions opt;
  opt.lockstep = lockstep;
  opt.max_cycles = periods;
  opt.lockstep_timeout_s = 2.0;
  int64_t last = 0;
  out.period_ns.reserve(static_cast<size_t>(periods));
  tao::sim::RunHooks hooks;
  hooks.on_cycle = [&](const tao::sim::Sim& s) {
    if (rig) rig->on_period(s);
    const int64_t t = monotonic_ns();
    if (last) out.period_ns.push_back(t - last);
    last = t;
  };
  std::thread robot([&] { out.r = tao::sim::run_episode(sim, bus, opt, hooks); });
  const int64_t give_up = monotonic_ns() + static_cast<int64_t>(periods) * 1000000 + 30000000000LL;
  for (int k = 0; k < periods && monotonic_ns() < give_up; ++k) {
    if (!fw.wait_period(3000)) break;
    fw.send_cmd(fw.sync_cycle, swing(sc.robot.q0, fw.sync_cycle).q_cmd);
  }
  robot.join();
  if (rig) {
    rig->flush();
    out.cams = rig->stats();
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  const int ticks = argc > 1 ? std::atoi(argv[1]) : 300;
  tao::sim::SceneSpec sc;
  std::vector<tao::sim::CameraSpec> cams;
  std::string err;
  if (!tao::sim::load_scene(TAO_SOURCE_DIR "/tools/hil_scenes/press_pad.toml", &sc, &err) ||
      !tao::sim::load_cameras(tao::sim::cameras_file(sc), &cams, &err)) {
    std::fprintf(stderr, "bench_render: %s\n", err.c_str());
    return 1;
  }
  sc.duration_s = 1e9;
  std::string renderer;
  tao::sim::CameraOptions opt;  // in line, MSAA 4x, 96 x 96
  opt.only = {"head"};
  double cpu_frame = 0, cpu_tick = 0, cpu_tick_1x = 0;
  const std::vector<int64_t> frame = inline_ticks(sc, cams, opt, ticks, &renderer, &cpu_frame);
  opt.only.clear();
  tao::sim::CameraStats tick_stats;
  const std::vector<int64_t> tick = inline_ticks(sc, cams, opt, ticks, &renderer, &cpu_tick, &tick_stats);
  opt.msaa = 1;
  const std::vector<int64_t> tick_1x = inline_ticks(sc, cams, opt, ticks, &renderer, &cpu_tick_1x);
  std::printf("renderer: %s\n", renderer.c_str());
  std::printf("workload: press_pad scene, the right arm swinging (joints 1, 4: 0.3 rad at 0.5 Hz), 96 x 96, every 33 periods\n");
  char note[64];
  std::snprintf(note, sizeof note, "  CPU %.0f us", cpu_frame);
  print("render one camera (head), 4x MSAA", frame, note);
  std::snprintf(note, sizeof note, "  CPU %.0f us", cpu_tick);
  print("render one tick: 3 cameras, 4x MSAA", tick, note);
  std::snprintf(note, sizeof note, "  CPU %.0f us", cpu_tick_1x);
  print("render one tick: 3 cameras, no MSAA", tick_1x, note);
  std::printf("%-44s items drawn %.1f, outside the frustum (not drawn) %.1f per tick of 3 cameras\n", "",
              static_cast<double>(tick_stats.draws) / static_cast<double>(tick_stats.frames),
              static_cast<double>(tick_stats.culled) / static_cast<double>(tick_stats.frames));
  const Pct pt = percentiles(tick);
  std::printf("%-44s target p99 <= 3000 us per tick at 96 x 96: %s (p99 %.0f us)\n", "", met(pt.p99 <= 3000), pt.p99);

  // The physics thread's share in real time: snapshot + hand-over, never a render.
  {
    tao::sim::Sim sim;
    tao::sim::CameraRig rig;
    tao::sim::CameraOptions ro;
    ro.mode = tao::sim::CameraOptions::Mode::kRealtime;
    if (!sim.init(sc, 1, &err) || !rig.init(sim, cams, ro, 1, &err)) {
      std::fprintf(stderr, "bench_render: %s\n", err.c_str());
      return 1;
    }
    std::vector<int64_t> ns;
    for (int64_t k = 1; static_cast<int>(ns.size()) < ticks; ++k) {
      const tao::sim::Command c = swing(sc.robot.q0, k);
      sim.step(&c, false);
      const int64_t t = monotonic_ns();
      rig.on_period(sim);
      if (k % ro.every == 0) ns.push_back(monotonic_ns() - t);
    }
    rig.flush();
    print("real time: snapshot + hand-over (1 kHz side)", ns);
  }

  const int periods = std::max(3000, ticks * 10);
  const BusRun off = bus_run(sc, cams, false, true, periods, "udp:renderbench@239.255.68.51:42351");
  const BusRun on = bus_run(sc, cams, true, true, periods, "udp:renderbench@239.255.68.51:42351");
  const double rtf_off = static_cast<double>(off.r.cycles) * sc.dt_control / off.r.wall_s;
  const double rtf_on = static_cast<double>(on.r.cycles) * sc.dt_control / on.r.wall_s;
  print("lockstep over CAN (udp), cameras off: period", off.period_ns);
  print("lockstep over CAN (udp), 3 cameras: period", on.period_ns);
  std::printf("lockstep real-time factor: cameras off %.1fx, 3 cameras %.1fx (%llu frames of %llu ticks, timeouts %llu)\n",
              rtf_off, rtf_on, static_cast<unsigned long long>(on.cams.frames),
              static_cast<unsigned long long>(on.cams.ticks), static_cast<unsigned long long>(on.r.lockstep_timeouts));
  std::printf("%-44s target >= 5x real time with cameras: %s\n", "", met(rtf_on >= 5.0));

  const BusRun rt_off = bus_run(sc, cams, false, false, 3000, "udp:renderbench@239.255.68.52:42352");
  const BusRun rt_on = bus_run(sc, cams, true, false, 3000, "udp:renderbench@239.255.68.52:42352");
  print("real time 1 kHz, cameras off: period", rt_off.period_ns);
  print("real time 1 kHz, 3 cameras: period", rt_on.period_ns);
  std::printf("real time: deadline misses cameras off %llu, on %llu; camera ticks %llu, rendered %llu, dropped %llu; "
              "longest snapshot on the 1 kHz thread %.1f us\n",
              static_cast<unsigned long long>(rt_off.r.deadline_misses),
              static_cast<unsigned long long>(rt_on.r.deadline_misses), static_cast<unsigned long long>(rt_on.cams.ticks),
              static_cast<unsigned long long>(rt_on.cams.frames), static_cast<unsigned long long>(rt_on.cams.dropped),
              rt_on.cams.snapshot_us_max);
  return 0;
}
