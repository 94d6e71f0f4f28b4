// Algorithm 1's gate and recovery alone: w(s), a scripted p_c trace, continuity, re-contact, hysteresis.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <functional>
#include <string>

#include <cmath>
#include <vector>

#include "tao/gate.h"
#include "recovery_metrics.h"
#include "tao/safety.h"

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
  const tao_gate_params_t p = {0.6, 0.0, 0.2, TAO_GATE_RECOVERY_PAPER};  // eta, no hysteresis, 200-cycle blend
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
  // bit for bit: Algorithm 1's lines 13-16 from scratch, s updated toward 1 by dt / T each cycle
  double s = 0.0;
  for (size_t i = 0; i < 200; ++i) {
    const size_t k = exit + i;
    EXPECT_TRUE(r.blending[k]) << i;
    const double w = 1.0 - s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
    for (int j = 0; j < kNJ; ++j)
      EXPECT_EQ(r.q_cmd[k][static_cast<size_t>(j)], r.q_pos[k][static_cast<size_t>(j)] + w * dq) << i;
    EXPECT_NEAR(w, tao_gate_w(static_cast<double>(i) * kDt / 0.2), 1e-12) << i;
    s += kDt / 0.2;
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
  const tao_gate_params_t p = {0.5, 0.0, 0.3, TAO_GATE_RECOVERY_PAPER};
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
  const tao_gate_params_t plain = {0.5, 0.0, 0.1, TAO_GATE_RECOVERY_PAPER};
  ASSERT_EQ(tao_gate_init(&st, &plain, kDt), 0);
  const GateRun a = Drive(&st, {0.6, 0.45, 0.6, 0.3}, 0.0, 0.0);
  EXPECT_EQ(a.g, (std::vector<int>{1, 0, 1, 0}));
  const tao_gate_params_t hyst = {0.5, 0.2, 0.1, TAO_GATE_RECOVERY_PAPER};
  ASSERT_EQ(tao_gate_init(&st, &hyst, kDt), 0);
  const GateRun b = Drive(&st, {0.45, 0.6, 0.45, 0.31, 0.29, 0.45}, 0.0, 0.0);
  EXPECT_EQ(b.g, (std::vector<int>{0, 1, 1, 1, 0, 0}));
}

TEST(Gate, ResetReturnsToTheStateAfterInit) {
  const tao_gate_params_t p = {0.5, 0.0, 0.3, TAO_GATE_RECOVERY_PAPER};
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
  const tao_gate_params_t bad_eta = {1.5, 0.0, 0.1, TAO_GATE_RECOVERY_PAPER},
                          bad_h = {0.5, 0.5, 0.1, TAO_GATE_RECOVERY_PAPER},
                          bad_t = {0.5, 0.0, 0.0, TAO_GATE_RECOVERY_PAPER}, bad_rec = {0.5, 0.0, 0.1, 2};
  EXPECT_EQ(tao_gate_init(&st, &bad_eta, kDt), -1);
  EXPECT_EQ(tao_gate_init(&st, &bad_h, kDt), -1);
  EXPECT_EQ(tao_gate_init(&st, &bad_t, kDt), -1);
  EXPECT_EQ(tao_gate_init(&st, &bad_rec, kDt), -1);
}

}  // namespace

// ---------- the C2 recovery (tao/gate.h), driven with the real q_cmd limiter as in the core ----------

namespace c2 {

constexpr double kQdMax = 2.0, kQddMax = 20.0;  // config/default.toml's limits [rad/s], [rad/s^2]

tao_safety_params_t Limits() {
  tao_safety_params_t sp{};
  for (int j = 0; j < kNJ; ++j) {
    sp.q_min[j] = -3.09;
    sp.q_max[j] = 3.09;
    sp.qd_max[j] = kQdMax;
    sp.qdd_max[j] = kQddMax;
  }
  return sp;
}

struct Run {
  std::vector<std::vector<double>> q_cmd, q_pos;
  std::vector<uint32_t> limits;
  std::vector<int> blending;
  size_t exit = 0;          // first position-branch cycle after contact
  int n_planned = 0;        // planned recovery length [cycles]
  tao_gate_state_t at_exit; // the gate right after planning
};

// Like the core: gate -> contact stand-in (q_cmd_prev + dt qd_adm[k]) or position branch -> limiter -> track.
Run Drive(tao_gate_state_t *st, const std::vector<double> &p_c, const std::vector<std::vector<double>> &qd_adm,
          const std::function<double(int j, double t)> &q_ref, const double q0[kNJ]) {
  const tao_safety_params_t sp = Limits();
  Run r;
  std::vector<double> q_cmd(q0, q0 + kNJ), qd_cmd(kNJ, 0.0);
  for (size_t k = 0; k < p_c.size(); ++k) {
    const double t = static_cast<double>(k + 1) * kDt;
    std::vector<double> q_pos(kNJ), q_des(kNJ), q_new(kNJ);
    for (int j = 0; j < kNJ; ++j) q_pos[static_cast<size_t>(j)] = q_ref(j, t);
    if (tao_gate_update(st, p_c[k])) {
      for (int j = 0; j < kNJ; ++j)
        q_des[static_cast<size_t>(j)] = q_cmd[static_cast<size_t>(j)] + kDt * qd_adm[k][static_cast<size_t>(j)];
      tao_gate_contact(st);
    } else {
      const bool exiting = st->g_prev == 1;
      tao_gate_position(st, q_cmd.data(), q_pos.data(), q_des.data());
      if (exiting) {
        r.exit = k;
        r.n_planned = st->c2.n;
        r.at_exit = *st;
      }
    }
    tao_gate_end_cycle(st);
    r.limits.push_back(tao_safety_limit(&sp, kDt, q_cmd.data(), qd_cmd.data(), q_des.data(), q_new.data()));
    for (int j = 0; j < kNJ; ++j) {
      qd_cmd[static_cast<size_t>(j)] = (q_new[static_cast<size_t>(j)] - q_cmd[static_cast<size_t>(j)]) / kDt;
    }
    q_cmd = q_new;
    tao_gate_track(st, q_cmd.data(), q_pos.data());
    r.q_cmd.push_back(q_cmd);
    r.q_pos.push_back(q_pos);
    r.blending.push_back(st->blending);
  }
  return r;
}

tao_gate_state_t Gate(int32_t recovery, double blend_time = 0.5) {
  const tao_gate_params_t p = {0.5, 0.0, blend_time, recovery};
  tao_gate_state_t st;
  EXPECT_EQ(tao_gate_init(&st, &p, kDt), 0);
  const double qd[kNJ] = {kQdMax, kQdMax, kQdMax, kQdMax, kQdMax, kQdMax, kQdMax};
  const double qdd[kNJ] = {kQddMax, kQddMax, kQddMax, kQddMax, kQddMax, kQddMax, kQddMax};
  tao_gate_set_limits(&st, qd, qdd);
  return st;
}

// Sign changes of the error q_cmd - q_pos of joint j from cycle `from` on (exact zeros do not count).
int SignChanges(const Run &r, int j, size_t from) {
  int n = 0;
  double last = 0.0;
  for (size_t k = from; k < r.q_cmd.size(); ++k) {
    const double e = r.q_cmd[k][static_cast<size_t>(j)] - r.q_pos[k][static_cast<size_t>(j)];
    if (e != 0.0 && last != 0.0 && (e > 0) != (last > 0)) ++n;
    if (e != 0.0) last = e;
  }
  return n;
}

// A contact that walks the command away from a fixed reference at 0.6 rad/s (under the limits), then rests 0.1 s:
// the residual at the exit is `offset` on joint 0 (and fractions of it on the others), at rest.
struct OffsetCase {
  std::vector<double> p_c;
  std::vector<std::vector<double>> qd;
};
OffsetCase Offset(double offset) {
  OffsetCase c;
  const double v_peak = 0.6;  // [rad/s] v = v_peak sin^2(pi k / walk): integral v_peak walk dt / 2 = offset
  const int walk = static_cast<int>(std::ceil(2.0 * offset / (v_peak * kDt)));
  const double v_top = 2.0 * offset / (walk * kDt);
  for (int k = 0; k < walk + 100 + 4000; ++k) {
    c.p_c.push_back(k < walk + 100 ? 0.9 : 0.1);
    std::vector<double> qd(kNJ, 0.0);
    const double sn = std::sin(M_PI * k / walk);
    for (int j = 0; k < walk && j < kNJ; ++j) qd[static_cast<size_t>(j)] = v_top * sn * sn * (1.0 - 0.12 * j);
    c.qd.push_back(qd);
  }
  return c;
}

}  // namespace c2

// Large offsets (up to the joint range) end on the reference at the planned cycle, without the limiter and without
// a sign change of the error, and the plan is as long as the limits need (no longer): for a residual at rest on a
// reference at rest, T = max(blend_time, 1.875 |e0| / (0.9 qd_max), sqrt(5.774 |e0| / (0.9 qdd_max))).
TEST(GateC2, LargeOffsetsEndOnTheReferenceAtThePlannedTimeWithoutOvershoot) {
  const double q0[kNJ] = {-3.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0};
  auto ref = [&](int j, double) { return q0[j]; };
  for (double offset : {0.1, 0.53, 1.0, 1.66, 3.0, 6.0}) {
    SCOPED_TRACE("offset " + std::to_string(offset));
    const c2::OffsetCase oc = c2::Offset(offset);
    tao_gate_state_t st = c2::Gate(TAO_GATE_RECOVERY_C2);
    const c2::Run r = c2::Drive(&st, oc.p_c, oc.qd, ref, q0);
    ASSERT_GT(r.exit, 0u);
    const double e0 = r.q_cmd[r.exit - 1][0] - q0[0];
    ASSERT_NEAR(e0, offset, 1e-9 * offset) << "the walk ends at rest, on the offset";
    const double T_need =
        std::max({0.5, 1.875 * e0 / (0.9 * c2::kQdMax), std::sqrt(5.773503 * e0 / (0.9 * c2::kQddMax))});
    EXPECT_EQ(r.n_planned, static_cast<int>(std::ceil(T_need / kDt - 1e-9))) << "T = max(blend_time, the limits' need)";
    const size_t end = r.exit + static_cast<size_t>(r.n_planned) - 1;  // the planned last recovery cycle
    for (size_t k = r.exit; k < r.q_cmd.size(); ++k) {
      ASSERT_EQ(r.limits[k], 0u) << "the limiter shaped cycle " << k - r.exit << " of the recovery";
      ASSERT_EQ(r.blending[k], k < end ? 1 : 0) << k - r.exit;
      if (k < end) continue;
      for (int j = 0; j < kNJ; ++j)
        ASSERT_EQ(r.q_cmd[k][static_cast<size_t>(j)], r.q_pos[k][static_cast<size_t>(j)]) << "on the reference";
    }
    for (int j = 0; j < kNJ; ++j) EXPECT_EQ(c2::SignChanges(r, j, r.exit - 1), 0) << "joint " << j;
  }
}

// The same offset of 1.66 rad with Algorithm 1's recovery (the numbers): the limiter shapes it, it is far
// off at the end of the blend and oscillates. This is why the default is C2 (and shows the checks above can fail).
TEST(GateC2, ThePaperRecoveryMissesALargeOffsetAndOscillates) {
  const double q0[kNJ] = {-3.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0};
  auto ref = [&](int j, double) { return q0[j]; };
  const c2::OffsetCase oc = c2::Offset(1.66);
  tao_gate_state_t st = c2::Gate(TAO_GATE_RECOVERY_PAPER);
  const c2::Run r = c2::Drive(&st, oc.p_c, oc.qd, ref, q0);
  const size_t end = r.exit + 500;
  const double miss = std::fabs(r.q_cmd[end][0] - q0[0]);
  int limited = 0;
  for (size_t k = r.exit; k < r.limits.size(); ++k) limited += r.limits[k] != 0;
  RecordProperty("paper_miss_at_blend_end_rad", std::to_string(miss));
  RecordProperty("paper_sign_changes", std::to_string(c2::SignChanges(r, 0, r.exit)));
  EXPECT_GT(miss, 0.5);
  EXPECT_GT(c2::SignChanges(r, 0, r.exit), 3);
  EXPECT_GT(limited, 100);
}

// Contact ends while the command moves (and the reference moves the other way): the residual's first, second and
// third differences across the switch stay within the planned quintic's peaks (and what the command did before),
// the limiter never acts, and the recovery ends exactly on the moving reference at the planned cycle.
TEST(GateC2, ExitWhileMovingIsC2AcrossTheSwitchAndEndsOnTheMovingReference) {
  const double q0[kNJ] = {0.2, -0.6, 0.1, -1.2, 0.0, 0.4, 0.0};
  auto ref = [&](int j, double t) { return q0[j] - 0.5 * std::sin(t) * (j % 2 ? 1.0 : -0.7); };  // 0.5 rad/s
  std::vector<double> pc;
  std::vector<std::vector<double>> qd;
  for (int k = 0; k < 6000; ++k) {
    pc.push_back(k < 800 ? 0.9 : 0.1);
    // the stand-in slides along with the reference and drifts off it smoothly (as the admittance does in contact)
    const double t = (k + 1) * kDt, ramp = std::min(1.0, t / 0.3);
    std::vector<double> v(kNJ);
    for (int j = 0; j < kNJ; ++j)
      v[static_cast<size_t>(j)] = -0.5 * std::cos(t) * (j % 2 ? 1.0 : -0.7) +
                                  0.05 * ramp * (j % 3 == 0 ? 1.0 : -0.5) * (1.0 + 0.3 * std::sin(3 * t));
    qd.push_back(v);
  }
  for (int32_t mode : {TAO_GATE_RECOVERY_C2, TAO_GATE_RECOVERY_PAPER}) {
    SCOPED_TRACE(mode == TAO_GATE_RECOVERY_C2 ? "c2" : "paper");
    tao_gate_state_t st = c2::Gate(mode, 0.5);
    const c2::Run r = c2::Drive(&st, pc, qd, ref, q0);
    ASSERT_EQ(r.exit, 800u);
    double worst[4] = {0, 0, 0, 0};
    for (int j = 0; j < kNJ; ++j) {
      std::vector<double> e;
      for (size_t k = 0; k < r.q_cmd.size(); ++k)
        e.push_back(r.q_cmd[k][static_cast<size_t>(j)] - r.q_pos[k][static_cast<size_t>(j)]);
      taotest::RaiseExitRatios(e, r.exit, r.at_exit, j, kDt, worst);
    }
    RecordProperty(mode == TAO_GATE_RECOVERY_C2 ? "c2_ratio_d2" : "paper_ratio_d2", std::to_string(worst[2]));
    if (mode == TAO_GATE_RECOVERY_C2) {
      for (int m = 1; m <= 3; ++m) EXPECT_LE(worst[m], 1.02) << "difference " << m;
      for (size_t k = r.exit; k < r.limits.size(); ++k) ASSERT_EQ(r.limits[k], 0u) << k - r.exit;
      const size_t end = r.exit + static_cast<size_t>(r.n_planned) - 1;
      ASSERT_LT(end, r.q_cmd.size());
      RecordProperty("c2_recovery_s", std::to_string(r.n_planned * kDt));
      for (size_t k = end; k < r.q_cmd.size(); ++k) ASSERT_EQ(r.q_cmd[k][0], r.q_pos[k][0]) << k - r.exit;
      ASSERT_EQ(r.blending[end - 1], 1);
      ASSERT_EQ(r.blending[end], 0);
    } else {
      EXPECT_GT(worst[2], 5.0) << "Algorithm 1's hold of the last contact command is a jump in the second difference";
    }
  }
}

// A re-contact cancels the C2 recovery as it cancels the paper's, and the next exit plans afresh from the command.
TEST(GateC2, ReContactCancelsTheRecoveryAndTheNextExitPlansAfresh) {
  const double q0[kNJ] = {0, 0, 0, 0, 0, 0, 0};
  auto ref = [&](int, double) { return 0.0; };
  std::vector<double> pc;
  std::vector<std::vector<double>> qd;
  for (int k = 0; k < 2000; ++k) {
    pc.push_back(k < 300 || (k >= 500 && k < 700) ? 0.9 : 0.1);
    qd.push_back(std::vector<double>(kNJ, 0.1));
  }
  tao_gate_state_t st = c2::Gate(TAO_GATE_RECOVERY_C2);
  const c2::Run r = c2::Drive(&st, pc, qd, ref, q0);
  EXPECT_EQ(r.blending[499], 1) << "the first recovery still runs";
  EXPECT_EQ(r.blending[500], 0) << "cancelled by the re-contact";
  EXPECT_NEAR(r.q_cmd[560][0] - r.q_cmd[559][0], 0.1 * kDt, 1e-15) << "the contact integrates from where it stood";
  EXPECT_EQ(r.exit, 700u);
  EXPECT_NEAR(r.at_exit.c2.e0[0], r.q_cmd[699][0], 1e-15);
  for (size_t k = 700; k < r.limits.size(); ++k) ASSERT_EQ(r.limits[k], 0u);
  EXPECT_EQ(r.q_cmd.back()[0], 0.0);
}
