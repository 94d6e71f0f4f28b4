// make bench: per-cycle time of tao_core_step in contact mode (admittance + DLS IK every cycle) for one arm and
// for two arms stepped back to back, >= 1e5 cycles each; p50/p99/p99.9/max and the allocation count. Then the
// work of each cycle alone, by the kind of cycle (what the long cycles do): a scripted episode through every kind
// (hold, free motion, chunk arrival, contact entry, contact, contact exit with the recovery's plan, recovery), each
// cycle stepped kRepeat times from a copy of the same state and timed by the fastest try, so what is left is
// the cycle's own work, not what the machine did to it (preemption, cache refills after it, interrupts).
// The closed-loop runs also time an anchor after every cycle (ReportTail): identical work each time, so its
// tail is the machine's, in the same run.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <vector>

#include "alloc_count.h"
#include "core_test_util.h"

using namespace taotest;

namespace {

constexpr int kCycles = 200000;

double NowNs(clockid_t clk = CLOCK_MONOTONIC) {
  timespec ts;
  clock_gettime(clk, &ts);
  return static_cast<double>(ts.tv_sec) * 1e9 + static_cast<double>(ts.tv_nsec);
}

double Pct(std::vector<double> v, double q) {  // [us] of ns samples
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * static_cast<double>(v.size() - 1))] / 1000.0;
}

// Takes the samples by reference but leaves their order alone: ReportTail pairs them with their cycles after.
void Report(const char *what, const std::vector<double> &ns, long allocs, int contact, int arms) {
  // On a shared machine the tail is preemption: also the p99.9 of the quietest of 10 consecutive blocks
  constexpr size_t kBlocks = 10;
  const size_t block = ns.size() / kBlocks;
  double quiet = 1e300;
  for (size_t b = 0; b < kBlocks; ++b)
    quiet = std::min(quiet, Pct(std::vector<double>(ns.begin() + static_cast<long>(b * block),
                                                    ns.begin() + static_cast<long>((b + 1) * block)),
                                0.999));
  std::printf("%-34s cycles=%zu  p50=%.2f us  p99=%.2f us  p99.9=%.2f us  max=%.2f us  (per arm p99.9=%.2f us; "
              "quietest 1/10 block p99.9=%.2f us)  allocs=%ld  contact=%d%%\n",
              what, ns.size(), Pct(ns, 0.5), Pct(ns, 0.99), Pct(ns, 0.999), Pct(ns, 1.0), Pct(ns, 0.999) / arms,
              quiet, allocs, 100 * contact / static_cast<int>(ns.size()));
}

// A chunk whose targets move (0.03 rad sine per joint about home), so that its offer does a chunk's real work:
// the fit of every joint and a transition from the reference in execution.
tao_core_chunk_t MovingChunk(int64_t seq, int64_t t_obs_us, const double wrench_d[6], double p_c) {
  tao_core_chunk_t chunk = HoldChunk(seq, t_obs_us, kHome, wrench_d, p_c);
  for (int f = 0; f < chunk.num_frames; ++f) {
    const double t = static_cast<double>(t_obs_us + static_cast<int64_t>(f) * chunk.frame_period_us) * 1e-6;
    for (int j = 0; j < kNJ; ++j) chunk.q_target[f][j] = kHome[j] + 0.03 * std::sin(t + j);
  }
  return chunk;
}


// What the tail is made of, from the same run's thread CPU times: the cycles that took a chunk (a 5 Hz chunk is
// 0.5 % of the cycles, so they alone could make the p99.9) against the others; and the machine's own share, from
// an anchor stepped right after every cycle: one saved contact cycle stepped again from a copy of the same state
// with the same input, so it does identical work each time and its spread is what the machine adds.
void ReportTail(const std::vector<double> &cpu_ns, const std::vector<char> &chunk_cycle,
                const std::vector<double> &anchor_ns, int arms) {
  std::vector<double> with, without;
  for (size_t i = 0; i < cpu_ns.size(); ++i) (chunk_cycle[i] ? with : without).push_back(cpu_ns[i]);
  std::printf("  tail by cycle (thread CPU): %zu chunk cycles p50=%.2f p99=%.2f max=%.2f us; the other %zu: "
              "p50=%.2f p99.9=%.2f us\n",
              with.size(), Pct(with, 0.5), Pct(with, 0.99), Pct(with, 1.0), without.size(), Pct(without, 0.5),
              Pct(without, 0.999));
  const double a50 = Pct(anchor_ns, 0.5), a999 = Pct(anchor_ns, 0.999), c999 = Pct(cpu_ns, 0.999) / arms;
  // Interruptions add time (a vCPU descheduled, an interrupt, the cache refilled after it): what the machine adds
  // to identical work at p99.9 is the anchor's p99.9 - p50.
  const double added = a999 - a50;
  std::printf("  anchor: the same contact cycle again after each (identical work; thread CPU): p50=%.2f us  p99=%.2f us"
              "  p99.9=%.2f us  max=%.2f us: the machine adds %.2f us at p99.9\n",
              a50, Pct(anchor_ns, 0.99), a999, Pct(anchor_ns, 1.0), added);
  std::printf("  per arm p99.9 %.2f us: target <= 20 us %s; less what the machine adds to identical work "
              "(%.2f us / %d arm%s): %.2f us\n",
              c999, c999 <= 20.0 ? "MET" : "NOT met", added, arms, arms > 1 ? "s" : "", c999 - added / arms);
}

void Run(int arms) {
  const tao_config_t cfg = DefaultConfig();
  tao_core_t core[2];
  std::vector<PlaneWorld> worlds;
  for (int a = 0; a < arms; ++a) {
    char msg[256];
    if (tao_core_init(&core[a], &cfg.arm[a], msg, sizeof(msg)) != 0) {
      std::printf("init: %s\n", msg);
      return;
    }
    worlds.emplace_back(cfg.arm[a]);
    tao_pose_t T0;
    tao_kin_fk(&worlds.back().chain, kHome, cfg.arm[a].ctrl_frame, &T0);
    worlds.back().plane_z = T0.p[2] - 0.005;
  }
  const double wd[6] = {0, 0, 8.0, 0, 0, 0};
  std::vector<double> ns, cpu_ns;  // wall clock; and this thread's CPU time (what preemption does not inflate)
  std::vector<double> anchor_ns;   // thread CPU time of the anchor (ReportTail)
  std::vector<char> chunk_cycle;
  ns.reserve(kCycles);
  cpu_ns.reserve(kCycles);
  anchor_ns.reserve(kCycles);
  chunk_cycle.reserve(kCycles);
  static tao_core_t anchor_saved, anchor;  // static: 10 kB plain values
  tao_core_input_t anchor_in;
  tao_core_output_t anchor_out;
  tao_core_chunk_t chunk;
  int contact = 0;
  const int warmup = 1000;
  long allocs = 0;
  for (int k = 0; k < kCycles + warmup; ++k) {
    if (k == warmup) tao_alloc_count_start();
    const bool send = k % 200 == 0;  // a 5 Hz chunk, consumed inside the timed step like on the robot
    tao_core_input_t in[2];
    for (int a = 0; a < arms; ++a) {
      if (send && a == 0) chunk = MovingChunk(k / 200 + 1, worlds[0].t_us, wd, 1.0);
      worlds[static_cast<size_t>(a)].Input(&in[a], send ? &chunk : nullptr, TAO_CMD_ENABLE);
    }
    tao_core_output_t out[2];
    const double c0 = NowNs(CLOCK_THREAD_CPUTIME_ID);
    const double t0 = NowNs();
    for (int a = 0; a < arms; ++a) tao_core_step(&core[a], &in[a], &out[a]);
    const double t1 = NowNs();
    const double c1 = NowNs(CLOCK_THREAD_CPUTIME_ID);
    for (int a = 0; a < arms; ++a) worlds[static_cast<size_t>(a)].Apply(out[a]);
    if (k == warmup - 1) {  // the anchor's cycle: arm 0's next contact cycle, without a chunk
      std::memcpy(&anchor_saved, &core[0], sizeof(anchor_saved));
      worlds[0].Input(&anchor_in, nullptr, TAO_CMD_ENABLE);
    }
    if (k >= warmup) {
      ns.push_back(t1 - t0);
      cpu_ns.push_back(c1 - c0);
      chunk_cycle.push_back(send);
      contact += out[0].gate;
      std::memcpy(&anchor, &anchor_saved, sizeof(anchor));
      const double a0 = NowNs(CLOCK_THREAD_CPUTIME_ID);
      tao_core_step(&anchor, &anchor_in, &anchor_out);
      anchor_ns.push_back(NowNs(CLOCK_THREAD_CPUTIME_ID) - a0);
    }
  }
  allocs = tao_alloc_count_stop();
  char what[64];
  std::snprintf(what, sizeof(what), "core step, %d arm%s, contact+IK", arms, arms > 1 ? "s" : "");
  Report(what, ns, allocs, contact, arms);
  std::snprintf(what, sizeof(what), "  same, thread CPU time");
  Report(what, cpu_ns, allocs, contact, arms);
  ReportTail(cpu_ns, chunk_cycle, anchor_ns, arms);
}

// ---------- the work of each cycle alone, by kind ----------

enum Kind { kHold, kFree, kChunk, kEntry, kContact, kExit, kRecovery, kKinds };
// p_c changes with a chunk: entry and exit cycles carry a chunk's work too
const char *const kKindNames[kKinds] = {"hold",    "free motion",           "chunk arrival", "contact entry + chunk",
                                        "contact", "contact exit (plan) + chunk", "recovery"};

void WorkByKind() {
  constexpr int kRepeat = 5, kEpisode = 30000;
  const tao_config_t cfg = DefaultConfig();
  static tao_core_t core, trial;  // static: a plain value, copied per try
  char msg[256];
  if (tao_core_init(&core, &cfg.arm[0], msg, sizeof(msg)) != 0) {
    std::printf("init: %s\n", msg);
    return;
  }
  PlaneWorld world(cfg.arm[0]);
  tao_pose_t T0;
  tao_kin_fk(&world.chain, kHome, cfg.arm[0].ctrl_frame, &T0);
  world.plane_z = T0.p[2] - 0.004;
  world.k_env = 2000.0;
  const double wd[6] = {0, 0, 6.0, 0, 0, 0};
  std::vector<double> all, by[kKinds];
  // stages alone, on copies of the state of the cycles that run them (fastest of kRepeat): the chunk's fit and
  // transition (refproc offer), the contact branch's kinematics (J at q_pos, FK, DLS at q_cmd), the recovery's plan
  double offer_max = 0.0, kin_max = 0.0, plan_max = 0.0;
  auto best_of = [&](auto &&fn) {
    double best = 1e300;
    for (int r = 0; r < kRepeat; ++r) {
      std::memcpy(&trial, &core, sizeof(core));
      const double c0 = NowNs(CLOCK_THREAD_CPUTIME_ID);
      fn();
      best = std::min(best, NowNs(CLOCK_THREAD_CPUTIME_ID) - c0);
    }
    return best;
  };
  int prev_gate = 0;
  for (int k = 0; k < kEpisode; ++k) {
    // 3 s periods: 0.4 s hold, then RUN: 1.1 s free motion, 1 s contact (p_c = 1) sliding on the plane, exit
    const int ph = k % 3000;
    const uint32_t cmds = ph < 400 ? 0u : static_cast<uint32_t>(TAO_CMD_ENABLE);
    const bool send = k % 200 == 0;
    tao_core_chunk_t chunk = MovingChunk(k / 200 + 1, world.t_us, wd, ph >= 1500 && ph < 2500 ? 1.0 : 0.0);
    tao_core_input_t in;
    world.Input(&in, send ? &chunk : nullptr, cmds);
    tao_core_output_t out;
    double best = 1e300;
    for (int r = 0; r < kRepeat; ++r) {
      std::memcpy(&trial, &core, sizeof(core));
      const double c0 = NowNs(CLOCK_THREAD_CPUTIME_ID);
      tao_core_step(&trial, &in, &out);
      best = std::min(best, NowNs(CLOCK_THREAD_CPUTIME_ID) - c0);
    }
    if (k >= 1000 && send) {
      double lo[kNJ], hi[kNJ];
      for (int j = 0; j < kNJ; ++j) {
        lo[j] = core.chain.joint[j].lower;
        hi[j] = core.chain.joint[j].upper;
      }
      offer_max = std::max(offer_max, best_of([&] { tao_refproc_offer(&trial.ref, &chunk, in.t_us, lo, hi); }));
    }
    if (k >= 1000 && prev_gate) {  // the contact branch's kinematics, and the plan if this cycle exits
      double J[6 * kNJ], tw[6] = {0.01, 0, -0.01, 0, 0, 0}, qd[kNJ];
      tao_pose_t T;
      tao_kin_dls_info_t info;
      kin_max = std::max(kin_max, best_of([&] {
        tao_kin_jacobian(&trial.chain, trial.q_cmd, trial.p.ctrl_frame, J, &T);
        tao_kin_fk(&trial.chain, trial.q_cmd, trial.p.ctrl_frame, &T);
        tao_kin_dls_velocity(&trial.chain, trial.q_cmd, trial.p.ctrl_frame, tw, &trial.p.dls, qd, &info);
      }));
      double q_des[kNJ];
      plan_max = std::max(plan_max, best_of([&] { tao_gate_position(&trial.gate, trial.q_cmd, trial.q_cmd, q_des); }));
    }
    tao_core_step(&core, &in, &out);
    world.Apply(out);
    Kind kind = out.mode != TAO_MODE_RUN ? kHold
                : out.gate && !prev_gate ? kEntry
                : !out.gate && prev_gate ? kExit
                : send                   ? kChunk
                : out.gate               ? kContact
                : out.blending           ? kRecovery
                                         : kFree;
    prev_gate = out.mode == TAO_MODE_RUN ? out.gate : 0;
    if (k < 1000) continue;
    all.push_back(best);
    by[kind].push_back(best);
  }
  uint32_t fatal = 0;
  for (int b = 0; b < TAO_FAULT_COUNT; ++b)
    if (core.fault_count[b] && ((1u << b) & TAO_FAULTS_FATAL)) fatal |= 1u << b;
  if (fatal) std::printf("work by kind: the episode faulted (0x%x): figures below are not of every kind\n", fatal);
  const std::vector<double> &ns = all;
  std::printf("work per cycle alone (fastest of %d tries, thread CPU), 1 arm, %zu cycles of every kind:  p50=%.2f us  "
              "p99=%.2f us  p99.9=%.2f us  max=%.2f us\n",
              kRepeat, ns.size(), Pct(ns, 0.5), Pct(ns, 0.99), Pct(ns, 0.999), Pct(ns, 1.0));
  for (int i = 0; i < kKinds; ++i) {
    std::vector<double> &v = by[i];
    if (v.empty()) continue;
    std::sort(v.begin(), v.end());
    std::printf("  %-28s cycles=%-6zu p50=%6.2f us  max=%6.2f us\n", kKindNames[i], v.size(),
                v[v.size() / 2] / 1000.0, v.back() / 1000.0);
  }
  std::printf("  stages alone, max: refproc offer (fit + transition) %.2f us, contact kinematics (J, FK, DLS) %.2f us, "
              "gate position branch incl. the C2 plan %.2f us\n",
              offer_max / 1000.0, kin_max / 1000.0, plan_max / 1000.0);
  std::printf("  the worst cycle's own work %.2f us: <= 20 us per arm %s\n", Pct(ns, 1.0),
              Pct(ns, 1.0) <= 20.0 ? "MET" : "NOT met");
}

}  // namespace

int main() {
  std::printf("bench_core: target p99.9 <= 20 us per arm (allocation count must be 0)\n");
  Run(1);
  Run(2);
  WorkByKind();
  return 0;
}
