// bench_sim — steps per second and real-time factor of the emulator: the arm with the eraser pressing the
// compliant pad (scenes/compliant_surface.toml, ~10 N), (1) physics alone (default F/T model, then the
// fixed-joint reference for comparison), (2) in lockstep over the CAN
// transport (udp bus) against a firmware stand-in answering every SYNC. Prints p50/p99/p99.9/max per period.
// Target (issue 5): >= 50x real time for physics alone at 1 kHz control.
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <thread>
#include <vector>

#include "../tests/fw_standin.hpp"
#include "tao/sim/runner.hpp"

#ifndef TAO_SOURCE_DIR
#error TAO_SOURCE_DIR
#endif

namespace {

using tao::sim::monotonic_ns;

// CPU time of this thread [ns]: on a shared machine wall time also counts the other processes' turns.
int64_t thread_cpu_ns() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

void report(const char* what, std::vector<int64_t> ns, double sim_s) {
  std::sort(ns.begin(), ns.end());
  auto pct = [&](double p) { return static_cast<double>(ns[static_cast<size_t>(p * static_cast<double>(ns.size() - 1))]) * 1e-3; };
  double total = 0;
  for (int64_t v : ns) total += static_cast<double>(v) * 1e-9;
  std::printf("%-34s periods %zu  per period [us]: p50 %.1f  p99 %.1f  p99.9 %.1f  max %.1f\n", what, ns.size(), pct(0.5),
              pct(0.99), pct(0.999), static_cast<double>(ns.back()) * 1e-3);
  std::printf("%-34s %.0f periods/s  real-time factor %.1fx\n", "", static_cast<double>(ns.size()) / total, sim_s / total);
}

}  // namespace

int main(int argc, char** argv) {
  const int periods = argc > 1 ? std::atoi(argv[1]) : 20000;
  tao::sim::SceneSpec sc;
  std::string err;
  if (!tao::sim::load_scene(TAO_SOURCE_DIR "/sim_ode/scenes/compliant_surface.toml", &sc, &err)) {
    std::fprintf(stderr, "%s\n", err.c_str());
    return 1;
  }
  sc.duration_s = 1e9;
  // Physics alone with the default F/T model, then with the fixed-joint reference (model.hpp FtModel).
  for (const tao::sim::FtModel model : {tao::sim::FtModel::kNewtonEuler, tao::sim::FtModel::kJointFeedback}) {
    const bool ne = model == tao::sim::FtModel::kNewtonEuler;
    tao::sim::SceneSpec scm = sc;
    scm.robot.ft_model = model;
    tao::sim::Sim sim;
    if (!sim.init(scm, 1, &err)) {
      std::fprintf(stderr, "%s\n", err.c_str());
      return 1;
    }
    tao::sim::Command c;
    c.mode = tao::sim::ServoMode::kPosition;
    c.q_cmd = sc.robot.q0;
    const int n = ne ? periods : periods / 2;
    std::vector<int64_t> ns;
    ns.reserve(static_cast<size_t>(n));
    const int64_t cpu0 = thread_cpu_ns();
    for (int k = 0; k < n; ++k) {
      const int64_t t = monotonic_ns();
      sim.step(&c, false);
      ns.push_back(monotonic_ns() - t);
    }
    const double cpu_s = static_cast<double>(thread_cpu_ns() - cpu0) * 1e-9;
    std::printf("workload: eraser on the compliant pad, F_z(sensor) = %.2f N, pad contact %s, %d substep(s), F/T %s\n",
                sim.wrench_true()[2], sim.objects()[0].in_contact ? "yes" : "NO", sc.substeps,
                ne ? "Newton-Euler (default)" : "fixed-joint feedback (reference, 6 more LCP rows)");
    report(ne ? "physics alone (1 kHz control)" : "physics alone, F/T joint feedback", ns, n * sc.dt_control);
    std::printf("%-34s CPU time %.1f us/period: real-time factor %.1fx on an idle core%s\n", "",
                cpu_s / n * 1e6, n * sc.dt_control / cpu_s, ne ? " (target >= 50x)" : "");
  }
  {
    const int n = std::min(periods, 5000);
    const std::string spec = "udp:simbench@239.255.68.50:42350";
    tao::sim::Firmware fw;
    tao::sim::Sim sim;
    tao::sim::RobotBus bus;
    if (!fw.open(spec) || !sim.init(sc, 1, &err) || !bus.open(spec, &err)) {
      std::fprintf(stderr, "lockstep bench: cannot open the udp bus (run inside scripts/netns.sh) %s\n", err.c_str());
      return 1;
    }
    tao::sim::RunOptions opt;
    opt.max_cycles = n;
    opt.lockstep_timeout_s = 2.0;
    std::vector<int64_t> ns;
    ns.reserve(static_cast<size_t>(n));
    int64_t last = 0;
    tao::sim::RunHooks hooks;
    hooks.on_cycle = [&](const tao::sim::Sim&) {
      const int64_t t = monotonic_ns();
      if (last) ns.push_back(t - last);
      last = t;
    };
    tao::sim::RunResult r;
    std::thread robot([&] { r = tao::sim::run_episode(sim, bus, opt, hooks); });
    for (int k = 0; k < n; ++k) {
      if (!fw.wait_period(3000)) break;
      fw.send_cmd(fw.sync_cycle, sc.robot.q0);
    }
    robot.join();
    std::printf("lockstep: %lld periods, timeouts %llu, stale commands %llu, bus %s\n", static_cast<long long>(r.cycles),
                static_cast<unsigned long long>(r.lockstep_timeouts),
                static_cast<unsigned long long>(bus.counters().cmd_stale), bus.describe().c_str());
    report("lockstep over CAN (udp)", ns, static_cast<double>(ns.size()) * sc.dt_control);
  }
  return 0;
}
