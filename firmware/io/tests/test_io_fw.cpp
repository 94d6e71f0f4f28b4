// The firmware's glue to the core: the replay field table names every byte of the core's output, the
// recorded input maps onto the core's input field for field, and the core mode maps onto the bus mode.
#include <gtest/gtest.h>

#include <cstring>

#include "tao/io_loop.h"
#include "tao/io_replay_fields.h"

TEST(IoFw, ReplayFieldTableCoversTheWholeCoreOutput) {
  // Only alignment padding may be uncovered: 4 bytes after each odd run of 4-byte fields before an 8-byte one
  // (fault_count[15] | tel, tel.rezero_active | T_tool, tel.gains_result | gains_seq, robot_stopped | the end).
  EXPECT_LE(io_replay_uncovered_bytes(), 16u) << "a field was added to tao_core_output_t: add it to io_replay_fields.c";
}

TEST(IoFw, ADivergenceIsNamedByFieldAndElement) {
  tao_core_output_t a, b;
  std::memset(&a, 0, sizeof a);
  std::memset(&b, 0, sizeof b);
  b.q_cmd[3] = 0.5;
  char field[96], va[64], vb[64];
  io_replay_describe_diff(reinterpret_cast<unsigned char *>(&a), reinterpret_cast<unsigned char *>(&b), sizeof a,
                          field, sizeof field, va, vb, sizeof va);
  EXPECT_STREQ(field, "q_cmd[3]");
  EXPECT_EQ(std::strncmp(vb, "0.5 ", 4), 0) << vb;
  b = a;
  b.tel.wrench_d[2] = -1.0;
  io_replay_describe_diff(reinterpret_cast<unsigned char *>(&a), reinterpret_cast<unsigned char *>(&b), sizeof a,
                          field, sizeof field, va, vb, sizeof va);
  EXPECT_STREQ(field, "tel.wrench_d[2]");
}

TEST(IoFw, TheRecordedInputBecomesTheCoreInputFieldForField) {
  io_rec_input_t r;
  std::memset(&r, 0, sizeof r);
  r.cycle = 42;
  r.feedback_fresh = 1;
  r.commands = TAO_CMD_ENABLE | TAO_CMD_REZERO;
  for (int j = 0; j < TAO_KIN_NJ; ++j) {
    r.q[j] = 0.1 * j;
    r.qd[j] = -0.01 * j;
    r.tau[j] = j;
  }
  for (int j = 0; j < 6; ++j) r.wrench_raw[j] = 10.0 + j;
  static tao_core_chunk_t chunk;  // only its address matters here
  tao_core_input_t in;
  fw_input_from_rec(&r, 42000, &chunk, nullptr, &in);
  EXPECT_EQ(in.cycle, 42);
  EXPECT_EQ(in.t_us, 42000);
  EXPECT_EQ(in.joints.num_joints, TAO_CORE_NJ);
  EXPECT_EQ(std::memcmp(in.joints.q, r.q, sizeof r.q), 0);
  EXPECT_EQ(std::memcmp(in.joints.qd, r.qd, sizeof r.qd), 0);
  EXPECT_EQ(std::memcmp(in.wrench_raw, r.wrench_raw, sizeof r.wrench_raw), 0);
  EXPECT_EQ(in.feedback_fresh, 1);
  EXPECT_EQ(in.commands, static_cast<uint32_t>(TAO_CMD_ENABLE | TAO_CMD_REZERO));
  EXPECT_EQ(in.chunk, &chunk);
}

// CMD_MODE says what the numbers in the frame do: INIT disabled, RUN position; HOLD and FAULT position while q_cmd
// still decelerates, HOLD once it stands.
TEST(IoFw, CmdModeMatchesWhatTheCommandDoes) {
  tao_core_output_t out;
  std::memset(&out, 0, sizeof out);
  out.mode = TAO_MODE_INIT;
  EXPECT_EQ(fw_can_mode(&out), TAO_CAN_MODE_DISABLED);
  out.mode = TAO_MODE_RUN;
  EXPECT_EQ(fw_can_mode(&out), TAO_CAN_MODE_POSITION);
  for (int mode : {TAO_MODE_HOLD, TAO_MODE_FAULT}) {
    out.mode = mode;
    out.qd_cmd[3] = 0.0;
    EXPECT_EQ(fw_can_mode(&out), TAO_CAN_MODE_HOLD);
    out.qd_cmd[3] = -1e-9;  // still braking
    EXPECT_EQ(fw_can_mode(&out), TAO_CAN_MODE_POSITION);
  }
}

// The robot's reports as recorded (joint_status) -> the core's tao_robot_t: every joint status and report bit,
// and an unknown bit is a fault, never ignored.
TEST(IoFw, RobotReportsReachTheCore) {
  EXPECT_EQ(fw_robot_from_rec(0), 0u);
  EXPECT_EQ(fw_robot_from_rec(TAO_CAN_JOINT_AT_LIMIT << 12), 0u);
  EXPECT_EQ(fw_robot_from_rec(TAO_CAN_JOINT_FAULT << 4), (uint32_t)TAO_ROBOT_FAULT);
  EXPECT_EQ(fw_robot_from_rec(TAO_CAN_JOINT_DISABLED << 0), (uint32_t)TAO_ROBOT_DISABLED);
  EXPECT_EQ(fw_robot_from_rec((int32_t)IO_ROBOT_ESTOP), (uint32_t)TAO_ROBOT_ESTOP);
  EXPECT_EQ(fw_robot_from_rec((int32_t)IO_ROBOT_FAULT), (uint32_t)TAO_ROBOT_FAULT);
  EXPECT_EQ(fw_robot_from_rec((int32_t)IO_ROBOT_FT_FAULT), (uint32_t)TAO_ROBOT_FT_FAULT);
  EXPECT_EQ(fw_robot_from_rec((int32_t)IO_ROBOT_LINK_LOST), (uint32_t)TAO_ROBOT_LINK_LOST);
  EXPECT_EQ(fw_robot_from_rec((int32_t)IO_ROBOT_SYNC_GAP), (uint32_t)TAO_ROBOT_SYNC_GAP);
  EXPECT_EQ(fw_robot_from_rec(1 << 14), (uint32_t)TAO_ROBOT_FAULT);
  EXPECT_EQ(fw_robot_from_rec(1 << 25), (uint32_t)TAO_ROBOT_FAULT);
}
