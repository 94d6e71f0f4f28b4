// runner.cpp — lockstep and real-time drivers of the emulator (runner.hpp, sim_ode/README.md).
#include "tao/sim/runner.hpp"

namespace tao::sim {

RunResult run_episode(Sim& sim, RobotBus& bus, const RunOptions& opt, const RunHooks& hooks) {
  RunResult r;
  const int64_t period_ns = static_cast<int64_t>(sim.scene().dt_control * 1e9 + 0.5);
  const int64_t t0 = monotonic_ns();
  int consecutive_timeouts = 0;
  auto flush_events = [&] {
    for (const Event& e : sim.take_events())
      if (hooks.on_event) hooks.on_event(sim, e);
  };
  flush_events();
  while (!sim.done()) {
    if (opt.max_cycles > 0 && r.cycles >= opt.max_cycles) {
      r.reason = "cycle limit";
      break;
    }
    if (opt.stop && *opt.stop) {
      r.exit = RunResult::kStopped;
      r.reason = "stopped by signal";
      break;
    }
    const uint32_t k = static_cast<uint32_t>(sim.cycle());
    bus.send_period(sim, k, opt.lockstep);
    bool have;
    if (opt.lockstep) {
      // The emulator is the clock: period k runs only with its command, or after the timeout (then faulted).
      have = bus.receive(k, monotonic_ns() + static_cast<int64_t>(opt.lockstep_timeout_s * 1e9), true);
      if (!have) {
        ++r.lockstep_timeouts;
        sim.raise_fault(kFaultLockstepTimeout);
        if (++consecutive_timeouts >= opt.max_lockstep_timeouts) {
          flush_events();
          r.exit = RunResult::kPeerDead;
          r.reason = "no command for " + std::to_string(consecutive_timeouts) + " consecutive periods (peer dead?)";
          break;
        }
      } else {
        consecutive_timeouts = 0;
      }
    } else {
      // Real time: absolute deadlines t0 + (k + 1) period; the newest command for k that arrived in time counts.
      const int64_t deadline = t0 + (static_cast<int64_t>(k) + 1) * period_ns;
      have = bus.receive(k, deadline, false);
      if (monotonic_ns() > deadline + period_ns / 2) ++r.deadline_misses;
    }
    GripperMode grip_mode;
    double grip_opening;
    if (bus.take_gripper_command(&grip_mode, &grip_opening)) sim.command_gripper(grip_mode, grip_opening);
    sim.step(have ? &bus.command() : nullptr, bus.estop());
    ++r.cycles;
    if (hooks.on_cycle) hooks.on_cycle(sim);
    flush_events();
  }
  if (sim.done() && r.reason.empty()) r.reason = "episode ended";
  r.wall_s = static_cast<double>(monotonic_ns() - t0) * 1e-9;
  return r;
}

}  // namespace tao::sim
