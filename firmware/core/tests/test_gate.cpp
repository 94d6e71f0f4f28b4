// Algorithm 1's gate and recovery alone: w(s), a scripted p_c trace, continuity, re-contact, hysteresis.
#include <gtest/gtest.h>

#include <cstring>

#include <cmath>
#include <vector>

#include "tao/gate.h"

namespace {

constexpr double kDt = 0.001;  // [s]
constexpr int kNJ = TAO_KIN_NJ;

TEST(GateW, ValuesAndDerivativesAtTheEnds) {
  EXPECT_EQ(tao_gate_w(0.0), 1.0);
  EXPECT_EQ(tao_gate_w(1.0), 0.0);
  EXPECT_EQ(tao_gate_w_d1(0.0), 0.0);
  EXPECT_EQ(tao_gate_w_d1(1.0), 0.0);
  EXPECT_EQ(tao_gate_w_d2(0.0), 0.0);
  EXPECT_EQ(tao_gate_w_d2(1.0), 0.0);
  EXPECT_DOUBLE_EQ(tao_gate_w(0.5), 0.5);                 // symmetric smoothstep
  EXPECT_DOUBLE_EQ(tao_gate_w_d1(0.5), -30.0 / 16.0);     // steepest point
  // derivatives against central differences inside (h = 1e-5: truncation ~1e-9, rounding ~1e-11)
  for (double s = 0.05; s < 1.0; s += 0.05) {
    const double h = 1e-5;
    EXPECT_NEAR(tao_gate_w_d1(s), (tao_gate_w(s + h) - tao_gate_w(s - h)) / (2 * h), 1e-8);
    EXPECT_NEAR(tao_gate_w_d2(s), (tao_gate_w_d1(s + h) - tao_gate_w_d1(s - h)) / (2 * h), 1e-6);
    // the closed form of the paper, term by term (terms up to 15: a few ulp of 15 is ~4e-15)
    EXPECT_NEAR(tao_gate_w(s), 1 - 10 * std::pow(s, 3) + 15 * std::pow(s, 4) - 6 * std::pow(s, 5), 1e-14);
  }
}

// A driver for the gate: the contact branch integrates a fixed joint velocity (a stand-in for the admittance
// output: the gate does not care where qd comes from), q_pos moves at a constant rate.
struct GateRun {
  std::vector<int> g;
  std::vector<std::vector<double>> q_cmd, q_pos;
  std::vector<int> blending;
  std::vector<double> s;
};

GateRun Drive(tao_gate_state_t *st, const std::vector<double> &p_c, double qd_adm, double qd_pos) {
  GateRun r;
  std::vector<double> q_cmd(kNJ, 0.0), q_pos(kNJ, 0.0);
  for (size_t k = 0; k < p_c.size(); ++k) {
    for (int j = 0; j < kNJ; ++j) q_pos[static_cast<size_t>(j)] += qd_pos * kDt;
    std::vector<double> out(kNJ);
    if (tao_gate_update(st, p_c[k])) {
      for (int j = 0; j < kNJ; ++j) out[static_cast<size_t>(j)] = q_cmd[static_cast<size_t>(j)] + kDt * qd_adm;
      tao_gate_contact(st);
    } else {
      tao_gate_position(st, q_cmd.data(), q_pos.data(), out.data());
    }
    tao_gate_end_cycle(st);
    q_cmd = out;
    r.g.push_back(st->g);
    r.q_cmd.push_back(q_cmd);
    r.q_pos.push_back(q_pos);
    r.blending.push_back(st->blending);
    r.s.push_back(st->s);
  }
  return r;
}

TEST(Gate, ReproducesAlgorithm1OnAScriptedContactTrace) {
  const tao_gate_params_t p = {0.6, 0.0, 0.2};  // eta, no hysteresis, 200-cycle blend
  tao_gate_state_t st;
  ASSERT_EQ(tao_gate_init(&st, &p, kDt), 0);
  std::vector<double> pc;
  for (int k = 0; k < 100; ++k) pc.push_back(0.1);   // free space
  for (int k = 0; k < 300; ++k) pc.push_back(0.95);  // contact
  pc.push_back(0.6);                                  // exactly eta: g = 1 (>=)
  for (int k = 0; k < 400; ++k) pc.push_back(0.59);  // contact ends: blend 200 cycles, then q_pos
  const double qd_adm = -0.05, qd_pos = 0.02;        // [rad/s]
  const GateRun r = Drive(&st, pc, qd_adm, qd_pos);
  for (size_t k = 0; k < pc.size(); ++k) ASSERT_EQ(r.g[k], pc[k] >= 0.6 ? 1 : 0) << k;
  // free space: q_cmd = q_pos exactly
  for (size_t k = 0; k < 100; ++k) EXPECT_EQ(r.q_cmd[k][0], r.q_pos[k][0]);
  // exit at cycle 401: dq = q_cmd_prev - q_pos, q_cmd = q_pos + w(s) dq with s = i dt / T
  const size_t exit = 401;
  const double dq = r.q_cmd[exit - 1][0] - r.q_pos[exit][0];
  ASSERT_GT(std::fabs(dq), 0.01);
  for (size_t i = 0; i < 200; ++i) {
    const size_t k = exit + i;
    EXPECT_TRUE(r.blending[k]) << i;
    EXPECT_NEAR(r.q_cmd[k][0], r.q_pos[k][0] + tao_gate_w(static_cast<double>(i) * kDt / 0.2) * dq, 1e-12) << i;
  }
  for (size_t k = exit + 201; k < pc.size(); ++k) {
    EXPECT_FALSE(r.blending[k]);
    EXPECT_EQ(r.q_cmd[k][0], r.q_pos[k][0]);
  }
  // continuity at entry and exit: the per-cycle step never exceeds v_max dt, where v_max bounds every branch:
  // |qd_adm|, |qd_pos| + max|w'| |dq| / T (max |w'| = 15/8)
  const double v_max = std::max(std::fabs(qd_adm), std::fabs(qd_pos) + 15.0 / 8.0 * std::fabs(dq) / 0.2);
  for (size_t k = 1; k < pc.size(); ++k)
    EXPECT_LE(std::fabs(r.q_cmd[k][0] - r.q_cmd[k - 1][0]), v_max * kDt * (1 + 1e-9)) << k;
}

TEST(Gate, ReContactCancelsTheBlendAndForceControlResumesAtOnce) {
  const tao_gate_params_t p = {0.5, 0.0, 0.3};
  tao_gate_state_t st;
  ASSERT_EQ(tao_gate_init(&st, &p, kDt), 0);
  std::vector<double> pc;
  for (int k = 0; k < 200; ++k) pc.push_back(0.9);
  for (int k = 0; k < 100; ++k) pc.push_back(0.1);  // blend runs (a third of it)
  for (int k = 0; k < 50; ++k) pc.push_back(0.9);   // re-contact
  const GateRun r = Drive(&st, pc, 0.1, 0.0);
  EXPECT_TRUE(r.blending[299]);
  EXPECT_GT(r.s[299], 0.3);
  EXPECT_LT(r.s[299], 0.4);
  for (size_t k = 300; k < 350; ++k) {
    EXPECT_FALSE(r.blending[k]) << k;
    // admittance integration from the command where the blend stood, not from q_pos
    EXPECT_NEAR(r.q_cmd[k][0] - r.q_cmd[k - 1][0], 0.1 * kDt, 1e-15);
  }
}

TEST(Gate, HysteresisIsOffByDefaultAndHoldsTheGateWhenSet) {
  tao_gate_state_t st;
  const tao_gate_params_t plain = {0.5, 0.0, 0.1};
  ASSERT_EQ(tao_gate_init(&st, &plain, kDt), 0);
  const GateRun a = Drive(&st, {0.6, 0.45, 0.6, 0.3}, 0.0, 0.0);
  EXPECT_EQ(a.g, (std::vector<int>{1, 0, 1, 0}));
  const tao_gate_params_t hyst = {0.5, 0.2, 0.1};
  ASSERT_EQ(tao_gate_init(&st, &hyst, kDt), 0);
  const GateRun b = Drive(&st, {0.45, 0.6, 0.45, 0.31, 0.29, 0.45}, 0.0, 0.0);
  EXPECT_EQ(b.g, (std::vector<int>{0, 1, 1, 1, 0, 0}));
}

TEST(Gate, ResetReturnsToTheStateAfterInit) {
  const tao_gate_params_t p = {0.5, 0.0, 0.3};
  tao_gate_state_t fresh, st;
  ASSERT_EQ(tao_gate_init(&fresh, &p, kDt), 0);
  st = fresh;
  std::vector<double> pc(100, 0.9);
  pc.insert(pc.end(), 20, 0.1);  // contact, then exit: a blend is running
  const GateRun r = Drive(&st, pc, 0.1, 0.0);
  ASSERT_TRUE(r.blending.back());
  tao_gate_reset(&st);
  EXPECT_EQ(std::memcmp(&st, &fresh, sizeof st), 0) << "no contact, no blend, s = 1, no residual";
}

TEST(Gate, InvalidParametersAreRejected) {
  tao_gate_state_t st;
  const tao_gate_params_t bad_eta = {1.5, 0.0, 0.1}, bad_h = {0.5, 0.5, 0.1}, bad_t = {0.5, 0.0, 0.0};
  EXPECT_EQ(tao_gate_init(&st, &bad_eta, kDt), -1);
  EXPECT_EQ(tao_gate_init(&st, &bad_h, kDt), -1);
  EXPECT_EQ(tao_gate_init(&st, &bad_t, kDt), -1);
}

}  // namespace
