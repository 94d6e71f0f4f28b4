// The robot's behaviour on a command stream: determinism, hold then fault on lost commands, e-stop, latency.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "sim_test_util.hpp"
#include "tao/sim/sim.hpp"

namespace tao::sim {
namespace {

using test::load;

// A scripted command stream: a slow sine on every joint around q0, with every 37th command lost.
Command scripted(const SceneSpec& sc, int k, bool* present) {
  Command c = test::hold_at(sc.robot.q0);
  for (size_t i = 0; i < c.q_cmd.size(); ++i) c.q_cmd[i] += 0.1 * std::sin(2.0 * M_PI * 0.5 * k * 1e-3 + static_cast<double>(i));
  *present = k % 37 != 5;
  return c;
}

// Every double the robot puts on the bus or in the truth, per period, as raw bytes.
std::vector<uint8_t> run_log(const SceneSpec& sc, uint64_t seed, int periods) {
  Sim s;
  std::string err;
  EXPECT_TRUE(s.init(sc, seed, &err)) << err;
  std::vector<uint8_t> log;
  auto put = [&](double v) {
    uint8_t b[sizeof v];
    std::memcpy(b, &v, sizeof v);
    log.insert(log.end(), b, b + sizeof v);
  };
  for (int k = 0; k < periods; ++k) {
    bool present;
    const Command c = scripted(sc, k, &present);
    s.step(present ? &c : nullptr, false);
    for (int i = 0; i < s.num_joints(); ++i) {
      put(s.q(i));
      put(s.qd(i));
      put(s.tau(i));
    }
    for (double v : s.wrench_sensor()) put(v);
    for (const auto& o : s.objects()) put(o.force.z());
  }
  return log;
}

TEST(Robot, ACommandStreamReplayedTwiceGivesBitIdenticalStatesAndSensorFrames) {
  SceneSpec sc = load("compliant_surface.toml");  // contact, friction and the full sensor noise model
  sc.ft.noise_sigma = {0.02, 0.02, 0.03, 5e-4, 5e-4, 3e-4};
  sc.ft.drift_sigma = {0.002, 0.002, 0.003, 5e-5, 5e-5, 3e-5};
  const auto a = run_log(sc, 7, 1500);
  const auto b = run_log(sc, 7, 1500);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size()));
  // The comparison can fail: another seed changes the sensor noise, hence the log.
  const auto c = run_log(sc, 8, 1500);
  EXPECT_NE(0, std::memcmp(a.data(), c.data(), a.size()));
}

TEST(Robot, LostCommandsAreHeldThenFaultAfterTheConfiguredCount) {
  SceneSpec sc = load("table.toml");
  sc.cmd_timeout_cycles = 20;
  Sim s;
  std::string err;
  ASSERT_TRUE(s.init(sc, 1, &err)) << err;
  Command c = test::hold_at(sc.robot.q0);
  c.q_cmd[0] += 0.05;  // a target 0.05 rad away on joint 1
  for (int k = 0; k < 5; ++k) s.step(&c, false);
  // Commands stop: the drive keeps tracking the last one (hold) for 19 periods, no fault yet.
  for (int k = 1; k < sc.cmd_timeout_cycles; ++k) {
    s.step(nullptr, false);
    ASSERT_EQ(s.faults(), 0u) << "miss " << k;
    ASSERT_EQ(s.servo().q_sp()[0], c.q_cmd[0]);
  }
  (void)s.take_events();
  s.step(nullptr, false);  // the 20th miss
  EXPECT_EQ(s.faults(), static_cast<uint32_t>(kFaultCmdTimeout));
  EXPECT_EQ(s.joint_status(0), 3);
  const auto ev = s.take_events();
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].kind, Event::kFault);
  EXPECT_NE(ev[0].reason.find("CMD_TIMEOUT"), std::string::npos);
  // Faulted, the arm stays where the fault found it even though position commands come back: the drive
  // latched the position at the start of the faulting period (the joint still moves ~1 mrad in that period).
  const double q_fault = s.q(0);
  const double q_latched = s.servo().q_sp()[0];
  EXPECT_NEAR(q_latched, q_fault, 3e-3);
  for (int k = 0; k < 200; ++k) s.step(&c, false);
  EXPECT_NEAR(s.q(0), q_latched, 1e-4);
  EXPECT_NE(s.faults(), 0u);
  // The reset handshake: a HOLD command clears it, then position commands are followed again.
  Command hold = c;
  hold.mode = ServoMode::kHold;
  s.step(&hold, false);
  EXPECT_EQ(s.faults(), 0u);
  for (int k = 0; k < 500; ++k) s.step(&c, false);
  EXPECT_NEAR(s.q(0), c.q_cmd[0], 1e-4);
}

TEST(Robot, AnEmergencyStopBrakesTheMovingArm) {
  SceneSpec sc = load("table.toml");
  sc.objects.clear();
  Sim s;
  std::string err;
  ASSERT_TRUE(s.init(sc, 1, &err)) << err;
  Command c = test::hold_at(sc.robot.q0);
  c.q_cmd[0] += 1.0;  // far target: joint 1 runs at its velocity limit
  for (int k = 0; k < 100; ++k) s.step(&c, false);
  ASSERT_GT(std::fabs(s.qd(0)), 2.0);
  for (int k = 0; k < 50; ++k) s.step(&c, true);
  EXPECT_TRUE(s.faults() & kFaultEstop);
  double qd_max = 0;
  for (int i = 0; i < s.num_joints(); ++i) qd_max = std::max(qd_max, std::fabs(s.qd(i)));
  // Braking at the effort limit stops a 3 rad/s joint in well under 50 ms.
  EXPECT_LT(qd_max, 1e-3);
  // While the e-stop is active a HOLD does not clear it.
  Command hold = c;
  hold.mode = ServoMode::kHold;
  s.step(&hold, true);
  EXPECT_TRUE(s.faults() & kFaultEstop);
  s.step(&hold, false);
  EXPECT_EQ(s.faults(), 0u);
}

TEST(Robot, TheCommandReachesTheDriveAfterTheConfiguredLatency) {
  for (int latency : {0, 3}) {
    SceneSpec sc = load("table.toml");
    sc.servo.latency_cycles = latency;
    Sim s;
    std::string err;
    ASSERT_TRUE(s.init(sc, 1, &err)) << err;
    Command c = test::hold_at(sc.robot.q0);
    for (int k = 0; k < 10; ++k) s.step(&c, false);
    Command step = c;
    step.q_cmd[2] += 0.01;
    int seen = -1;
    for (int k = 0; k < 10 && seen < 0; ++k) {
      s.step(&step, false);
      if (s.servo().q_sp()[2] == step.q_cmd[2]) seen = k;
    }
    EXPECT_EQ(seen, latency);
  }
}

TEST(Robot, NonFiniteOrMisSizedCommandsAreRejectedAndCountedNeverApplied) {
  SceneSpec sc = load("table.toml");
  Sim s;
  std::string err;
  ASSERT_TRUE(s.init(sc, 1, &err)) << err;
  Command bad = test::hold_at(sc.robot.q0);
  bad.q_cmd[3] = std::nan("");
  Command short_cmd = bad;
  short_cmd.q_cmd.resize(3);
  for (int k = 0; k < 5; ++k) s.step(&bad, false);
  s.step(&short_cmd, false);
  EXPECT_EQ(s.commands_rejected_total(), 6u);
  EXPECT_EQ(s.missed_cycles(), 6);  // a rejected command counts as a missing one
  for (int i = 0; i < s.num_joints(); ++i) EXPECT_TRUE(std::isfinite(s.servo().q_sp()[static_cast<size_t>(i)]));
  // Out-of-limit values are clamped to the URDF limits, counted.
  Command far = bad;
  far.q_cmd = sc.robot.q0;
  far.q_cmd[3] = 10.0;
  s.step(&far, false);
  s.step(&far, false);
  EXPECT_EQ(s.commands_clamped_total(), 2u);
  EXPECT_LE(s.servo().q_sp()[3], s.model().joint_def(3).upper);
}

}  // namespace
}  // namespace tao::sim
