// The robot side on the udp bus against a firmware stand-in built on can_proto (the firmware's transport):
// the lockstep handshake, tracking through the codec, a dead peer, the e-stop frame, real-time pacing.
// Runs inside the loopback netns (make test wraps every test in scripts/netns.sh).
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <thread>

#include "fw_standin.hpp"
#include "sim_test_util.hpp"
#include "tao/sim/runner.hpp"

namespace tao::sim {
namespace {


// A group/port of its own (239.255.68.x: outside the 239.255.67.x range tao_can derives from bus names) so
// parallel tests of other components never cross this bus.
std::string bus_spec(int n) { return "udp:simtest@239.255.68." + std::to_string(n) + ":" + std::to_string(42300 + n); }

SceneSpec table() { return test::load("table.toml"); }

struct RobotThread {
  Sim sim;
  RobotBus bus;
  RunOptions opt;
  RunResult result;
  RunHooks hooks;
  std::thread th;
  bool start(const SceneSpec& sc, const std::string& spec) {
    std::string err;
    if (!sim.init(sc, 3, &err) || !bus.open(spec, &err)) {
      ADD_FAILURE() << err;
      return false;
    }
    th = std::thread([this] { result = run_episode(sim, bus, opt, hooks); });
    return true;
  }
  ~RobotThread() {
    if (th.joinable()) th.join();
  }
};

TEST(Bus, InLockstepTheRobotAdvancesExactlyOnePeriodPerCommandAndTracksIt) {
  const std::string spec = bus_spec(1);
  Firmware fw;
  ASSERT_TRUE(fw.open(spec));
  SceneSpec sc = table();
  constexpr int kPeriods = 400;
  RobotThread robot;
  robot.opt.max_cycles = kPeriods;
  robot.opt.lockstep_timeout_s = 2.0;  // generous: a loaded CI machine must not fault this test
  Wrench sent{};  // the reading the robot put in the last period's WRENCH frame (state after kPeriods-1 steps)
  robot.hooks.on_cycle = [&](const Sim& s) {
    if (s.cycle() == kPeriods - 1) sent = s.wrench_sensor();
  };
  ASSERT_TRUE(robot.start(sc, spec));
  std::vector<double> target = sc.robot.q0;
  target[1] += 0.05;
  for (int k = 0; k < kPeriods; ++k) {
    ASSERT_TRUE(fw.wait_period(3000)) << "period " << k;
    ASSERT_EQ(fw.sync_cycle, static_cast<uint32_t>(k));
    fw.send_cmd(fw.sync_cycle, target);
  }
  robot.th.join();
  EXPECT_EQ(robot.result.cycles, kPeriods);
  EXPECT_EQ(robot.result.lockstep_timeouts, 0u);
  EXPECT_EQ(robot.bus.counters().cmd_ok, static_cast<uint64_t>(kPeriods));
  EXPECT_EQ(robot.bus.counters().frames_bad, 0u);
  EXPECT_EQ(fw.bad, 0u);
  EXPECT_EQ(fw.tx_fail, 0u);
  EXPECT_EQ(robot.sim.faults(), 0u);
  // 0.4 s at kp = 60/s: the 0.05 rad step has settled (e^-24); the bus carries q at 1e-5 rad resolution.
  EXPECT_NEAR(fw.js.q_rad[1], target[1], 2e-5);
  // The reading crosses the bus at the DBC's resolution (1e-3 N, 1e-4 N m; round to nearest: half of it).
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(fw.wr.force_sensor_N[i], sent[static_cast<size_t>(i)], 0.5e-3 + 1e-12);
    EXPECT_NEAR(fw.wr.torque_sensor_Nm[i], sent[static_cast<size_t>(3 + i)], 0.5e-4 + 1e-12);
  }
  EXPECT_TRUE(fw.wr.status & TAO_CAN_FT_VALID);
}

TEST(Bus, ADeadPeerFaultsTheRobotAndEndsTheRunInsteadOfHanging) {
  const std::string spec = bus_spec(2);
  Firmware fw;
  ASSERT_TRUE(fw.open(spec));
  RobotThread robot;
  robot.opt.lockstep_timeout_s = 0.05;
  robot.opt.max_lockstep_timeouts = 3;
  ASSERT_TRUE(robot.start(table(), spec));
  for (int k = 0; k < 20; ++k) {
    ASSERT_TRUE(fw.wait_period(3000));
    fw.send_cmd(fw.sync_cycle, table().robot.q0);
  }
  // The firmware dies; the robot waits 3 x 50 ms, faults and returns.
  robot.th.join();
  EXPECT_EQ(robot.result.exit, RunResult::kPeerDead);
  EXPECT_EQ(robot.result.cycles, 22);  // 20 answered + 2 that advanced on timeout before the third ended it
  EXPECT_TRUE(robot.sim.faults() & kFaultLockstepTimeout);
  // The fault went out on the bus: FAULT_ROBOT with code 3 (bit 2).
  for (int k = 0; k < 3 && fw.last_fault_code == 0; ++k) fw.wait_period(200);  // periods 20..22 are queued
  EXPECT_EQ(fw.last_fault_code, 3);
  EXPECT_TRUE(fw.last_fault_active & kFaultLockstepTimeout);
}

TEST(Bus, AnEmergencyStopFrameStopsTheArmAndIsReportedAsAFault) {
  const std::string spec = bus_spec(3);
  Firmware fw;
  ASSERT_TRUE(fw.open(spec));
  SceneSpec sc = table();
  RobotThread robot;
  robot.opt.max_cycles = 300;
  robot.opt.lockstep_timeout_s = 2.0;
  ASSERT_TRUE(robot.start(sc, spec));
  std::vector<double> target = sc.robot.q0;
  target[0] += 1.0;
  for (int k = 0; k < 300; ++k) {
    ASSERT_TRUE(fw.wait_period(3000));
    if (k == 100) fw.send_estop(true);
    fw.send_cmd(fw.sync_cycle, target);
  }
  robot.th.join();
  EXPECT_TRUE(robot.sim.faults() & kFaultEstop);
  EXPECT_EQ(fw.last_fault_code, 2);
  EXPECT_LT(std::fabs(fw.js.qd_rad_s[0]), 2e-3);  // braked (the bus resolution is 1e-3 rad/s)
  EXPECT_EQ(fw.js.status[0], TAO_CAN_JOINT_FAULT);
}

TEST(Bus, InRealTimeTheRobotKeepsItsOwnClock) {
  const std::string spec = bus_spec(4);
  Firmware fw;
  ASSERT_TRUE(fw.open(spec));
  RobotThread robot;
  robot.opt.lockstep = false;
  robot.opt.max_cycles = 200;
  ASSERT_TRUE(robot.start(table(), spec));
  std::atomic<bool> done{false};
  std::thread answer([&] {
    while (!done) {
      if (fw.wait_period(50)) fw.send_cmd(fw.sync_cycle, table().robot.q0);
    }
  });
  robot.th.join();
  done = true;
  answer.join();
  EXPECT_EQ(robot.result.cycles, 200);
  // Absolute deadlines: 200 periods can never take less than 200 ms of wall time.
  EXPECT_GE(robot.result.wall_s, 0.2 - 1e-3);
  // Not a timing assertion: the answers came back over the bus (applied, or stale when they missed their period,
  // e.g. in a sanitizer build where one physics step takes longer than the period).
  EXPECT_GT(robot.bus.counters().cmd_ok + robot.bus.counters().cmd_stale, 0u);
  EXPECT_FALSE(fw.sync_cycles.empty());
}

}  // namespace
}  // namespace tao::sim
