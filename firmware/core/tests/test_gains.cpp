// Online gain changes at the stage level (tao/gains.h): the ramp's shape and ends, and that applying new gains
// keeps the admittance's state and the gate's blend where they are.
#include <gtest/gtest.h>

#include <cmath>

#include "tao/admittance.h"
#include "tao/gains.h"
#include "tao/gate.h"

namespace {

constexpr double kDt = 0.001;  // [s]

tao_gain_set_t Set(double M, double D, double K, double eta, double blend) {
  tao_gain_set_t g{};
  for (int i = 0; i < 6; ++i) {
    g.M[i] = M;
    g.D[i] = D;
    g.K[i] = K;
  }
  g.eta = eta;
  g.blend_time = blend;
  return g;
}

tao_admittance_params_t AdmParams(const tao_gain_set_t &g) {
  tao_admittance_params_t p{};
  for (int i = 0; i < 6; ++i) {
    p.M[i] = g.M[i];
    p.D[i] = g.D[i];
    p.K[i] = g.K[i];
    p.selection[i] = 1;
    p.vel_max[i] = 100.0;
    p.offset_max[i] = 100.0;
  }
  return p;
}

TEST(Gains, RampFollowsTheQuinticSmoothstepAndEndsExactlyOnTheTarget) {
  const tao_gain_set_t a = Set(2.0, 150.0, 100.0, 0.5, 0.5), b = Set(1.0, 400.0, 300.0, 0.7, 0.2);
  tao_gains_state_t s;
  tao_gains_init(&s, &a);
  EXPECT_EQ(s.last_seq, -1);
  EXPECT_FALSE(tao_gains_advance(&s)) << "no ramp: nothing changes";
  tao_gains_start(&s, &b, 0.25, kDt, 7);  // 250 cycles
  EXPECT_EQ(s.last_seq, 7);
  double prev = s.now.D[2];
  double max_step = 0.0;
  int cycles = 0;
  while (tao_gains_advance(&s)) {
    ++cycles;
    const double sp = s.s;
    const double w = sp * sp * sp * (10.0 - 15.0 * sp + 6.0 * sp * sp);
    if (s.active) {
      EXPECT_NEAR(s.now.D[2], 150.0 + w * 250.0, 1e-9);
      EXPECT_NEAR(s.now.M[0], 2.0 - w * 1.0, 1e-12);
      EXPECT_NEAR(s.now.eta, 0.5 + w * 0.2, 1e-12);
    }
    EXPECT_GE(s.now.D[2], prev) << "monotone between the ends";
    max_step = std::fmax(max_step, s.now.D[2] - prev);
    prev = s.now.D[2];
  }
  EXPECT_NEAR(cycles, 250, 1);
  // The end is the requested value itself, bit for bit (no interpolation residue).
  EXPECT_EQ(s.now.D[2], 400.0);
  EXPECT_EQ(s.now.K[5], 300.0);
  EXPECT_EQ(s.now.blend_time, 0.2);
  // The steepest step of the smoothstep is 1.875 x the mean step (15/8 at s = 1/2).
  EXPECT_NEAR(max_step, 1.875 * 250.0 / 250.0, 0.02);
}

TEST(Gains, AChangeDuringARampStartsFromTheValuesInForce) {
  const tao_gain_set_t a = Set(2.0, 150.0, 100.0, 0.5, 0.5), b = Set(2.0, 450.0, 100.0, 0.5, 0.5),
                       c = Set(2.0, 50.0, 100.0, 0.5, 0.5);
  tao_gains_state_t s;
  tao_gains_init(&s, &a);
  tao_gains_start(&s, &b, 0.1, kDt, 1);
  for (int k = 0; k < 50; ++k) tao_gains_advance(&s);
  const double mid = s.now.D[0];
  EXPECT_GT(mid, 150.0);
  EXPECT_LT(mid, 450.0);
  tao_gains_start(&s, &c, 0.1, kDt, 2);
  EXPECT_EQ(s.from.D[0], mid);
  tao_gains_advance(&s);
  EXPECT_NEAR(s.now.D[0], mid, 1e-3 * (mid - 50.0)) << "the first cycle of the new ramp moves almost nothing";
}

TEST(Gains, ApplyKeepsTheAdmittanceStateAndMatchesAFreshDiscretization) {
  const tao_gain_set_t a = Set(2.0, 150.0, 100.0, 0.5, 0.5), b = Set(0.5, 600.0, 1000.0, 0.5, 0.5);
  tao_admittance_params_t pa = AdmParams(a), pb = AdmParams(b);
  tao_admittance_state_t s, fresh;
  ASSERT_EQ(tao_admittance_init(&s, &pa, kDt), 0);
  ASSERT_EQ(tao_admittance_init(&fresh, &pb, kDt), 0);
  const double F_ext[6] = {1, 2, 12, 0.1, 0.2, 0.3}, F_d[6] = {0, 0, 10, 0, 0, 0};
  for (int k = 0; k < 300; ++k) tao_admittance_step(&s, F_ext, F_d);
  double e[6], ed[6];
  for (int i = 0; i < 6; ++i) {
    e[i] = s.e[i];
    ed[i] = s.e_dot[i];
  }
  tao_gate_params_t gp = {0.5, 0.0, 0.5, TAO_GATE_RECOVERY_PAPER};
  tao_gate_state_t gate;
  ASSERT_EQ(tao_gate_init(&gate, &gp, kDt), 0);
  tao_gains_apply(&b, &s, &gate);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(s.e[i], e[i]) << "offset kept, axis " << i;
    EXPECT_EQ(s.e_dot[i], ed[i]) << "rate kept, axis " << i;
    for (int r = 0; r < 4; ++r) EXPECT_EQ(s.Ad[i][r], fresh.Ad[i][r]) << "the same discretization as init";
    for (int r = 0; r < 2; ++r) EXPECT_EQ(s.Bd[i][r], fresh.Bd[i][r]);
    EXPECT_EQ(s.p.M[i], 0.5);
  }
  // One step later the state has moved by one step of the new law, not jumped: |de| <= dt |e'| + O(dt^2).
  tao_admittance_step(&s, F_ext, F_d);
  for (int i = 0; i < 6; ++i) EXPECT_LT(std::fabs(s.e[i] - e[i]), kDt * (std::fabs(ed[i]) + 1.0)) << i;
}

TEST(Gains, ApplyKeepsARunningBlendAndChangesOnlyItsRate) {
  tao_gate_params_t gp = {0.5, 0.0, 0.5, TAO_GATE_RECOVERY_PAPER};
  tao_gate_state_t gate;
  ASSERT_EQ(tao_gate_init(&gate, &gp, kDt), 0);
  const double q_pos[TAO_KIN_NJ] = {0}, q_prev[TAO_KIN_NJ] = {0.1, 0, 0, 0, 0, 0, 0};
  double q_cmd[TAO_KIN_NJ];
  tao_gate_update(&gate, 1.0);
  tao_gate_contact(&gate);
  tao_gate_end_cycle(&gate);
  tao_gate_update(&gate, 0.0);  // contact ends: the blend starts with residual 0.1
  tao_gate_position(&gate, q_prev, q_pos, q_cmd);
  tao_gate_end_cycle(&gate);
  for (int k = 0; k < 100; ++k) {
    tao_gate_update(&gate, 0.0);
    tao_gate_position(&gate, q_prev, q_pos, q_cmd);
    tao_gate_end_cycle(&gate);
  }
  const double s_before = gate.s, dq_before = gate.dq[0];
  ASSERT_TRUE(gate.blending);
  tao_admittance_params_t pa = AdmParams(Set(2.0, 150.0, 100.0, 0.5, 0.5));
  tao_admittance_state_t adm;
  ASSERT_EQ(tao_admittance_init(&adm, &pa, kDt), 0);
  const tao_gain_set_t g = Set(2.0, 150.0, 100.0, 0.8, 0.25);
  tao_gains_apply(&g, &adm, &gate);
  EXPECT_EQ(gate.s, s_before);
  EXPECT_EQ(gate.dq[0], dq_before);
  EXPECT_TRUE(gate.blending);
  EXPECT_EQ(gate.p.eta, 0.8);
  EXPECT_DOUBLE_EQ(gate.ds, kDt / 0.25);
}

}  // namespace
