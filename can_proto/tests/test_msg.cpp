// Round trip of every message of g1_arm.dbc through the physical layer (tao/can_msg.h) and the generated codec:
// values at the ends of their ranges come back within half a resolution step, values beyond are clamped (and
// reported), NaN/Inf are refused without touching the frame, raw values beyond the DBC range are rejected.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

extern "C" {
#include "tao/can_msg.h"
#include "tao_can_words_oracle.h"
}

namespace {

// Decoding returns raw * scale; encoding rounds to the nearest raw step, so the error is at most half a step
// (plus one ulp-level term from the double division): 0.5 * scale * (1 + 1e-9).
double half_step(double scale) { return 0.5 * scale * (1.0 + 1e-9); }
constexpr double kQStep = 1e-5, kQdStep = 1e-3, kTauStep = 1e-2, kFStep = 1e-3, kTStep = 1e-4;

struct Bus {
  tao_e2e_tx_t tx;
  tao_e2e_rx_t rx;
  Bus() {
    tao_e2e_tx_init(&tx);
    tao_e2e_rx_init(&rx);
  }
};

TEST(CanMsg, JointCommandRoundTripsAtTheRangeEndsAndClampsBeyond) {
  Bus b;
  tao_can_joint_cmd_t cmd{};
  cmd.cycle = 0xAB;
  cmd.mode = TAO_CAN_MODE_POSITION;
  const double values[TAO_CAN_NJ] = {-3.2, 3.2, 0.0, 1e-5, -1e-5, 3.14159, -2.09};
  std::memcpy(cmd.q_cmd_rad, values, sizeof(values));
  canfd_frame f{};
  ASSERT_EQ(tao_can_encode_joint_cmd(&b.tx, &cmd, &f), TAO_CAN_MSG_OK);
  EXPECT_EQ(f.can_id, G1_ARM_JOINT_CMD_FRAME_ID);
  EXPECT_EQ(f.len, G1_ARM_JOINT_CMD_LENGTH);
  tao_can_msg_t m{};
  ASSERT_EQ(tao_can_decode(&b.rx, &f, &m), TAO_E2E_OK);
  ASSERT_EQ(m.index, TAO_CAN_IDX_JOINT_CMD);
  EXPECT_EQ(m.u.joint_cmd.cycle, 0xAB);
  EXPECT_EQ(m.u.joint_cmd.mode, TAO_CAN_MODE_POSITION);
  for (int j = 0; j < TAO_CAN_NJ; ++j) EXPECT_NEAR(m.u.joint_cmd.q_cmd_rad[j], values[j], half_step(kQStep)) << j;

  // Beyond the range: clamped to +-3.2 rad and reported, never wrapped around.
  cmd.q_cmd_rad[0] = 100.0;
  cmd.q_cmd_rad[1] = -7.0;
  ASSERT_EQ(tao_can_encode_joint_cmd(&b.tx, &cmd, &f), TAO_CAN_MSG_CLAMPED);
  ASSERT_EQ(tao_can_decode(&b.rx, &f, &m), TAO_E2E_OK);
  EXPECT_NEAR(m.u.joint_cmd.q_cmd_rad[0], 3.2, half_step(kQStep));
  EXPECT_NEAR(m.u.joint_cmd.q_cmd_rad[1], -3.2, half_step(kQStep));
}

TEST(CanMsg, GripperCommandAndStateRoundTripAtTheRangeEndsAndClampBeyond) {
  Bus b;
  constexpr double kOpenStep = 1e-5, kGripForceStep = 1e-2;
  auto decoded = [&b](const canfd_frame &f, int index) {  // accepted, as that message
    tao_can_msg_t m{};
    EXPECT_EQ(tao_can_decode(&b.rx, &f, &m), TAO_E2E_OK);
    EXPECT_EQ(m.index, index);
    return m;
  };
  for (double opening : {0.0, 0.1, 0.12, 0.03456}) {
    tao_can_gripper_cmd_t cmd{0x10, TAO_CAN_GRIP_POSITION, opening};
    canfd_frame f{};
    ASSERT_EQ(tao_can_encode_gripper_cmd(&b.tx, &cmd, &f), TAO_CAN_MSG_OK);
    EXPECT_EQ(f.can_id, G1_ARM_GRIPPER_CMD_FRAME_ID);
    EXPECT_EQ(f.len, G1_ARM_GRIPPER_CMD_LENGTH);
    const tao_can_msg_t m = decoded(f, TAO_CAN_IDX_GRIPPER_CMD);
    EXPECT_EQ(m.u.gripper_cmd.cycle, 0x10);
    EXPECT_EQ(m.u.gripper_cmd.mode, TAO_CAN_GRIP_POSITION);
    EXPECT_NEAR(m.u.gripper_cmd.opening_m, opening, half_step(kOpenStep));
  }
  for (double sign : {-1.0, 1.0}) {
    tao_can_gripper_state_t st{200, TAO_CAN_GRIP_VALID | TAO_CAN_GRIP_OBJECT, sign > 0 ? 0.12 : 0.0, sign * 200.0};
    canfd_frame f{};
    ASSERT_EQ(tao_can_encode_gripper_state(&b.tx, &st, &f), TAO_CAN_MSG_OK);
    EXPECT_EQ(f.len, G1_ARM_GRIPPER_STATE_LENGTH);
    const tao_can_msg_t m = decoded(f, TAO_CAN_IDX_GRIPPER_STATE);
    EXPECT_EQ(m.node, TAO_CAN_NODE_ROBOT);
    EXPECT_EQ(m.u.gripper_state.cycle, 200);
    EXPECT_EQ(m.u.gripper_state.status, TAO_CAN_GRIP_VALID | TAO_CAN_GRIP_OBJECT);
    EXPECT_NEAR(m.u.gripper_state.opening_m, st.opening_m, half_step(kOpenStep));
    EXPECT_NEAR(m.u.gripper_state.force_N, st.force_N, half_step(kGripForceStep));
  }
  // Beyond the range (a negative opening, a unit error in mm): clamped and reported; NaN and a bad mode refused.
  tao_can_gripper_cmd_t cmd{0, TAO_CAN_GRIP_POSITION, -0.001};
  canfd_frame f{};
  ASSERT_EQ(tao_can_encode_gripper_cmd(&b.tx, &cmd, &f), TAO_CAN_MSG_CLAMPED);
  EXPECT_EQ(decoded(f, TAO_CAN_IDX_GRIPPER_CMD).u.gripper_cmd.opening_m, 0.0);
  cmd.opening_m = 80.0;
  ASSERT_EQ(tao_can_encode_gripper_cmd(&b.tx, &cmd, &f), TAO_CAN_MSG_CLAMPED);
  EXPECT_NEAR(decoded(f, TAO_CAN_IDX_GRIPPER_CMD).u.gripper_cmd.opening_m, 0.12, half_step(kOpenStep));
  canfd_frame before = f;
  cmd.opening_m = NAN;
  EXPECT_EQ(tao_can_encode_gripper_cmd(&b.tx, &cmd, &f), TAO_CAN_MSG_EINVAL);
  cmd.opening_m = 0.05;
  cmd.mode = 3;
  EXPECT_EQ(tao_can_encode_gripper_cmd(&b.tx, &cmd, &f), TAO_CAN_MSG_EINVAL);
  tao_can_gripper_state_t st{0, 0, 0.05, INFINITY};
  EXPECT_EQ(tao_can_encode_gripper_state(&b.tx, &st, &f), TAO_CAN_MSG_EINVAL);
  EXPECT_EQ(std::memcmp(&f, &before, sizeof(f)), 0);
}

TEST(CanMsg, NonFiniteOrBadEnumsAreRefusedAndTheFrameIsUntouched) {
  Bus b;
  tao_can_joint_cmd_t cmd{};
  cmd.mode = TAO_CAN_MODE_POSITION;
  canfd_frame f{};
  std::memset(&f, 0x5A, sizeof(f));
  canfd_frame before = f;
  cmd.q_cmd_rad[3] = NAN;
  EXPECT_EQ(tao_can_encode_joint_cmd(&b.tx, &cmd, &f), TAO_CAN_MSG_EINVAL);
  cmd.q_cmd_rad[3] = INFINITY;
  EXPECT_EQ(tao_can_encode_joint_cmd(&b.tx, &cmd, &f), TAO_CAN_MSG_EINVAL);
  cmd.q_cmd_rad[3] = 0.0;
  cmd.mode = 4;
  EXPECT_EQ(tao_can_encode_joint_cmd(&b.tx, &cmd, &f), TAO_CAN_MSG_EINVAL);
  EXPECT_EQ(std::memcmp(&f, &before, sizeof(f)), 0);
  EXPECT_EQ(b.tx.next[TAO_CAN_IDX_JOINT_CMD], 0) << "a refused frame must not consume a counter value";

  tao_can_joint_state_t st{};
  st.tau_Nm[6] = -NAN;
  EXPECT_EQ(tao_can_encode_joint_state(&b.tx, &st, &f), TAO_CAN_MSG_EINVAL);
  st.tau_Nm[6] = 0.0;
  st.status[2] = 4;  // 2-bit field: 4 would silently become 0
  EXPECT_EQ(tao_can_encode_joint_state(&b.tx, &st, &f), TAO_CAN_MSG_EINVAL);
  tao_can_wrench_t w{};
  w.torque_sensor_Nm[1] = NAN;
  EXPECT_EQ(tao_can_encode_wrench(&b.tx, &w, &f), TAO_CAN_MSG_EINVAL);
  tao_can_estop_t e{2, 0};
  EXPECT_EQ(tao_can_encode_estop(&b.tx, TAO_CAN_NODE_FW, &e, &f), TAO_CAN_MSG_EINVAL);
  tao_can_heartbeat_t h{5, 0};
  EXPECT_EQ(tao_can_encode_heartbeat(&b.tx, TAO_CAN_NODE_ROBOT, &h, &f), TAO_CAN_MSG_EINVAL);
  EXPECT_EQ(std::memcmp(&f, &before, sizeof(f)), 0);
}

TEST(CanMsg, JointStateRoundTripsEverySignalAtBothEndsOfItsRange) {
  Bus b;
  for (double sign : {-1.0, 1.0}) {
    tao_can_joint_state_t st{};
    st.cycle = sign > 0 ? 255 : 0;
    for (int j = 0; j < TAO_CAN_NJ; ++j) {
      st.q_rad[j] = sign * 5.2;
      st.qd_rad_s[j] = sign * 8.0;
      st.tau_Nm[j] = sign * 80.0;
      st.status[j] = static_cast<uint8_t>(j % 4);
    }
    canfd_frame f{};
    ASSERT_EQ(tao_can_encode_joint_state(&b.tx, &st, &f), TAO_CAN_MSG_OK);
    tao_can_msg_t m{};
    ASSERT_EQ(tao_can_decode(&b.rx, &f, &m), TAO_E2E_OK);
    const auto &d = m.u.joint_state;
    EXPECT_EQ(d.cycle, st.cycle);
    for (int j = 0; j < TAO_CAN_NJ; ++j) {
      EXPECT_NEAR(d.q_rad[j], st.q_rad[j], half_step(kQStep));
      EXPECT_NEAR(d.qd_rad_s[j], st.qd_rad_s[j], half_step(kQdStep));
      EXPECT_NEAR(d.tau_Nm[j], st.tau_Nm[j], half_step(kTauStep));
      EXPECT_EQ(d.status[j], st.status[j]);
    }
  }
  // Beyond: clamped per signal, each to its own range end.
  tao_can_joint_state_t st{};
  st.q_rad[0] = 6.0;
  st.qd_rad_s[1] = -9.0;
  st.tau_Nm[2] = 1e9;
  canfd_frame f{};
  ASSERT_EQ(tao_can_encode_joint_state(&b.tx, &st, &f), TAO_CAN_MSG_CLAMPED);
  tao_can_msg_t m{};
  ASSERT_EQ(tao_can_decode(&b.rx, &f, &m), TAO_E2E_OK);
  EXPECT_NEAR(m.u.joint_state.q_rad[0], 5.2, half_step(kQStep));
  EXPECT_NEAR(m.u.joint_state.qd_rad_s[1], -8.0, half_step(kQdStep));
  EXPECT_NEAR(m.u.joint_state.tau_Nm[2], 80.0, half_step(kTauStep));
}

TEST(CanMsg, WrenchRoundTripsAndClampsAtTheSensorRange) {
  Bus b;
  tao_can_wrench_t w{};
  w.cycle = 7;
  w.status = TAO_CAN_FT_VALID;
  const double f_N[3] = {-500.0, 500.0, 12.345};
  const double t_Nm[3] = {50.0, -50.0, -0.0123};
  std::memcpy(w.force_sensor_N, f_N, sizeof(f_N));
  std::memcpy(w.torque_sensor_Nm, t_Nm, sizeof(t_Nm));
  canfd_frame f{};
  ASSERT_EQ(tao_can_encode_wrench(&b.tx, &w, &f), TAO_CAN_MSG_OK);
  tao_can_msg_t m{};
  ASSERT_EQ(tao_can_decode(&b.rx, &f, &m), TAO_E2E_OK);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(m.u.wrench.force_sensor_N[i], f_N[i], half_step(kFStep));
    EXPECT_NEAR(m.u.wrench.torque_sensor_Nm[i], t_Nm[i], half_step(kTStep));
  }
  EXPECT_EQ(m.u.wrench.status, TAO_CAN_FT_VALID);
  w.force_sensor_N[2] = -2000.0;
  ASSERT_EQ(tao_can_encode_wrench(&b.tx, &w, &f), TAO_CAN_MSG_CLAMPED);
  ASSERT_EQ(tao_can_decode(&b.rx, &f, &m), TAO_E2E_OK);
  EXPECT_NEAR(m.u.wrench.force_sensor_N[2], -500.0, half_step(kFStep));
}

TEST(CanMsg, SyncEstopFaultAndHeartbeatRoundTripFromBothNodes) {
  Bus b;
  canfd_frame f{};
  tao_can_msg_t m{};
  for (uint32_t cycle : {0u, 1u, 0xFFFFFFFFu}) {
    tao_can_sync_t s{cycle, TAO_CAN_SYNC_LOCKSTEP};
    ASSERT_EQ(tao_can_encode_sync(&b.tx, &s, &f), TAO_CAN_MSG_OK);
    ASSERT_EQ(tao_can_decode(&b.rx, &f, &m), TAO_E2E_OK);
    EXPECT_EQ(m.u.sync.cycle, cycle);
    EXPECT_EQ(m.u.sync.mode, TAO_CAN_SYNC_LOCKSTEP);
  }
  for (tao_can_node_t node : {TAO_CAN_NODE_FW, TAO_CAN_NODE_ROBOT}) {
    tao_can_estop_t e{1, 3};
    ASSERT_EQ(tao_can_encode_estop(&b.tx, node, &e, &f), TAO_CAN_MSG_OK);
    EXPECT_EQ(f.can_id, node == TAO_CAN_NODE_FW ? G1_ARM_ESTOP_FW_FRAME_ID : G1_ARM_ESTOP_ROBOT_FRAME_ID);
    ASSERT_EQ(tao_can_decode(&b.rx, &f, &m), TAO_E2E_OK);
    EXPECT_EQ(m.node, node);
    EXPECT_EQ(m.u.estop.active, 1);
    EXPECT_EQ(m.u.estop.reason, 3);

    tao_can_fault_t fl{0xFFFF, 7, 0xFFFFFFFFu};
    ASSERT_EQ(tao_can_encode_fault(&b.tx, node, &fl, &f), TAO_CAN_MSG_OK);
    ASSERT_EQ(tao_can_decode(&b.rx, &f, &m), TAO_E2E_OK);
    EXPECT_EQ(m.node, node);
    EXPECT_EQ(m.u.fault.code, 0xFFFF);
    EXPECT_EQ(m.u.fault.joint, 7);
    EXPECT_EQ(m.u.fault.active, 0xFFFFFFFFu);

    tao_can_heartbeat_t h{TAO_CAN_NODE_FAULT, 0xFFFFFFFFu};
    ASSERT_EQ(tao_can_encode_heartbeat(&b.tx, node, &h, &f), TAO_CAN_MSG_OK);
    ASSERT_EQ(tao_can_decode(&b.rx, &f, &m), TAO_E2E_OK);
    EXPECT_EQ(m.u.heartbeat.state, TAO_CAN_NODE_FAULT);
    EXPECT_EQ(m.u.heartbeat.uptime_ms, 0xFFFFFFFFu);
  }
}

// msg.c scales by a multiplication and rounds without libm, and leaves values within 2^-19 of a rounding tie
// to the generated encoder (round(v / scale)). Frames must stay byte-identical to the generated path for every
// value: random ones, and the hard ones, exact ties (n + 1/2) * scale and the 8 doubles either side of them,
// where v * (1/scale) and v / scale can round to different integers.
TEST(CanMsg, EncodersGiveTheGeneratedCodecsBytesAtAndAroundRoundingTies) {
  std::mt19937_64 rng(21);
  // value for one signal: a random one in (and a little beyond) the range, or near a tie of that signal
  auto pick = [&](double lo, double hi, double scale) {
    std::uniform_real_distribution<double> u(1.1 * lo, 1.1 * hi);
    if (rng() % 3 == 0) return u(rng);
    const double n = std::floor(std::uniform_real_distribution<double>(lo / scale, hi / scale)(rng));
    double v = (n + 0.5) * scale;
    for (int k = static_cast<int>(rng() % 17) - 8; k != 0; k += k > 0 ? -1 : 1)
      v = std::nextafter(v, k > 0 ? HUGE_VAL : -HUGE_VAL);
    return v;
  };
  auto clamp = [](double v, double lo, double hi) { return std::min(std::max(v, lo), hi); };
  tao_e2e_tx_t tx_ours, tx_gen;
  tao_e2e_tx_init(&tx_ours);
  tao_e2e_tx_init(&tx_gen);
  auto generated_frame = [&](uint32_t id, int len, canfd_frame *f) {
    f->can_id = id;
    f->len = static_cast<uint8_t>(len);
    f->flags = CANFD_FDF | CANFD_BRS;
    ASSERT_EQ(tao_e2e_protect(&tx_gen, f), 0);
  };
  int frames = 0;
  for (int n = 0; n < 20000; ++n) {
    tao_can_joint_state_t st{};
    g1_arm_joint_state_t rs;
    g1_arm_joint_state_init(&rs);
    st.cycle = rs.state_cycle = static_cast<uint8_t>(n);
#define X(J, I)                                                                                            \
  st.q_rad[I] = pick(TAO_CAN_JOINT_STATE_Q_J##J##_MIN_PHYS, TAO_CAN_JOINT_STATE_Q_J##J##_MAX_PHYS, kQStep);   \
  st.qd_rad_s[I] = pick(TAO_CAN_JOINT_STATE_QD_J##J##_MIN_PHYS, TAO_CAN_JOINT_STATE_QD_J##J##_MAX_PHYS, kQdStep); \
  st.tau_Nm[I] = pick(TAO_CAN_JOINT_STATE_TAU_J##J##_MIN_PHYS, TAO_CAN_JOINT_STATE_TAU_J##J##_MAX_PHYS, kTauStep); \
  rs.q_j##J = g1_arm_joint_state_q_j##J##_encode(                                                          \
      clamp(st.q_rad[I], TAO_CAN_JOINT_STATE_Q_J##J##_MIN_PHYS, TAO_CAN_JOINT_STATE_Q_J##J##_MAX_PHYS));     \
  rs.qd_j##J = g1_arm_joint_state_qd_j##J##_encode(                                                        \
      clamp(st.qd_rad_s[I], TAO_CAN_JOINT_STATE_QD_J##J##_MIN_PHYS, TAO_CAN_JOINT_STATE_QD_J##J##_MAX_PHYS)); \
  rs.tau_j##J = g1_arm_joint_state_tau_j##J##_encode(                                                      \
      clamp(st.tau_Nm[I], TAO_CAN_JOINT_STATE_TAU_J##J##_MIN_PHYS, TAO_CAN_JOINT_STATE_TAU_J##J##_MAX_PHYS));
    X(1, 0) X(2, 1) X(3, 2) X(4, 3) X(5, 4) X(6, 5) X(7, 6)
#undef X
    canfd_frame a, g{};
    ASSERT_GE(tao_can_encode_joint_state(&tx_ours, &st, &a), 0);
    generated_frame(G1_ARM_JOINT_STATE_FRAME_ID, g1_arm_joint_state_pack(g.data, &rs, sizeof(g.data)), &g);
    ASSERT_EQ(std::memcmp(&a, &g, sizeof(a)), 0) << "JOINT_STATE frame " << n;

    tao_can_joint_cmd_t cmd{};
    g1_arm_joint_cmd_t rc;
    g1_arm_joint_cmd_init(&rc);
    cmd.cycle = rc.cmd_cycle = static_cast<uint8_t>(n);
    cmd.mode = rc.cmd_mode = TAO_CAN_MODE_POSITION;
#define X(J, I)                                                                                                  \
  cmd.q_cmd_rad[I] = pick(TAO_CAN_JOINT_CMD_Q_CMD_J##J##_MIN_PHYS, TAO_CAN_JOINT_CMD_Q_CMD_J##J##_MAX_PHYS, kQStep); \
  rc.q_cmd_j##J = g1_arm_joint_cmd_q_cmd_j##J##_encode(                                                          \
      clamp(cmd.q_cmd_rad[I], TAO_CAN_JOINT_CMD_Q_CMD_J##J##_MIN_PHYS, TAO_CAN_JOINT_CMD_Q_CMD_J##J##_MAX_PHYS));
    X(1, 0) X(2, 1) X(3, 2) X(4, 3) X(5, 4) X(6, 5) X(7, 6)
#undef X
    ASSERT_GE(tao_can_encode_joint_cmd(&tx_ours, &cmd, &a), 0);
    g = canfd_frame{};
    generated_frame(G1_ARM_JOINT_CMD_FRAME_ID, g1_arm_joint_cmd_pack(g.data, &rc, sizeof(g.data)), &g);
    ASSERT_EQ(std::memcmp(&a, &g, sizeof(a)), 0) << "JOINT_CMD frame " << n;

    tao_can_wrench_t w{};
    g1_arm_wrench_t rw;
    g1_arm_wrench_init(&rw);
    w.cycle = rw.wrench_cycle = static_cast<uint8_t>(n);
    w.status = rw.ft_status = TAO_CAN_FT_VALID;
#define X(a, A, I)                                                                                          \
  w.force_sensor_N[I] = pick(TAO_CAN_WRENCH_F##A##_MIN_PHYS, TAO_CAN_WRENCH_F##A##_MAX_PHYS, kFStep);        \
  w.torque_sensor_Nm[I] = pick(TAO_CAN_WRENCH_T##A##_MIN_PHYS, TAO_CAN_WRENCH_T##A##_MAX_PHYS, kTStep);      \
  rw.f##a = g1_arm_wrench_f##a##_encode(                                                                    \
      clamp(w.force_sensor_N[I], TAO_CAN_WRENCH_F##A##_MIN_PHYS, TAO_CAN_WRENCH_F##A##_MAX_PHYS));           \
  rw.t##a = g1_arm_wrench_t##a##_encode(                                                                    \
      clamp(w.torque_sensor_Nm[I], TAO_CAN_WRENCH_T##A##_MIN_PHYS, TAO_CAN_WRENCH_T##A##_MAX_PHYS));
    X(x, X, 0) X(y, Y, 1) X(z, Z, 2)
#undef X
    ASSERT_GE(tao_can_encode_wrench(&tx_ours, &w, &a), 0);
    g = canfd_frame{};
    generated_frame(G1_ARM_WRENCH_FRAME_ID, g1_arm_wrench_pack(g.data, &rw, sizeof(g.data)), &g);
    ASSERT_EQ(std::memcmp(&a, &g, sizeof(a)), 0) << "WRENCH frame " << n;
    frames += 3;
  }
  EXPECT_EQ(frames, 60000);
}

TEST(CanMsg, EstopHasTheHighestPriorityIdOfTheBus) {
  // CAN arbitration: the lowest ID wins. The firmware's e-stop must beat every other frame.
  for (int i = 0; i < TAO_CAN_NMSG; ++i) {
    if (i != TAO_CAN_IDX_ESTOP_FW) {
      EXPECT_LT(G1_ARM_ESTOP_FW_FRAME_ID, tao_can_msgs[i].frame_id) << tao_can_msgs[i].name;
    }
  }
}

TEST(CanMsg, RawValuesBeyondTheDbcRangeAreRejectedOnDecode) {
  // A genuine (CRC-valid) frame whose 20-bit position field holds 5.21 rad (> 5.2 rad): a sender bug,
  // not line noise. It must not reach the controller.
  Bus b;
  g1_arm_joint_state_t raw;
  g1_arm_joint_state_init(&raw);
  raw.q_j4 = 521000;  // 5.21 rad: representable in 20 bits (max 524287), beyond the 5.2 rad range
  canfd_frame f{};
  f.can_id = G1_ARM_JOINT_STATE_FRAME_ID;
  f.flags = CANFD_FDF | CANFD_BRS;
  f.len = static_cast<uint8_t>(g1_arm_joint_state_pack(f.data, &raw, sizeof(f.data)));
  ASSERT_EQ(tao_e2e_protect(&b.tx, &f), 0);
  tao_can_msg_t m{};
  m.index = -7;
  EXPECT_EQ(tao_can_decode(&b.rx, &f, &m), TAO_E2E_OUT_OF_RANGE);
  EXPECT_EQ(m.index, -7) << "output must stay untouched";
  EXPECT_EQ(b.rx.per_msg[TAO_CAN_IDX_JOINT_STATE].count[TAO_E2E_OUT_OF_RANGE], 1u);
  EXPECT_EQ(b.rx.per_msg[TAO_CAN_IDX_JOINT_STATE].count[TAO_E2E_OK], 0u);
}

// The word-wise pack/unpack (gen_words.py) the encoders and decoders use, against the cantools functions, for every
// message of the DBC: random structs (every bit of every member random, so values wider than their signal test
// the masking) give the same bytes, bytes beyond the frame's length untouched; random bytes give the same struct;
// a buffer shorter than the frame is refused by both.
TEST(CanMsg, TheWordCodecGivesTheCantoolsBytesAndStructsForEveryMessage) {
  ASSERT_EQ(sizeof(tao_can_words_oracle) / sizeof(tao_can_words_oracle[0]), static_cast<size_t>(TAO_CAN_NMSG));
  std::mt19937_64 rng(20261217);
  auto fill = [&](unsigned char *p, size_t n) {
    for (size_t i = 0; i < n; ++i) p[i] = static_cast<unsigned char>(rng());
  };
  for (const tao_can_words_oracle_t &m : tao_can_words_oracle) {
    ASSERT_LE(m.struct_size, 256u);
    for (int n = 0; n < 5000; ++n) {
      alignas(16) unsigned char raw[256];
      fill(raw, m.struct_size);
      uint8_t a[64], b[64];
      std::memset(a, 0xA5, sizeof(a));
      std::memset(b, 0xA5, sizeof(b));
      ASSERT_EQ(m.pack_words(a, raw, sizeof(a)), m.pack_cantools(b, raw, sizeof(b))) << m.name;
      ASSERT_EQ(std::memcmp(a, b, sizeof(a)), 0) << m.name << " pack, try " << n;

      uint8_t frame[64];
      fill(frame, sizeof(frame));
      alignas(16) unsigned char sa[256], sb[256];
      std::memset(sa, 0, sizeof(sa));
      std::memset(sb, 0, sizeof(sb));
      ASSERT_EQ(m.unpack_words(sa, frame, m.length), m.unpack_cantools(sb, frame, m.length)) << m.name;
      ASSERT_EQ(std::memcmp(sa, sb, m.struct_size), 0) << m.name << " unpack, try " << n;
    }
    alignas(16) unsigned char raw[256] = {0};
    uint8_t buf[64] = {0};
    EXPECT_EQ(m.pack_words(buf, raw, m.length - 1), -EINVAL) << m.name;
    EXPECT_EQ(m.unpack_words(raw, buf, m.length - 1), -EINVAL) << m.name;
    EXPECT_EQ(m.pack_cantools(buf, raw, m.length - 1), -EINVAL) << m.name;
  }
}

}  // namespace
