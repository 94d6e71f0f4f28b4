// The gripper stream alone (tao/gripper.h): start at the measured opening, follow the chunk's column on its
// timeline (linear between frames), clamp and rate-limit, hold out of RUN, refuse a column beyond the gripper.
#include <gtest/gtest.h>

#include <cmath>

#include "tao/gripper.h"
#include "tao/refproc.h"

namespace {

constexpr double kDt = 0.001;
constexpr int32_t kFrameUs = 33333;
// The G1 gripper's figures as the kinematics table has them (urdf/tools/gripper.urdf): 0.10 m, 2 x 0.1 m/s.
const tao_gripper_params_t kG1 = {0.10, 0.2};

tao_core_chunk_t Column(int64_t t_obs_us, std::initializer_list<double> frames) {
  tao_core_chunk_t c{};
  c.t_obs_us = t_obs_us;
  c.frame_period_us = kFrameUs;
  c.num_frames = static_cast<int32_t>(frames.size());
  c.num_joints = TAO_KIN_NJ;
  int k = 0;
  for (double g : frames) c.gripper[k++] = g;
  return c;
}

TEST(Gripper, NoCommandBeforeAMeasuredOpeningThenItStartsThere) {
  tao_gripper_state_t s;
  tao_gripper_init(&s, &kG1, kDt);
  EXPECT_EQ(tao_gripper_step(&s, 0, 1), TAO_GRIPPER_NONE);
  tao_gripper_start(&s, NAN);  // not a start
  EXPECT_EQ(tao_gripper_step(&s, 1000, 1), TAO_GRIPPER_NONE);
  tao_gripper_start(&s, 0.0312);
  EXPECT_EQ(tao_gripper_step(&s, 2000, 1), TAO_GRIPPER_HOLD);  // no column yet: hold where the fingers are
  EXPECT_EQ(s.cmd, 0.0312);
  tao_gripper_start(&s, 0.08);  // only the first start counts
  EXPECT_EQ(tao_gripper_step(&s, 3000, 1), TAO_GRIPPER_HOLD);
  EXPECT_EQ(s.cmd, 0.0312);
}

TEST(Gripper, AStepInTheColumnBecomesARampAtTheRateLimit) {
  tao_gripper_state_t s;
  tao_gripper_init(&s, &kG1, kDt);
  tao_gripper_start(&s, 0.0);
  const tao_core_chunk_t c = Column(0, {0.09, 0.09, 0.09});
  ASSERT_EQ(tao_gripper_check(&s, &c), 0);
  tao_gripper_offer(&s, &c);
  int limited = 0;
  for (int k = 1; k <= 600; ++k) {
    const double before = s.cmd;
    ASSERT_EQ(tao_gripper_step(&s, k * 1000, 1), TAO_GRIPPER_FOLLOW);
    EXPECT_LE(s.cmd - before, 0.2 * kDt + 1e-15);
    limited += s.limited;
  }
  EXPECT_NEAR(limited, 450, 1);  // 0.09 m at 0.2 mm per cycle (the last step may land within rounding)
  EXPECT_EQ(s.cmd, 0.09);
  EXPECT_EQ(s.ref, 0.09);
}

TEST(Gripper, TheColumnIsInterpolatedOnTheChunksTimeline) {
  const tao_gripper_params_t fast = {0.10, 100.0};  // no rate limit in the way
  tao_gripper_state_t s;
  tao_gripper_init(&s, &fast, kDt);
  tao_gripper_start(&s, 0.02);
  const int64_t t_obs = 5'000'000;
  const tao_core_chunk_t c = Column(t_obs, {0.02, 0.05, 0.08});
  tao_gripper_offer(&s, &c);
  tao_gripper_step(&s, t_obs - 10'000, 1);
  EXPECT_EQ(s.cmd, 0.02);  // before frame 0: frame 0
  tao_gripper_step(&s, t_obs + kFrameUs / 2, 1);
  EXPECT_NEAR(s.cmd, 0.035, 1e-6);  // half-way between frames 0 and 1 (the period's odd microsecond: 1e-6)
  tao_gripper_step(&s, t_obs + 3 * kFrameUs, 1);
  EXPECT_EQ(s.cmd, 0.08);  // after the last frame: the last
}

TEST(Gripper, OutOfRunTheCommandHoldsItsLastValue) {
  tao_gripper_state_t s;
  tao_gripper_init(&s, &kG1, kDt);
  tao_gripper_start(&s, 0.09);
  const tao_core_chunk_t close = Column(0, {0.0, 0.0});
  tao_gripper_offer(&s, &close);
  for (int k = 1; k <= 100; ++k) tao_gripper_step(&s, k * 1000, 1);
  const double closing = s.cmd;
  EXPECT_NEAR(closing, 0.09 - 100 * 0.2 * kDt, 1e-12);
  for (int k = 101; k <= 300; ++k) EXPECT_EQ(tao_gripper_step(&s, k * 1000, 0), TAO_GRIPPER_HOLD);
  EXPECT_EQ(s.cmd, closing);  // a held object stays held, an open gripper stays open
  EXPECT_EQ(s.ref, closing);
}

TEST(Gripper, AColumnBeyondThisGripperIsRefusedAndAToolWithoutOneOnlyFormChecks) {
  tao_gripper_state_t s;
  tao_gripper_init(&s, &kG1, kDt);
  const tao_core_chunk_t wide = Column(0, {0.05, 0.1000001}), full = Column(0, {0.05, 0.1}), other = Column(0, {0.15});
  EXPECT_EQ(tao_gripper_check(&s, &wide), -1);
  EXPECT_EQ(tao_gripper_check(&s, &full), 0);
  const tao_gripper_params_t none = {0.0, 0.0};
  tao_gripper_init(&s, &none, kDt);
  EXPECT_EQ(tao_gripper_check(&s, &other), 0);
  tao_gripper_start(&s, 0.0);
  tao_gripper_offer(&s, &other);
  tao_gripper_step(&s, 1000, 1);
  EXPECT_EQ(s.cmd, 0.0);  // clamped to the (absent) gripper's range
}

TEST(Gripper, TheFormCheckRefusesANonFiniteOrOutOfRangeColumn) {
  tao_core_chunk_t c = Column(0, {0.01, 0.02});
  c.frame_period_us = kFrameUs;
  EXPECT_EQ(tao_core_chunk_check(&c), TAO_CORE_CHUNK_OK);
  c.gripper[1] = NAN;
  EXPECT_EQ(tao_core_chunk_check(&c), TAO_CORE_CHUNK_BAD_NONFINITE);
  c.gripper[1] = -1e-9;
  EXPECT_EQ(tao_core_chunk_check(&c), TAO_CORE_CHUNK_BAD_RANGE);
  c.gripper[1] = 20.0;  // mm for m
  EXPECT_EQ(tao_core_chunk_check(&c), TAO_CORE_CHUNK_BAD_RANGE);
  c.gripper[1] = 0.02;
  c.gripper[2] = NAN;  // beyond num_frames: not part of the chunk
  EXPECT_EQ(tao_core_chunk_check(&c), TAO_CORE_CHUNK_OK);
}

}  // namespace
