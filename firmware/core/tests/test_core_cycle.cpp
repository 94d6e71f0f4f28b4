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
#include "recovery_metrics.h"

namespace {

using namespace taotest;

constexpr double kDt = 0.001;

struct Harness {
  tao_core_params_t p;
  tao_core_t core;
  PlaneWorld world;
  tao_core_output_t out{};
  std::vector<tao_core_output_t> log;
  bool frozen = false;  // the robot has stopped the arm: the world no longer follows the command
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
    double q_held[kNJ];
    std::memcpy(q_held, world.q, sizeof q_held);
    world.Apply(out);
    if (frozen) std::memcpy(world.q, q_held, sizeof q_held);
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
      {"joint_too_fast", [](tao_core_input_t *in) { in->joints.qd[4] = 7.9; }, TAO_MODE_FAULT, TAO_FAULT_JOINT_RANGE,
       0, false, TAO_CMD_ENABLE},
      {"robot_ft_fault", [](tao_core_input_t *in) { in->robot = TAO_ROBOT_FT_FAULT; }, TAO_MODE_FAULT,
       TAO_FAULT_FT_SENSOR, 0, false, TAO_CMD_ENABLE},
      {"robot_link_lost", [](tao_core_input_t *in) { in->robot = TAO_ROBOT_LINK_LOST; }, TAO_MODE_FAULT,
       TAO_FAULT_ROBOT_LINK, 0, false, TAO_CMD_ENABLE},
      {"robot_disabled", [](tao_core_input_t *in) { in->robot = TAO_ROBOT_DISABLED; }, TAO_MODE_HOLD, 0, 0, false,
       TAO_CMD_ENABLE},
  };
}

// A fault bit's counter, wherever the output keeps it (fault_count, or fault_count_ext for the robot's).
uint32_t FaultCount(const tao_core_output_t &out, uint32_t bit) {
  const int i = __builtin_ctz(bit);
  return i < TAO_FAULT_COUNT_CORE ? out.fault_count[i] : out.fault_count_ext[i - TAO_FAULT_COUNT_CORE];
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
    EXPECT_GT(FaultCount(h.out, sc.expected_fault), 0u);
  }
  // the command decelerated and holds: never a jump, never beyond limits, at standstill in the end
  ExpectCommandWithinLimits(h.p, h.log, fault_at - 2);
  for (int j = 0; j < kNJ; ++j) EXPECT_EQ(h.out.qd_cmd[j], 0.0) << sc.name;
}

INSTANTIATE_TEST_SUITE_P(Paths, CoreSafety, ::testing::Range(0, static_cast<int>(Cases().size())),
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

// The robot stops the arm itself (e-stop, servo fault: tao_robot_t): FAULT on the very cycle, q_cmd follows the
// frozen arm exactly (never more than 0 rad away: it is the measured q, at rest) through the stop and after the
// release, and an operator's CLEAR_FAULT resumes from there with every limit kept: no jump on release.
class CoreRobotStop : public ::testing::TestWithParam<uint32_t> {};

TEST_P(CoreRobotStop, TheCommandFollowsTheFrozenArmAndResumesWithoutAJump) {
  const uint32_t robot = GetParam();
  Harness h(DefaultParams(TAO_ARM_RIGHT));
  h.Boot();
  int seq = 1;
  auto run = [&](int cycles, uint32_t cmds, const std::function<void(tao_core_input_t *)> &corrupt) {
    for (int k = 0; k < cycles; ++k) {
      tao_core_chunk_t c = RampChunk(seq, h.world.t_us);
      const bool send = k % 200 == 0;
      if (send) ++seq;
      h.Step(send ? &c : nullptr, cmds, corrupt);
    }
  };
  run(600, TAO_CMD_ENABLE, nullptr);
  ASSERT_EQ(h.out.mode, TAO_MODE_RUN);
  // The arm is moving when the robot stops it where it is; the world keeps it there from now on.
  double qd_before = 0.0;
  for (int j = 0; j < kNJ; ++j) qd_before = std::max(qd_before, std::fabs(h.out.qd_cmd[j]));
  ASSERT_GT(qd_before, 0.05);
  h.frozen = true;
  double q_frozen[kNJ];
  std::memcpy(q_frozen, h.world.q, sizeof q_frozen);
  auto report = [robot](tao_core_input_t *in) { in->robot = robot; };
  h.Step(nullptr, TAO_CMD_ENABLE, report);
  EXPECT_EQ(h.out.mode, TAO_MODE_FAULT);
  const uint32_t fault = robot == TAO_ROBOT_ESTOP ? TAO_FAULT_ROBOT_ESTOP : TAO_FAULT_ROBOT_FAULT;
  EXPECT_TRUE(h.out.faults & fault);
  EXPECT_EQ(h.out.robot, robot);
  run(200, TAO_CMD_ENABLE | TAO_CMD_CLEAR_FAULT, report);  // a clear while the robot still reports it: refused
  EXPECT_EQ(h.out.mode, TAO_MODE_FAULT);
  EXPECT_EQ(FaultCount(h.out, fault), 201u);
  run(100, TAO_CMD_ENABLE, nullptr);  // released: still FAULT until the operator clears
  EXPECT_EQ(h.out.mode, TAO_MODE_FAULT);
  const size_t stop_at = h.log.size() - 301;
  for (size_t k = stop_at; k < h.log.size(); ++k) {
    ASSERT_EQ(h.log[k].robot_stopped, 1) << k;
    for (int j = 0; j < kNJ; ++j) {
      ASSERT_EQ(h.log[k].q_cmd[j], q_frozen[j]) << "cycle " << k << " joint " << j;
      ASSERT_EQ(h.log[k].qd_cmd[j], 0.0);
    }
  }
  // The operator clears; the arm runs on from where it stands (the world follows the command again).
  h.frozen = false;
  const size_t resume_at = h.log.size();
  h.Step(nullptr, TAO_CMD_ENABLE | TAO_CMD_CLEAR_FAULT);
  EXPECT_EQ(h.out.mode, TAO_MODE_HOLD);  // a reset never restarts motion (safety.h: await_enable_edge)
  EXPECT_EQ(h.out.faults_latched, 0u);
  run(1, 0, nullptr);  // the operator gives ENABLE anew
  run(600, TAO_CMD_ENABLE, nullptr);
  EXPECT_EQ(h.out.mode, TAO_MODE_RUN);
  // from the frozen pose at rest, every step within the limiter's bounds: no jump
  ExpectCommandWithinLimits(h.p, h.log, resume_at);
}

INSTANTIATE_TEST_SUITE_P(Reports, CoreRobotStop, ::testing::Values(TAO_ROBOT_ESTOP, TAO_ROBOT_FAULT),
                         [](const ::testing::TestParamInfo<uint32_t> &i) {
                           return std::string(i.param == TAO_ROBOT_ESTOP ? "estop" : "servo_fault");
                         });

// A short real-time silence (no new SYNC for a few cycles, below the watchdog): the robot drops the commands of
// those cycles (they carry a stale cycle) and keeps applying the last one it took. The core holds the command
// then (TAO_ROBOT_SYNC_GAP), so the first command the robot takes after the silence is at most one limiter step
// from the one it applied before it, instead of the steps the command made meanwhile (issue 13: 5.5x the bound
// after 10 ms). No fault; RUN goes on.
TEST(CoreCycle, ACycleTheRobotCannotTakeHoldsTheCommandSoTheAppliedSetpointNeverJumps) {
  Harness h(DefaultParams(TAO_ARM_RIGHT));
  h.Boot();
  double target[kNJ];
  for (int j = 0; j < kNJ; ++j) target[j] = kHome[j] + 0.6 * (j % 2 ? 1 : -1);  // a transition at the limits
  const double no_force[6] = {0};
  const int gap_from = 300, gap_len = 8;  // mid-transition: the reference at ~2 rad/s
  double applied[kNJ];  // what the robot applies: the command of the last cycle it took
  const size_t off = h.log.size();  // the log's index of k = 0
  for (int k = 0; k < 1200; ++k) {
    tao_core_chunk_t c = HoldChunk(k / 200 + 1, h.world.t_us, target, no_force, 0.0);
    const bool gap = k >= gap_from && k < gap_from + gap_len;
    h.Step(k % 200 == 0 ? &c : nullptr, TAO_CMD_ENABLE,
           [gap](tao_core_input_t *in) { in->robot = gap ? (uint32_t)TAO_ROBOT_SYNC_GAP : 0u; });
    ASSERT_EQ(h.out.mode, TAO_MODE_RUN) << k;
    ASSERT_EQ(h.out.faults, 0u) << k;
    if (gap) {
      for (int j = 0; j < kNJ; ++j) {
        ASSERT_EQ(h.out.q_cmd[j], applied[j]) << "cycle " << k << " joint " << j << ": held";
        ASSERT_EQ(h.out.qd_cmd[j], 0.0);
      }
      continue;
    }
    if (k > 0) {
      for (int j = 0; j < kNJ; ++j) {
        ASSERT_LE(std::fabs(h.out.q_cmd[j] - applied[j]), h.p.safety.qd_max[j] * kDt * (1 + 1e-9))
            << "cycle " << k << " joint " << j << ": the step the robot applies";
      }
    }
    std::memcpy(applied, h.out.q_cmd, sizeof applied);
  }
  // The silence fell while the arm moved fast: without the hold the robot's step would have been gap_len + 1
  // limiter steps (the reference moved on by about that much).
  const auto &before = h.log[off + gap_from - 1], &after = h.log[off + gap_from + gap_len];
  EXPECT_GT(std::fabs(after.tel.q_pos[0] - before.tel.q_pos[0]), 0.5 * gap_len * h.p.safety.qd_max[0] * kDt);
  // and from the cycle after the silence on, the command is inside the limiter's bounds again (it starts at rest)
  ExpectCommandWithinLimits(h.p, h.log, off + gap_from + gap_len - 1);
}

// The robot's report gates the start: INIT is not left while it reports a stop or a fault (INIT sends DISABLED,
// which is how a robot resets), and an unknown report bit is a fault, never ignored.
TEST(CoreCycle, TheRobotsReportGatesTheStartAndUnknownBitsAreFaults) {
  Harness h(DefaultParams(TAO_ARM_RIGHT));
  for (uint32_t r : {(uint32_t)TAO_ROBOT_ESTOP, (uint32_t)TAO_ROBOT_FAULT, (uint32_t)TAO_ROBOT_FT_FAULT,
                     (uint32_t)TAO_ROBOT_LINK_LOST}) {
    h.Step(nullptr, 0, [r](tao_core_input_t *in) { in->robot = r; });
    EXPECT_EQ(h.out.mode, TAO_MODE_INIT) << r;
  }
  h.Step(nullptr, 0, [](tao_core_input_t *in) { in->robot = TAO_ROBOT_DISABLED; });  // INIT itself disables
  EXPECT_EQ(h.out.mode, TAO_MODE_HOLD);
  h.Step(nullptr, 0, [](tao_core_input_t *in) { in->robot = 1u << 9; });
  EXPECT_EQ(h.out.mode, TAO_MODE_FAULT);
  EXPECT_TRUE(h.out.faults & TAO_FAULT_ROBOT_FAULT);
  char buf[128];
  EXPECT_STREQ(tao_fault_string(h.out.faults_latched, buf, sizeof buf), "ROBOT_FAULT");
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

// ---------- online gain changes (tao/gains.h) ----------

// A change to the default gains of the right arm, on the z axis (the plane's normal).
tao_core_gains_t GainsZ(const tao_core_params_t &p, int64_t seq, double M, double D, double K, double ramp_s) {
  tao_core_gains_t g{};
  g.seq = seq;
  tao_gains_of(&p.admittance, &p.gate, &g.set);
  g.set.M[2] = M;
  g.set.D[2] = D;
  g.set.K[2] = K;
  g.ramp_time = ramp_s;
  return g;
}

// In contact on the plane, settled; at cycle 2000 of the contact the z gains change (M 2 -> 1 kg, D 150 -> 400
// N s/m, K 100 -> 300 N/m) with a ramp of ramp_s. Returns the log of the contact.
std::vector<tao_core_output_t> PressAndChangeGains(double ramp_s, double d0, double F_d, Harness **keep = nullptr) {
  auto *h = new Harness(DefaultParams(TAO_ARM_RIGHT));
  h->Boot();
  tao_pose_t T0;
  tao_kin_fk(&h->world.chain, kHome, h->p.ctrl_frame, &T0);
  h->world.plane_z = T0.p[2] - d0;
  const double wrench_d[6] = {0, 0, F_d, 0, 0, 0};
  const size_t start = h->log.size();
  const tao_core_gains_t g = GainsZ(h->p, 1, 1.0, 400.0, 300.0, ramp_s);
  for (int k = 0; k < 4000; ++k) {
    tao_core_chunk_t c = HoldChunk(k / 200 + 1, h->world.t_us, kHome, wrench_d, 1.0);
    tao_core_input_t in;
    h->world.Input(&in, k % 200 == 0 ? &c : nullptr, TAO_CMD_ENABLE);
    if (k == 2000) in.gains = &g;
    tao_core_step(&h->core, &in, &h->out);
    h->world.Apply(h->out);
    h->log.push_back(h->out);
  }
  std::vector<tao_core_output_t> out(h->log.begin() + static_cast<long>(start), h->log.end());
  if (keep)
    *keep = h;
  else
    delete h;
  return out;
}

double MaxAbsDiff(const std::vector<tao_core_output_t> &log, size_t a, size_t b,
                  const std::function<double(const tao_core_output_t &)> &f) {
  double m = 0.0;
  for (size_t k = a + 1; k < b; ++k) m = std::fmax(m, std::fabs(f(log[k]) - f(log[k - 1])));
  return m;
}

// The change mid-contact: accepted, ramped over T = 0.3 s, the command within the limiter's bounds without it
// having to act, the new equilibrium of the closed form reached, and the admittance state continuous. How
// continuous: the contact loop (k_env + K ~ 5 kN/m on 1-2 kg: ~50 rad/s) is fast against the ramp, so the
// offset follows its equilibrium e = -(d0 + delta(K)) quasi-statically, along the smoothstep; its rate then
// changes per cycle by at most the smoothstep's peak acceleration 5.774 |de| / T^2 times dt (x 1.5 for the
// loop's lag). Applied at once (ramp = one period) the same change jerks that rate by dt (K' - K) |e| / M'.
TEST(CoreCycle, AGainChangeMidContactIsRampedAndKeepsTheAdmittanceStateContinuous) {
  const double d0 = 0.01, F_d = 10.0;
  Harness *h = nullptr;
  const std::vector<tao_core_output_t> log = PressAndChangeGains(0.3, d0, F_d, &h);
  const size_t k0 = 2000;
  ASSERT_EQ(log[k0].tel.gains_result, TAO_GAINS_ACCEPTED);
  EXPECT_EQ(log[k0].tel.gains_seq, 1);
  EXPECT_EQ(log[k0 - 1].tel.gains_result, -1);
  EXPECT_FALSE(log[k0].faults & TAO_FAULT_GAINS_REJECTED);
  EXPECT_GT(log[k0].tel.gains_ramp_s, 0.0);
  EXPECT_LT(log[k0 + 150].tel.gains_ramp_s, 1.0);
  EXPECT_EQ(log[k0 + 300].tel.gains_ramp_s, 1.0);
  EXPECT_EQ(h->core.p.admittance.K[2], 300.0);
  EXPECT_EQ(h->core.p.admittance.D[2], 400.0);
  EXPECT_EQ(h->core.adm.p.M[2], 1.0);
  EXPECT_EQ(h->core.p.admittance.D[0], h->p.admittance.D[0]) << "other axes untouched";
  auto e_dot_z = [](const tao_core_output_t &o) { return o.tel.adm_e_dot[2]; };
  auto e_z = [](const tao_core_output_t &o) { return o.tel.adm_e[2]; };
  const double k_env = h->world.k_env;
  const double e_before = -(d0 + (F_d - 100.0 * d0) / (k_env + 100.0)), e_after = -(d0 + (F_d - 300.0 * d0) / (k_env + 300.0));
  EXPECT_NEAR(log[k0 - 1].tel.adm_e[2], e_before, 1e-5) << "settled before the change";
  const double ramp_rate = MaxAbsDiff(log, k0 - 1, k0 + 400, e_dot_z);
  EXPECT_LE(ramp_rate, 1.5 * 5.774 * std::fabs(e_after - e_before) / (0.3 * 0.3) * kDt);
  EXPECT_LT(MaxAbsDiff(log, k0 - 1, k0 + 400, e_z), 1e-5) << "no jump of the offset [m]";
  for (size_t k = k0; k < k0 + 400; ++k) EXPECT_EQ(log[k].limits, 0u) << "the limiter did not have to act, cycle " << k;
  ExpectCommandWithinLimits(h->p, log, 0);
  // The new equilibrium (K = 300 N/m): delta = (F_d - K d0) / (k_env + K), 1 % as the contact test.
  const double delta = (F_d - 300.0 * d0) / (h->world.k_env + 300.0);
  EXPECT_NEAR(log.back().wrench_ext[2], h->world.k_env * delta, 0.01 * h->world.k_env * delta);
  delete h;

  const std::vector<tao_core_output_t> at_once = PressAndChangeGains(kDt, d0, F_d);
  ASSERT_EQ(at_once[k0].tel.gains_result, TAO_GAINS_ACCEPTED);
  EXPECT_GT(MaxAbsDiff(at_once, k0 - 1, k0 + 400, e_dot_z), 0.5 * kDt * 200.0 * std::fabs(e_before) / 1.0);
  EXPECT_GT(MaxAbsDiff(at_once, k0 - 1, k0 + 400, e_dot_z), 20.0 * ramp_rate);
}

TEST(CoreCycle, GainChangesAreCheckedWithTheConfigsBoundsAndRefusedWhole) {
  Harness h(DefaultParams(TAO_ARM_RIGHT));
  h.Boot();
  const tao_core_params_t p0 = h.core.p;
  struct Bad {
    const char *what;
    std::function<void(tao_core_gains_t *)> spoil;
    int result;
    const char *msg;
  };
  const std::vector<Bad> bad = {
      {"negative damping", [](tao_core_gains_t *g) { g->set.D[2] = -1.0; }, TAO_GAINS_REJECT_BOUNDS,
       "admittance.D[2] = -1: allowed (0, 1e+06]"},
      {"NaN mass", [](tao_core_gains_t *g) { g->set.M[4] = std::nan(""); }, TAO_GAINS_REJECT_BOUNDS, "admittance.M[4] = nan"},
      {"infinite stiffness", [](tao_core_gains_t *g) { g->set.K[0] = INFINITY; }, TAO_GAINS_REJECT_BOUNDS,
       "admittance.K[0] = inf"},
      {"threshold above 1", [](tao_core_gains_t *g) { g->set.eta = 1.5; }, TAO_GAINS_REJECT_BOUNDS,
       "gate.eta = 1.5: allowed (0, 1]"},
      {"blend shorter than a period", [](tao_core_gains_t *g) { g->set.blend_time = 1e-4; }, TAO_GAINS_REJECT_BOUNDS,
       "gate.blend_time = 0.0001"},
      {"zero ramp", [](tao_core_gains_t *g) { g->ramp_time = 0.0; }, TAO_GAINS_REJECT_RAMP, "ramp_time = 0"},
      {"NaN ramp", [](tao_core_gains_t *g) { g->ramp_time = std::nan(""); }, TAO_GAINS_REJECT_RAMP, "ramp_time = nan"},
      {"ramp of an hour", [](tao_core_gains_t *g) { g->ramp_time = 3600.0; }, TAO_GAINS_REJECT_RAMP, "ramp_time = 3600"},
  };
  uint32_t count = 0;
  for (const Bad &b : bad) {
    tao_core_gains_t g = GainsZ(h.p, 10, 1.0, 300.0, 200.0, 0.2);
    b.spoil(&g);
    char msg[256];
    EXPECT_EQ(tao_core_gains_check(&h.core, &g, msg, sizeof msg), b.result) << b.what;
    EXPECT_NE(std::string(msg).find(b.msg), std::string::npos) << b.what << ": " << msg;
    h.Step(nullptr, 0, [&g](tao_core_input_t *in) { in->gains = &g; });
    EXPECT_EQ(h.out.tel.gains_result, b.result) << b.what;
    EXPECT_TRUE(h.out.faults & TAO_FAULT_GAINS_REJECTED) << b.what;
    EXPECT_EQ(FaultCount(h.out, TAO_FAULT_GAINS_REJECTED), ++count) << "counted";
    EXPECT_EQ(h.out.mode, TAO_MODE_HOLD) << "not fatal";
    EXPECT_EQ(std::memcmp(&h.core.p, &p0, sizeof p0), 0) << b.what << ": nothing of it in force";
    EXPECT_EQ(h.out.tel.gains_seq, -1);
  }
  // A good one is taken; then the same seq again, or an older one, is out of order.
  tao_core_gains_t g = GainsZ(h.p, 10, 1.0, 300.0, 200.0, 0.2);
  h.Step(nullptr, 0, [&g](tao_core_input_t *in) { in->gains = &g; });
  EXPECT_EQ(h.out.tel.gains_result, TAO_GAINS_ACCEPTED);
  for (int64_t seq : {10, 9}) {
    tao_core_gains_t again = GainsZ(h.p, seq, 1.0, 300.0, 200.0, 0.2);
    char msg[256];
    EXPECT_EQ(tao_core_gains_check(&h.core, &again, msg, sizeof msg), TAO_GAINS_REJECT_ORDER);
    EXPECT_NE(std::string(msg).find("not above the last accepted 10"), std::string::npos) << msg;
    h.Step(nullptr, 0, [&again](tao_core_input_t *in) { in->gains = &again; });
    EXPECT_EQ(h.out.tel.gains_result, TAO_GAINS_REJECT_ORDER);
  }
}

// A change offered on a cycle whose time does not advance is answered (refused, counted), not looked at: nothing
// of it in force and its seq not used up, so the same change is taken on the next good cycle.
TEST(CoreCycle, AGainChangeOnACycleWithABadTimeIsRefusedUnread) {
  Harness h(DefaultParams(TAO_ARM_RIGHT));
  h.Boot();
  const tao_core_params_t p0 = h.core.p;
  const tao_core_gains_t g = GainsZ(h.p, 5, 1.0, 300.0, 200.0, 0.2);
  const int64_t t_last = h.core.last_t_us;
  h.Step(nullptr, 0, [&](tao_core_input_t *in) {
    in->gains = &g;
    in->t_us = t_last;  // time stands still
  });
  EXPECT_EQ(h.out.tel.gains_result, TAO_GAINS_REJECT_TIME);
  EXPECT_TRUE(h.out.faults & TAO_FAULT_TIME);
  EXPECT_TRUE(h.out.faults & TAO_FAULT_GAINS_REJECTED);
  EXPECT_EQ(FaultCount(h.out, TAO_FAULT_GAINS_REJECTED), 1u);
  EXPECT_EQ(std::memcmp(&h.core.p, &p0, sizeof p0), 0) << "nothing of it in force";
  EXPECT_EQ(h.out.tel.gains_seq, -1);
  h.Step(nullptr, 0, [&](tao_core_input_t *in) { in->gains = &g; });
  EXPECT_EQ(h.out.tel.gains_result, TAO_GAINS_ACCEPTED) << "seq 5 was not used up";
  EXPECT_EQ(h.out.tel.gains_seq, 5);
}

TEST(CoreCycle, TheSameGainChangeAtTheSameCycleGivesTheSameOutputs) {
  const std::vector<tao_core_output_t> a = PressAndChangeGains(0.3, 0.01, 10.0), b = PressAndChangeGains(0.3, 0.01, 10.0);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])), 0);
}

}  // namespace

// ---------- contact exit and the recovery (tao/gate.h), the whole cycle ----------

// A chunk on a moving reference: q_target = q_c + a sin(omega t) per joint (t: core time of the frame) [rad].
tao_core_chunk_t MovingChunk(int64_t seq, int64_t t_obs_us, const double a[kNJ], double omega, const double wd[6],
                             double p_c) {
  tao_core_chunk_t c = HoldChunk(seq, t_obs_us, kHome, wd, p_c);
  for (int k = 0; k < c.num_frames; ++k) {
    const double t = static_cast<double>(t_obs_us + static_cast<int64_t>(k) * c.frame_period_us) * 1e-6;
    for (int j = 0; j < kNJ; ++j) c.q_target[k][j] = kHome[j] + a[j] * std::sin(omega * t);
  }
  return c;
}

struct ExitFigures {
  double ratio[4] = {0, 0, 0, 0};  // max over joints of |m-th difference of e across the exit| / allowance
  int limited = 0;                  // recovery cycles the limiter shaped
  int planned = 0;                  // planned recovery [cycles]
  bool on_reference = false;        // q_cmd = q_pos from the planned last cycle on, and the recovery ends there
};

// Contact (p_c = 1) for 1.4 s on a moving reference, then p_c = 0: the residual e = q_cmd - q_pos across the exit
// against the recovery's own bounds (RaiseExitRatios).
ExitFigures ContactExit(int32_t recovery, bool plane, double speed) {
  tao_core_params_t p = DefaultParams(TAO_ARM_RIGHT);
  p.gate.recovery = recovery;
  Harness h(p);
  h.Boot();
  tao_pose_t T0;
  tao_kin_fk(&h.world.chain, kHome, h.p.ctrl_frame, &T0);
  if (plane) {  // a softer surface (2000 N/m), so the reference's motion normal to it stays far below force_max
    h.world.plane_z = T0.p[2] - 0.004;
    h.world.k_env = 2000.0;
  }
  const double wd[6] = {0, 0, plane ? 3.0 : 0.0, 0, 0, 0};
  const double a[kNJ] = {speed, -0.5 * speed, 0.3 * speed, 0.15 * speed, -speed, 0.3 * speed, speed};  // omega 1
  size_t exit = 0;
  tao_gate_state_t at_exit{};
  for (int k = 0; k < 4000; ++k) {
    const double pc = k < 1400 ? 1.0 : 0.0;
    tao_core_chunk_t c = MovingChunk(k / 200 + 1, h.world.t_us, a, 1.0, wd, pc);
    h.Step(k % 200 == 0 ? &c : nullptr, TAO_CMD_ENABLE);
    EXPECT_EQ(h.out.mode, TAO_MODE_RUN) << k << " faults " << h.out.faults;
    if (h.out.mode != TAO_MODE_RUN) return ExitFigures{};
    if (!exit && k > 0 && h.log[h.log.size() - 2].gate == 1 && h.out.gate == 0) {
      exit = h.log.size() - 1;
      at_exit = h.core.gate;
    }
  }
  ExitFigures f;
  if (!exit) return f;
  const double dt = h.p.dt;
  f.planned = recovery == TAO_GATE_RECOVERY_C2 ? at_exit.c2.n : static_cast<int>(std::lround(h.p.gate.blend_time / dt));
  for (int j = 0; j < kNJ; ++j) {
    std::vector<double> e;
    for (const tao_core_output_t &o : h.log) e.push_back(o.q_cmd[j] - o.tel.q_pos[j]);
    RaiseExitRatios(e, exit, at_exit, j, dt, f.ratio);
  }
  const size_t end = exit + static_cast<size_t>(f.planned) - 1;
  for (size_t k = exit; k <= end && k < h.log.size(); ++k) f.limited += h.log[k].limits != 0;
  f.on_reference = end < h.log.size();
  // the limiter adds the step to q_cmd_prev: q_prev + (q_pos - q_prev) is q_pos to rounding (exact unless q changes
  // sign on that step), so "on the reference" is to 1e-15 rad (a few ulp of |q| < 3.1)
  for (size_t k = end; k < h.log.size(); ++k)
    for (int j = 0; j < kNJ; ++j)
      f.on_reference = f.on_reference && std::fabs(h.log[k].q_cmd[j] - h.log[k].tel.q_pos[j]) <= 1e-15;
  f.on_reference = f.on_reference && !h.log[end].blending && (f.planned < 2 || h.log[end - 1].blending);
  ExpectCommandWithinLimits(h.p, h.log, 0);
  return f;
}

// Contact ends during sliding contact (the tool pressed on the plane while the reference moves) and during fast
// free motion (the gate open without contact, the reference at up to 0.8 rad/s): with the C2 recovery the first,
// second and third differences of the residual across the exit stay within the recovery's own bounds (2 % for the
// sampled peaks), the limiter never shapes it and the command is on the reference at the planned cycle. Algorithm
// 1's recovery jumps in the second difference by far more (the issue measured 22-51x).
TEST(CoreRecovery, ExitDuringSlidingContactAndFastFreeMotionIsC2) {
  struct Case {
    const char *name;
    bool plane;
    double speed;
  };
  for (const Case &c : {Case{"sliding contact", true, 0.05}, Case{"fast free motion", false, 0.8}}) {
    SCOPED_TRACE(c.name);
    const ExitFigures c2 = ContactExit(TAO_GATE_RECOVERY_C2, c.plane, c.speed);
    const ExitFigures paper = ContactExit(TAO_GATE_RECOVERY_PAPER, c.plane, c.speed);
    ASSERT_GT(c2.planned, 0) << "no exit";
    for (int m = 1; m <= 3; ++m) EXPECT_LE(c2.ratio[m], 1.02) << "difference " << m;
    EXPECT_EQ(c2.limited, 0);
    EXPECT_TRUE(c2.on_reference);
    EXPECT_GT(paper.ratio[2], 5.0);
    RecordProperty(std::string(c.plane ? "sliding" : "free") + "_ratio_d2_c2", std::to_string(c2.ratio[2]));
    RecordProperty(std::string(c.plane ? "sliding" : "free") + "_ratio_d2_paper", std::to_string(paper.ratio[2]));
    RecordProperty(std::string(c.plane ? "sliding" : "free") + "_limited_paper", std::to_string(paper.limited));
  }
}

// FAULT -> HOLD with ENABLE held and chunks arriving (the 10 of 10 tries went straight to RUN): the clearing
// cycle and every one after it stay in HOLD with the gate closed until ENABLE is released and given again.
TEST(CoreRecovery, ClearingAFaultWithEnableHeldEndsInHold) {
  Harness h(DefaultParams(TAO_ARM_RIGHT));
  h.Boot();
  const double wd[6] = {0, 0, 0, 0, 0, 0};
  auto step = [&](int k, uint32_t cmds, const std::function<void(tao_core_input_t *)> &corrupt = nullptr) {
    tao_core_chunk_t c = HoldChunk(k + 1, h.world.t_us, kHome, wd, 1.0);  // a fresh chunk every cycle, p_c = 1
    return h.Step(&c, cmds, corrupt).mode;
  };
  int k = 0;
  for (; k < 300; ++k) step(k, TAO_CMD_ENABLE);
  ASSERT_EQ(h.out.mode, TAO_MODE_RUN);
  step(k++, TAO_CMD_ENABLE, [](tao_core_input_t *in) { in->joints.q[1] = NAN; });
  ASSERT_EQ(h.out.mode, TAO_MODE_FAULT);
  for (int i = 0; i < 50; ++i) step(k++, TAO_CMD_ENABLE);
  ASSERT_EQ(h.out.mode, TAO_MODE_FAULT);
  EXPECT_EQ(step(k++, TAO_CMD_ENABLE | TAO_CMD_CLEAR_FAULT), TAO_MODE_HOLD);
  EXPECT_EQ(h.out.gate, 0);
  for (int i = 0; i < 200; ++i) {
    ASSERT_EQ(step(k++, TAO_CMD_ENABLE), TAO_MODE_HOLD) << i;
    ASSERT_EQ(h.out.gate, 0);
  }
  EXPECT_EQ(step(k++, 0), TAO_MODE_HOLD);
  EXPECT_EQ(step(k++, TAO_CMD_ENABLE), TAO_MODE_RUN) << "ENABLE given anew";
  ExpectCommandWithinLimits(h.p, h.log, 0);
}
