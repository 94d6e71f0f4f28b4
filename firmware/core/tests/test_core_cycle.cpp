// The whole cycle with the real kinematics: mode machine, closed-loop contact on a plane, recovery, every
// safety path, determinism. Parameters come from config/default.toml through the real loader.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "core_test_util.h"

namespace {

using namespace taotest;

constexpr double kDt = 0.001;

struct Harness {
  tao_core_params_t p;
  tao_core_t core;
  PlaneWorld world;
  tao_core_output_t out{};
  std::vector<tao_core_output_t> log;
  explicit Harness(const tao_core_params_t &params) : p(params), world(params) {
    char msg[256];
    EXPECT_EQ(tao_core_init(&core, &p, msg, sizeof(msg)), 0) << msg;
  }
  const tao_core_output_t &Step(const tao_core_chunk_t *chunk, uint32_t cmds,
                                const std::function<void(tao_core_input_t *)> &corrupt = nullptr) {
    tao_core_input_t in;
    world.Input(&in, chunk, cmds);
    if (corrupt) corrupt(&in);
    tao_core_step(&core, &in, &out);
    world.Apply(out);
    log.push_back(out);
    return out;
  }
  // Start-up: INIT -> HOLD, re-zero the sensor (the world's bias is unknown to the config), 0.3 s.
  void Boot() {
    Step(nullptr, 0);
    ASSERT_EQ(out.mode, TAO_MODE_HOLD);
    Step(nullptr, TAO_CMD_REZERO);
    for (int k = 0; k < 300; ++k) Step(nullptr, 0);
    ASSERT_EQ(out.tel.rezero_count, 1u);
  }
};

// Limits that must hold on every cycle, whatever the input: position, velocity, acceleration of q_cmd.
void ExpectCommandWithinLimits(const tao_core_params_t &p, const std::vector<tao_core_output_t> &log, size_t from) {
  for (size_t k = std::max<size_t>(from, 2); k < log.size(); ++k) {
    if (log[k - 2].mode == TAO_MODE_INIT) continue;
    for (int j = 0; j < kNJ; ++j) {
      const double v = (log[k].q_cmd[j] - log[k - 1].q_cmd[j]) / kDt;
      const double v_prev = (log[k - 1].q_cmd[j] - log[k - 2].q_cmd[j]) / kDt;
      ASSERT_TRUE(std::isfinite(log[k].q_cmd[j])) << k;
      ASSERT_GE(log[k].q_cmd[j], p.safety.q_min[j]) << k;
      ASSERT_LE(log[k].q_cmd[j], p.safety.q_max[j]) << k;
      ASSERT_LE(std::fabs(v), p.safety.qd_max[j] * (1 + 1e-9)) << k;
      // 1e-6 relative: velocities are re-derived from differences of ~1 rad positions (rounding ~1e-13/dt^2)
      ASSERT_LE(std::fabs(v - v_prev) / kDt, p.safety.qdd_max[j] * (1 + 1e-6) + 1e-6) << "cycle " << k << " joint " << j;
    }
  }
}

TEST(CoreCycle, StartsInInitThenHoldsTheMeasuredPose) {
  Harness h(DefaultParams(TAO_ARM_RIGHT));
  h.Step(nullptr, 0, [](tao_core_input_t *in) { in->feedback_fresh = 0; });
  EXPECT_EQ(h.out.mode, TAO_MODE_INIT);
  h.Step(nullptr, 0);
  EXPECT_EQ(h.out.mode, TAO_MODE_HOLD);
  for (int j = 0; j < kNJ; ++j) EXPECT_EQ(h.out.q_cmd[j], kHome[j]);
  h.Step(nullptr, TAO_CMD_ENABLE);  // enabled but no chunk: stays in HOLD
  EXPECT_EQ(h.out.mode, TAO_MODE_HOLD);
}

// The observation's tool pose is the core's (tel.T_tool): FK of the measured q, whatever the mode; zeros when q is
// not finite. (Composed from the sensor pose: the same bits as FK for the eraser, to 1e-15 for any tool.)
TEST(CoreCycle, TheOutputCarriesTheToolPoseAtTheMeasuredJoints) {
  Harness h(DefaultParams(TAO_ARM_RIGHT));
  tao_pose_t T{};
  auto measured = [&](double dq1) {
    return [&, dq1](tao_core_input_t *in) {
      in->joints.q[1] += dq1;
      ASSERT_EQ(tao_kin_fk(&h.world.chain, in->joints.q, TAO_FRAME_TOOL, &T), TAO_KIN_OK);
    };
  };
  auto expect_tool_pose = [&](const char *when) {
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(h.out.tel.T_tool.p[i], T.p[i], 1e-15) << when;
    for (int i = 0; i < 9; ++i) EXPECT_NEAR(h.out.tel.T_tool.R[i], T.R[i], 1e-15) << when;
  };
  h.Step(nullptr, 0, [&](tao_core_input_t *in) {
    measured(0.0)(in);
    in->feedback_fresh = 0;
  });
  ASSERT_EQ(h.out.mode, TAO_MODE_INIT);
  expect_tool_pose("INIT");
  h.Boot();
  h.Step(nullptr, 0, measured(0.2));  // the measured arm is elsewhere than the command (HOLD)
  ASSERT_EQ(h.out.mode, TAO_MODE_HOLD);
  expect_tool_pose("measured, not commanded");
  h.Step(nullptr, 0, [](tao_core_input_t *in) { in->joints.q[2] = NAN; });
  ASSERT_EQ(h.out.mode, TAO_MODE_FAULT);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(h.out.tel.T_tool.p[i], 0.0);
}

TEST(CoreCycle, FollowsTheChunkReferenceInFreeSpace) {
  Harness h(DefaultParams(TAO_ARM_RIGHT));
  h.Boot();
  double target[kNJ];
  for (int j = 0; j < kNJ; ++j) target[j] = kHome[j] + 0.05 * (j % 2 ? 1 : -1);
  const double no_force[6] = {0};
  for (int k = 0; k < 1500; ++k) {
    tao_core_chunk_t c = HoldChunk(k / 200 + 1, h.world.t_us, target, no_force, 0.0);
    h.Step(k % 200 == 0 ? &c : nullptr, TAO_CMD_ENABLE);
    ASSERT_EQ(h.out.mode, TAO_MODE_RUN) << k;
    ASSERT_EQ(h.out.gate, 0);
  }
  for (int j = 0; j < kNJ; ++j) {
    EXPECT_EQ(h.out.q_cmd[j], h.out.tel.q_pos[j]);  // no contact: q_cmd = q_pos (Algorithm 1)
    EXPECT_NEAR(h.out.q_cmd[j], target[j], 1e-9);
  }
  ExpectCommandWithinLimits(h.p, h.log, 0);
}

// Closed form of the contact equilibrium: the plane (k_env) is d0 below the start; F_d pushes down. At rest
// K e = F_ext - F_d with e = -(d0 + delta) and F_ext = k_env delta, so delta = (F_d - K d0)/(k_env + K).
TEST(CoreCycle, ContactOnAPlaneSettlesAtTheAdmittanceEquilibrium) {
  Harness h(DefaultParams(TAO_ARM_RIGHT));
  h.Boot();
  const double d0 = 0.01, F_d = 10.0;
  tao_pose_t T0;
  tao_kin_fk(&h.world.chain, kHome, h.p.ctrl_frame, &T0);
  h.world.plane_z = T0.p[2] - d0;
  const double wrench_d[6] = {0, 0, F_d, 0, 0, 0};
  for (int k = 0; k < 4000; ++k) {
    tao_core_chunk_t c = HoldChunk(k / 200 + 1, h.world.t_us, kHome, wrench_d, 1.0);
    h.Step(k % 200 == 0 ? &c : nullptr, TAO_CMD_ENABLE);
    ASSERT_EQ(h.out.mode, TAO_MODE_RUN) << k << " faults " << h.out.faults;
    ASSERT_EQ(h.out.gate, 1);
  }
  const double K = h.p.admittance.K[2], k_env = h.world.k_env;
  const double delta = (F_d - K * d0) / (k_env + K);
  // 1 %: the DLS damping and the IK drift correction leave a residual far below that at this pose
  EXPECT_NEAR(h.out.wrench_ext[2], k_env * delta, 0.01 * k_env * delta);
  EXPECT_NEAR(h.world.f_env[2], k_env * delta, 0.01 * k_env * delta);
  EXPECT_NEAR(h.world.p_tcp[2], h.world.plane_z - delta, 1e-4);  // [m]
  EXPECT_NEAR(h.world.p_tcp[0], T0.p[0], 1e-3);  // no lateral drift without lateral force [m]
  EXPECT_NEAR(h.world.p_tcp[1], T0.p[1], 1e-3);
  EXPECT_GT(h.out.tel.ik_sigma_min, 0.0);
  ExpectCommandWithinLimits(h.p, h.log, 0);

  // contact ends (p_c drops): the residual is blended away over blend_time, q_cmd continuous, then q_pos
  const size_t exit = h.log.size();
  const int blend = static_cast<int>(h.p.gate.blend_time / kDt);
  for (int k = 0; k < blend + 100; ++k) {
    tao_core_chunk_t c = HoldChunk(100 + k / 200, h.world.t_us, kHome, wrench_d, 0.0);
    h.Step(k % 200 == 0 ? &c : nullptr, TAO_CMD_ENABLE);
    if (k == 0) {
      EXPECT_EQ(h.out.gate, 0);
      EXPECT_EQ(h.out.blending, 1);
    }
  }
  EXPECT_EQ(h.out.blending, 0);
  for (int j = 0; j < kNJ; ++j) EXPECT_EQ(h.out.q_cmd[j], h.out.tel.q_pos[j]);
  ExpectCommandWithinLimits(h.p, h.log, exit - 2);
}

// FK(q_cmd) is computed once per command (the output's x_cmd, reused as FK(q_cmd_prev) by the next contact step):
// a twin core that recomputes it every cycle gives the same output bytes, through INIT -> HOLD -> RUN in contact
// on the first cycle, contact, exit and blend, a fault and its clearing, a HOLD and the restart.
TEST(CoreCycle, TheCommandPoseIsComputedOncePerCommandAndNeverStale) {
  Harness h(DefaultParams(TAO_ARM_RIGHT)), twin(DefaultParams(TAO_ARM_RIGHT));
  tao_pose_t T0;
  tao_kin_fk(&h.world.chain, kHome, h.p.ctrl_frame, &T0);
  h.world.plane_z = twin.world.plane_z = T0.p[2] - 0.002;
  const double wd[6] = {0, 0, 5.0, 0, 0, 0};
  int contact = 0, modes = 0;
  for (int k = 0; k < 2000; ++k) {
    const double pc = k < 800 ? 1.0 : 0.0;
    tao_core_chunk_t c = HoldChunk(k / 200 + 1, h.world.t_us, kHome, wd, pc);
    uint32_t cmds = k >= 1500 && k < 1600 ? 0u : static_cast<uint32_t>(TAO_CMD_ENABLE);  // a HOLD in between
    if (k == 1300) cmds |= TAO_CMD_CLEAR_FAULT;
    auto corrupt = [k](tao_core_input_t *in) {
      if (k == 1200) in->joints.q[3] = NAN;
    };
    twin.core.T_cmd_valid = 0;
    h.Step(k % 200 == 0 ? &c : nullptr, cmds, corrupt);
    twin.Step(k % 200 == 0 ? &c : nullptr, cmds, corrupt);
    ASSERT_EQ(std::memcmp(&h.out, &twin.out, sizeof h.out), 0) << "cycle " << k;
    if (k == 0) {
      ASSERT_EQ(h.out.gate, 1) << "contact from the first cycle";
    }
    contact += h.out.gate;
    modes |= 1 << h.out.mode;
  }
  EXPECT_GT(contact, 700);
  EXPECT_EQ(modes, (1 << TAO_MODE_RUN) | (1 << TAO_MODE_FAULT) | (1 << TAO_MODE_HOLD));
  EXPECT_EQ(h.out.mode, TAO_MODE_RUN);
}

TEST(CoreCycle, ReZeroIsRejectedInContact) {
  Harness h(DefaultParams(TAO_ARM_RIGHT));
  h.Boot();
  const double wrench_d[6] = {0, 0, 5.0, 0, 0, 0};
  tao_core_chunk_t c = HoldChunk(1, h.world.t_us, kHome, wrench_d, 0.9);
  h.Step(&c, TAO_CMD_ENABLE);
  h.Step(nullptr, TAO_CMD_ENABLE | TAO_CMD_REZERO);
  EXPECT_TRUE(h.out.faults & TAO_FAULT_REZERO_REJECTED);
  EXPECT_EQ(h.out.tel.rezero_active, 0);
  EXPECT_EQ(h.out.mode, TAO_MODE_RUN);
}

// A moving reference (joint 0 ramps at 0.4 rad/s), so the faults hit a moving command.
tao_core_chunk_t RampChunk(int64_t seq, int64_t t_obs_us, int64_t origin_us = 0) {
  tao_core_chunk_t c = HoldChunk(seq, t_obs_us, kHome, std::vector<double>(6, 0.0).data(), 0.0);
  for (int k = 0; k < c.num_frames; ++k)
    c.q_target[k][0] = kHome[0] + 0.4 * static_cast<double>(t_obs_us - origin_us + k * c.frame_period_us) * 1e-6;
  return c;
}

struct SafetyCase {
  const char *name;
  std::function<void(tao_core_input_t *)> corrupt;  // applied from the fault cycle on
  int expected_mode;
  uint32_t expected_fault;
  int cycles_to_enter;  // 0 = the very cycle the bad input arrives
  bool stop_chunks;
  uint32_t cmds;
};

class CoreSafety : public ::testing::TestWithParam<int> {};

std::vector<SafetyCase> Cases() {
  const double nan = std::nan("");
  return {
      {"nan_joint", [nan](tao_core_input_t *in) { in->joints.q[3] = nan; }, TAO_MODE_FAULT,
       TAO_FAULT_JOINT_NONFINITE, 0, false, TAO_CMD_ENABLE},
      {"inf_velocity", [](tao_core_input_t *in) { in->joints.qd[1] = INFINITY; }, TAO_MODE_FAULT,
       TAO_FAULT_JOINT_NONFINITE, 0, false, TAO_CMD_ENABLE},
      {"wrong_size", [](tao_core_input_t *in) { in->joints.num_joints = 6; }, TAO_MODE_FAULT, TAO_FAULT_JOINT_SIZE,
       0, false, TAO_CMD_ENABLE},
      {"joint_out_of_range", [](tao_core_input_t *in) { in->joints.q[1] = 2.5; }, TAO_MODE_FAULT,
       TAO_FAULT_JOINT_RANGE, 0, false, TAO_CMD_ENABLE},
      {"nan_wrench", [nan](tao_core_input_t *in) { in->wrench_raw[4] = nan; }, TAO_MODE_FAULT,
       TAO_FAULT_WRENCH_NONFINITE, 0, false, TAO_CMD_ENABLE},
      {"wrench_limit", [](tao_core_input_t *in) { in->wrench_raw[0] += 5000.0; }, TAO_MODE_FAULT,
       TAO_FAULT_WRENCH_LIMIT, 0, false, TAO_CMD_ENABLE},
      {"time_backwards", [](tao_core_input_t *in) { in->t_us -= 5000; }, TAO_MODE_FAULT, TAO_FAULT_TIME, 0, false,
       TAO_CMD_ENABLE},
      {"feedback_lost", [](tao_core_input_t *in) { in->feedback_fresh = 0; }, TAO_MODE_FAULT,
       TAO_FAULT_FEEDBACK_LOST, 20, false, TAO_CMD_ENABLE},
      {"chunk_stale", nullptr, TAO_MODE_HOLD, TAO_FAULT_CHUNK_STALE, -1, true, TAO_CMD_ENABLE},
      {"disabled", nullptr, TAO_MODE_HOLD, 0, 0, false, 0},
  };
}

TEST_P(CoreSafety, EachSafetyPathEntersItsModeWithinOneCycleAndQcmdStaysWithinLimits) {
  const SafetyCase sc = Cases()[static_cast<size_t>(GetParam())];
  Harness h(DefaultParams(TAO_ARM_RIGHT));
  h.Boot();
  int seq = 1;
  // run 0.6 s on a moving reference (chunks every 200 ms)
  for (int k = 0; k < 600; ++k) {
    tao_core_chunk_t c = RampChunk(seq, h.world.t_us);
    if (k % 200 == 0) ++seq;
    h.Step(k % 200 == 0 ? &c : nullptr, TAO_CMD_ENABLE);
  }
  ASSERT_EQ(h.out.mode, TAO_MODE_RUN);
  const size_t fault_at = h.log.size();
  int entered = -1;
  const int64_t last_chunk_us = h.world.t_us - 200 * kDtUs;  // last chunk was 200 cycles ago
  int stale_cycle = static_cast<int>((h.p.safety.chunk_stale_s * 1e6 - 200 * kDtUs) / kDtUs);
  (void)last_chunk_us;
  const int expect_at = sc.cycles_to_enter >= 0 ? sc.cycles_to_enter : stale_cycle;
  for (int k = 0; k < 800; ++k) {
    tao_core_chunk_t c = RampChunk(seq, h.world.t_us);
    const bool send = !sc.stop_chunks && (k + 600) % 200 == 0;
    if (send) ++seq;
    h.Step(send ? &c : nullptr, sc.cmds, sc.corrupt);
    if (entered < 0 && h.out.mode == sc.expected_mode) {
      entered = k;
      if (sc.expected_fault) {
        EXPECT_TRUE(h.out.faults & sc.expected_fault) << sc.name;
      }
    }
  }
  EXPECT_GE(entered, 0) << sc.name;
  EXPECT_LE(std::abs(entered - expect_at), 1) << sc.name << " entered at " << entered << " expected " << expect_at;
  EXPECT_EQ(h.out.mode, sc.expected_mode) << sc.name;
  if (sc.expected_fault) {
    EXPECT_GT(h.out.fault_count[__builtin_ctz(sc.expected_fault)], 0u);
  }
  // the command decelerated and holds: never a jump, never beyond limits, at standstill in the end
  ExpectCommandWithinLimits(h.p, h.log, fault_at - 2);
  for (int j = 0; j < kNJ; ++j) EXPECT_EQ(h.out.qd_cmd[j], 0.0) << sc.name;
}

INSTANTIATE_TEST_SUITE_P(Paths, CoreSafety, ::testing::Range(0, 10),
                         [](const ::testing::TestParamInfo<int> &i) { return std::string(Cases()[static_cast<size_t>(i.param)].name); });

TEST(CoreCycle, InvalidChunksAreRejectedCountedAndNeverReachQcmd) {
  Harness h(DefaultParams(TAO_ARM_RIGHT));
  h.Boot();
  tao_core_chunk_t c = RampChunk(1, h.world.t_us);
  h.Step(&c, TAO_CMD_ENABLE);
  for (int k = 0; k < 100; ++k) h.Step(nullptr, TAO_CMD_ENABLE);
  tao_core_chunk_t bad = RampChunk(2, h.world.t_us);
  bad.q_target[5][2] = std::nan("");
  h.Step(&bad, TAO_CMD_ENABLE);
  EXPECT_TRUE(h.out.faults & TAO_FAULT_CHUNK_INVALID);
  EXPECT_EQ(h.out.mode, TAO_MODE_RUN);
  EXPECT_EQ(h.out.tel.chunk_seq, 1);
  tao_core_chunk_t heavy = RampChunk(3, h.world.t_us);
  heavy.wrench_d[0][2] = 1000.0;  // above force_max
  h.Step(&heavy, TAO_CMD_ENABLE);
  EXPECT_TRUE(h.out.faults & TAO_FAULT_CHUNK_INVALID);
  tao_core_chunk_t old = RampChunk(1, h.world.t_us);  // seq not increasing
  h.Step(&old, TAO_CMD_ENABLE);
  EXPECT_TRUE(h.out.faults & TAO_FAULT_CHUNK_ORDER);
  EXPECT_EQ(h.out.fault_count[__builtin_ctz(TAO_FAULT_CHUNK_INVALID)], 2u);
  EXPECT_EQ(h.out.mode, TAO_MODE_RUN);
  ExpectCommandWithinLimits(h.p, h.log, 0);
}

// The chunk's gripper column beside the joints (tao/gripper.h) on the left arm (config: the gripper, 0.10 m,
// 2 x 0.1 m/s): no command before a measured opening, then a rate-limited ramp to the column in RUN, a column
// wider than the gripper refused, the last command held when the chunks stop (the watchdog's RUN -> HOLD).
TEST(CoreCycle, TheGripperColumnIsRateLimitedInRunAndHeldOutOfIt) {
  Harness h(DefaultParams(TAO_ARM_LEFT));
  ASSERT_NEAR(h.core.chain.gripper.opening_max, 0.10, 1e-12);
  ASSERT_NEAR(h.core.chain.gripper.rate_max, 0.2, 1e-12);
  h.Boot();
  EXPECT_EQ(h.out.gripper_mode, TAO_GRIPPER_NONE);
  auto fingers = [](double opening) {
    return [opening](tao_core_input_t *in) {
      in->gripper_opening = opening;
      in->gripper_fresh = 1;
    };
  };
  h.Step(nullptr, 0, fingers(0.02));
  EXPECT_EQ(h.out.gripper_mode, TAO_GRIPPER_HOLD);
  EXPECT_EQ(h.out.gripper_cmd, 0.02);
  const double no_force[6] = {0};
  tao_core_chunk_t c = HoldChunk(1, h.world.t_us, kHome, no_force, 0.0);
  for (int k = 0; k < c.num_frames; ++k) c.gripper[k] = 0.08;
  h.Step(&c, TAO_CMD_ENABLE, fingers(0.02));
  ASSERT_EQ(h.out.mode, TAO_MODE_RUN);
  EXPECT_EQ(h.out.gripper_mode, TAO_GRIPPER_FOLLOW);
  double prev = h.out.gripper_cmd;
  for (int k = 0; k < 400; ++k) {
    h.Step(nullptr, TAO_CMD_ENABLE);
    EXPECT_LE(h.out.gripper_cmd - prev, 0.2 * kDt + 1e-15) << k;
    prev = h.out.gripper_cmd;
  }
  EXPECT_EQ(h.out.gripper_cmd, 0.08);  // 60 mm at 0.2 m/s: 300 cycles
  tao_core_chunk_t wide = HoldChunk(2, h.world.t_us, kHome, no_force, 0.0);
  for (int k = 0; k < wide.num_frames; ++k) wide.gripper[k] = 0.12;  // the form allows it, this gripper not
  h.Step(&wide, TAO_CMD_ENABLE);
  EXPECT_TRUE(h.out.faults & TAO_FAULT_CHUNK_INVALID);
  EXPECT_EQ(h.out.tel.chunk_seq, 1);
  int k = 0;
  while (h.out.mode == TAO_MODE_RUN && k++ < 5000) h.Step(nullptr, TAO_CMD_ENABLE);
  ASSERT_EQ(h.out.mode, TAO_MODE_HOLD) << "the stale-chunk watchdog";
  for (int i = 0; i < 100; ++i) {
    h.Step(nullptr, TAO_CMD_ENABLE);
    EXPECT_EQ(h.out.gripper_mode, TAO_GRIPPER_HOLD);
    EXPECT_EQ(h.out.gripper_cmd, 0.08);
  }
}

// Random chunks (sizes, times, seq, values, NaN/Inf, huge numbers) every cycle: whatever is accepted or rejected,
// q_cmd never leaves the limits and the core never crashes (ASan/UBSan build).
TEST(CoreCycle, RandomGarbageChunksNeverBreakTheLimits) {
  Harness h(DefaultParams(TAO_ARM_RIGHT));
  h.Boot();
  std::mt19937_64 rng(0xC0FFEE);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double specials[] = {std::nan(""), INFINITY, -INFINITY, 1e300, -1e300, 0.0, 3.2, -3.2};
  int accepted = 0;
  for (int k = 0; k < 3000; ++k) {
    // mostly plausible order and latency, sometimes not
    const int64_t seq = k + (rng() % 10 == 0 ? -static_cast<int64_t>(rng() % 100) : 0);
    const int64_t lat = rng() % 10 == 0 ? static_cast<int64_t>(rng() % 3000000) - 1000000 : 50000;
    tao_core_chunk_t c = RampChunk(seq, h.world.t_us - lat);
    c.num_frames = static_cast<int32_t>(rng() % 70) - 2;
    if (rng() % 8 == 0) c.num_joints = static_cast<int32_t>(rng() % 9);
    if (rng() % 8 == 0) c.frame_period_us = static_cast<int32_t>(rng() % 2000000) - 1000;
    c.p_contact = rng() % 10 == 0 ? specials[rng() % 8] : 0.5 + 0.6 * u(rng);
    for (int i = 0; i < TAO_CHUNK_MAX_FRAMES; ++i) {
      for (int j = 0; j < kNJ; ++j) c.q_target[i][j] = kHome[j] + 0.1 * u(rng);
      for (int a = 0; a < 6; ++a) c.wrench_d[i][a] = (a < 3 ? 20.0 : 2.0) * u(rng);  // [N], [Nm]: within the limits
    }
    if (rng() % 4 == 0) c.q_target[rng() % TAO_CHUNK_MAX_FRAMES][rng() % kNJ] = specials[rng() % 8];
    if (rng() % 4 == 0) c.wrench_d[rng() % TAO_CHUNK_MAX_FRAMES][rng() % 6] = specials[rng() % 8];
    h.Step(rng() % 3 == 0 ? &c : nullptr, TAO_CMD_ENABLE);
    accepted += h.out.tel.chunk_result == TAO_REFPROC_ACCEPTED;
  }
  EXPECT_GT(accepted, 10);  // both paths ran
  EXPECT_GT(h.out.fault_count[__builtin_ctz(TAO_FAULT_CHUNK_INVALID)], 100u);
  ExpectCommandWithinLimits(h.p, h.log, 0);
}

TEST(CoreCycle, ClearFaultOnlyWhenTheCauseIsGoneAndThenToHold) {
  Harness h(DefaultParams(TAO_ARM_RIGHT));
  h.Boot();
  auto nan_q = [](tao_core_input_t *in) { in->joints.q[0] = std::nan(""); };
  h.Step(nullptr, 0, nan_q);
  EXPECT_EQ(h.out.mode, TAO_MODE_FAULT);
  EXPECT_TRUE(h.out.faults_latched & TAO_FAULT_JOINT_NONFINITE);
  h.Step(nullptr, TAO_CMD_CLEAR_FAULT, nan_q);
  EXPECT_EQ(h.out.mode, TAO_MODE_FAULT);
  h.Step(nullptr, 0);
  EXPECT_EQ(h.out.mode, TAO_MODE_FAULT);  // good input alone does not clear
  h.Step(nullptr, TAO_CMD_CLEAR_FAULT | TAO_CMD_ENABLE);
  EXPECT_EQ(h.out.mode, TAO_MODE_HOLD);
  EXPECT_EQ(h.out.faults_latched, 0u);
}

TEST(CoreCycle, InvalidParametersAreNamedWithTheirRange) {
  tao_core_params_t p = DefaultParams(TAO_ARM_RIGHT);
  p.gate.eta = 1.5;
  tao_core_t core;
  char msg[256];
  EXPECT_EQ(tao_core_init(&core, &p, msg, sizeof(msg)), -1);
  EXPECT_NE(std::string(msg).find("gate.eta = 1.5: allowed (0, 1]"), std::string::npos) << msg;
  p = DefaultParams(TAO_ARM_RIGHT);
  p.safety.q_max[3] = 2.0;  // beyond the URDF's 1.48
  EXPECT_EQ(tao_core_init(&core, &p, msg, sizeof(msg)), -1);
  EXPECT_NE(std::string(msg).find("safety.q_max[3]"), std::string::npos) << msg;
}

// One scripted episode (free space, contact, exit, a bad chunk) for one arm; returns the output hash.
uint64_t Episode(tao_core_t *core, PlaneWorld *w, int cycles) {
  uint64_t hsh = Fnv1a(nullptr, 0);
  for (int k = 0; k < cycles; ++k) {
    const double pc = (k / 700) % 2 ? 1.0 : 0.0;
    const double wd[6] = {0, 0, 8.0, 0, 0, 0};
    tao_core_chunk_t c = HoldChunk(k / 200 + 1, w->t_us, kHome, wd, pc);
    tao_core_input_t in;
    w->Input(&in, k % 200 == 0 && k > 0 ? &c : nullptr, TAO_CMD_ENABLE | (k == 50 ? static_cast<uint32_t>(TAO_CMD_REZERO) : 0u));
    tao_core_output_t out;
    tao_core_step(core, &in, &out);
    w->Apply(out);
    hsh = Fnv1a(&out, sizeof(out), hsh);
  }
  return hsh;
}

// An epoch-based firmware clock (utime ~1.7e15 us) gives the very same commands as a clock from zero: the
// reference works in seconds since the first cycle.
TEST(CoreCycle, TheClockOriginDoesNotChangeTheCommands) {
  std::vector<std::vector<double>> q_cmd[2];
  for (int run = 0; run < 2; ++run) {
    const tao_core_params_t p = DefaultParams(TAO_ARM_RIGHT);
    tao_core_t core;
    char msg[256];
    ASSERT_EQ(tao_core_init(&core, &p, msg, sizeof(msg)), 0);
    PlaneWorld w(p);
    const int64_t origin = run == 0 ? 0 : 1765432101234567;
    w.t_us = origin;
    for (int k = 0; k < 1500; ++k) {
      tao_core_chunk_t c = RampChunk(k / 200 + 1, w.t_us - 100000, origin);
      tao_core_input_t in;
      w.Input(&in, k % 200 == 0 ? &c : nullptr, TAO_CMD_ENABLE);
      tao_core_output_t out;
      tao_core_step(&core, &in, &out);
      w.Apply(out);
      q_cmd[run].emplace_back(out.q_cmd, out.q_cmd + kNJ);
    }
  }
  EXPECT_NE(q_cmd[0].back()[0], q_cmd[0].front()[0]);  // it moved
  EXPECT_EQ(q_cmd[0], q_cmd[1]);
}

TEST(CoreCycle, SameInputsGiveTheSameOutputHashAndArmsDoNotInterfere) {
  const tao_config_t cfg = DefaultConfig();
  uint64_t single[2];
  for (int arm = 0; arm < 2; ++arm) {
    tao_core_t core;
    char msg[256];
    ASSERT_EQ(tao_core_init(&core, &cfg.arm[arm], msg, sizeof(msg)), 0) << msg;
    PlaneWorld w(cfg.arm[arm]);
    tao_pose_t T0;
    tao_kin_fk(&w.chain, kHome, cfg.arm[arm].ctrl_frame, &T0);
    w.plane_z = T0.p[2] - 0.005;
    single[arm] = Episode(&core, &w, 3000);
  }
  EXPECT_NE(single[0], single[1]);  // different arms, different numbers: the hash is not trivially constant
  // again, with both cores alive at once and stepped interleaved
  tao_core_t cores[2];
  PlaneWorld *worlds[2] = {new PlaneWorld(cfg.arm[0]), new PlaneWorld(cfg.arm[1])};
  uint64_t hsh[2];
  for (int arm = 0; arm < 2; ++arm) {
    char msg[256];
    ASSERT_EQ(tao_core_init(&cores[arm], &cfg.arm[arm], msg, sizeof(msg)), 0);
    tao_pose_t T0;
    tao_kin_fk(&worlds[arm]->chain, kHome, cfg.arm[arm].ctrl_frame, &T0);
    worlds[arm]->plane_z = T0.p[2] - 0.005;
    hsh[arm] = Fnv1a(nullptr, 0);
  }
  for (int k = 0; k < 3000; ++k)
    for (int arm = 0; arm < 2; ++arm) {
      // Episode() one cycle at a time: same script
      const double pc = (k / 700) % 2 ? 1.0 : 0.0;
      const double wd[6] = {0, 0, 8.0, 0, 0, 0};
      tao_core_chunk_t c = HoldChunk(k / 200 + 1, worlds[arm]->t_us, kHome, wd, pc);
      tao_core_input_t in;
      worlds[arm]->Input(&in, k % 200 == 0 && k > 0 ? &c : nullptr,
                         TAO_CMD_ENABLE | (k == 50 ? static_cast<uint32_t>(TAO_CMD_REZERO) : 0u));
      tao_core_output_t out;
      tao_core_step(&cores[arm], &in, &out);
      worlds[arm]->Apply(out);
      hsh[arm] = Fnv1a(&out, sizeof(out), hsh[arm]);
    }
  EXPECT_EQ(hsh[0], single[0]);
  EXPECT_EQ(hsh[1], single[1]);
  delete worlds[0];
  delete worlds[1];
}

}  // namespace
