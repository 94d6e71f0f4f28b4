// Reference processing alone: polynomial densification, latency alignment, minimum-jerk transitions,
// continuity across chunk boundaries, the force blend, rejections.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <vector>

#include "tao/refproc.h"

namespace {

constexpr int kNJ = TAO_KIN_NJ;
constexpr int64_t kDtUs = 1000;        // 1 kHz
constexpr int32_t kFrameUs = 33333;    // 30 Hz frames
constexpr double kPi = 3.14159265358979323846;

tao_refproc_params_t Params() { return tao_refproc_params_t{267.0, 5, 0.1, 0.1, 0}; }  // "jump": the rule these tests were written for

struct Limits {
  double lo[kNJ], hi[kNJ];
  Limits() {
    for (int j = 0; j < kNJ; ++j) {
      lo[j] = -3.0;
      hi[j] = 3.0;
    }
  }
};

using Traj = std::function<double(int joint, double t)>;

tao_core_chunk_t MakeChunk(int64_t seq, int64_t t_obs_us, int frames, const Traj &q, double f_z) {
  tao_core_chunk_t c{};
  c.seq = seq;
  c.t_obs_us = t_obs_us;
  c.frame_period_us = kFrameUs;
  c.num_frames = frames;
  c.num_joints = kNJ;
  c.p_contact = 0.2;
  for (int k = 0; k < frames; ++k) {
    const double t = static_cast<double>(t_obs_us + static_cast<int64_t>(k) * kFrameUs) * 1e-6;
    for (int j = 0; j < kNJ; ++j) c.q_target[k][j] = q(j, t);
    c.wrench_d[k][2] = f_z;
  }
  return c;
}

Traj Cubic() {
  return [](int j, double t) { return 0.1 * j + 0.3 * t - 0.2 * t * t + 0.05 * t * t * t; };
}

TEST(RefProc, CubicChunkIsReproducedExactlyAfterTheTransition) {
  tao_refproc_state_t s;
  const tao_refproc_params_t p = Params();
  ASSERT_EQ(tao_refproc_init(&s, &p, 0.001), 0);
  const Limits lim;
  double q0[kNJ] = {0};
  for (int j = 0; j < kNJ; ++j) q0[j] = Cubic()(j, 1.0);
  tao_refproc_hold(&s, q0);
  const int64_t t_now = 1000000;
  tao_core_chunk_t c = MakeChunk(1, t_now, 30, Cubic(), 0.0);
  ASSERT_EQ(tao_refproc_offer(&s, &c, t_now, lim.lo, lim.hi), TAO_REFPROC_ACCEPTED);
  ASSERT_EQ(tao_refproc_resume(&s, t_now), 0);
  for (int64_t t = t_now + 150000; t < t_now + 900000; t += kDtUs) {
    double q[kNJ], qd[kNJ], f[6];
    tao_refproc_eval(&s, t, q, qd, f);
    const double ts = static_cast<double>(t) * 1e-6;
    for (int j = 0; j < kNJ; ++j) {
      // degree 5 fits a cubic exactly and cubic Hermite reproduces it: only rounding (1e-9 rad)
      EXPECT_NEAR(q[j], Cubic()(j, ts), 1e-9) << t;
      EXPECT_NEAR(qd[j], 0.3 - 0.4 * ts + 0.15 * ts * ts, 1e-7) << t;
    }
  }
}

TEST(RefProc, LatencyAlignmentSkipsTheFramesAlreadyInThePast) {
  tao_refproc_state_t s;
  const tao_refproc_params_t p = Params();
  ASSERT_EQ(tao_refproc_init(&s, &p, 0.001), 0);
  const Limits lim;
  const Traj line = [](int j, double t) { return 0.05 * j + 0.4 * t; };
  double q0[kNJ];
  for (int j = 0; j < kNJ; ++j) q0[j] = line(j, 2.0);
  tao_refproc_hold(&s, q0);
  for (int64_t latency_us : {0, 20000, 100000, 250000}) {
    ASSERT_EQ(tao_refproc_init(&s, &p, 0.001), 0);
    tao_refproc_hold(&s, q0);
    const int64_t t_now = 2000000, t_obs = t_now - latency_us;
    tao_core_chunk_t c = MakeChunk(1, t_obs, 16, line, 0.0);
    ASSERT_EQ(tao_refproc_offer(&s, &c, t_now, lim.lo, lim.hi), TAO_REFPROC_ACCEPTED);
    int expected = 0;  // frames with t_obs + k P < t_now, counted one by one
    for (int k = 0; k < 16; ++k) expected += t_obs + static_cast<int64_t>(k) * kFrameUs < t_now;
    EXPECT_EQ(s.frames_skipped, expected) << latency_us;
    ASSERT_EQ(tao_refproc_resume(&s, t_now), 0);
    // after the transition, q_pos(t) is the chunk's trajectory at t itself, not shifted by the latency
    const int64_t t_check = t_now + 150000;
    double q[kNJ], qd[kNJ], f[6];
    tao_refproc_eval(&s, t_check, q, qd, f);
    for (int j = 0; j < kNJ; ++j) EXPECT_NEAR(q[j], line(j, static_cast<double>(t_check) * 1e-6), 1e-9);
  }
  // every frame in the past: rejected as late, nothing changes
  ASSERT_EQ(tao_refproc_init(&s, &p, 0.001), 0);
  tao_core_chunk_t late = MakeChunk(1, 2000000 - 16 * kFrameUs, 16, line, 0.0);
  EXPECT_EQ(tao_refproc_offer(&s, &late, 2000000, lim.lo, lim.hi), TAO_REFPROC_REJECT_LATE);
  EXPECT_EQ(s.last_seq, -1);
}

// Policy-like chunks every 200 ms from a smooth motion, each offset by a different error: the reference must
// stay continuous in position and velocity, with bounded acceleration, across every chunk boundary.
TEST(RefProc, PositionVelocityAccelerationStayContinuousAcrossChunkBoundaries) {
  tao_refproc_state_t s;
  const tao_refproc_params_t p = Params();
  ASSERT_EQ(tao_refproc_init(&s, &p, 0.001), 0);
  const Limits lim;
  const double A = 0.5, w = 2 * kPi * 0.5, err = 0.02;  // [rad], [rad/s], per-chunk error [rad]
  auto motion = [&](int j, double t) { return A * std::sin(w * t + 0.3 * j); };
  double q0[kNJ];
  for (int j = 0; j < kNJ; ++j) q0[j] = motion(j, 0.0);
  tao_refproc_hold(&s, q0);
  std::vector<std::vector<double>> q_log, qd_log;
  const int64_t t0 = 0;
  for (int64_t t = t0; t < 3000000; t += kDtUs) {
    if ((t - t0) % 200000 == 0) {
      const int64_t n = (t - t0) / 200000;
      const double off = (n % 2 ? 1.0 : -1.0) * err;
      const int64_t t_obs = t - 120000;  // 120 ms inference latency
      tao_core_chunk_t c = MakeChunk(n + 1, t_obs < 0 ? 0 : t_obs, 30,
                                [&](int j, double tt) { return motion(j, tt) + off; }, 0.0);
      ASSERT_EQ(tao_refproc_offer(&s, &c, t, lim.lo, lim.hi), TAO_REFPROC_ACCEPTED) << t;
      if (n == 0) {
        ASSERT_EQ(tao_refproc_resume(&s, t), 0);
      }
    }
    double q[kNJ], qd[kNJ], f[6];
    tao_refproc_eval(&s, t, q, qd, f);
    q_log.emplace_back(q, q + kNJ);
    qd_log.emplace_back(qd, qd + kNJ);
  }
  // Bounds from the motion and the transition (jump 2 err over T = 0.1 s, minimum jerk):
  //   velocity   <= A w + 1.875 * 2 err / T
  //   accel.     <= A w^2 + 5.774 * 2 err / T^2, plus the Hermite interpolation error between 267 Hz samples,
  //                 jerk * T_grid with jerk <= 60 * 2 err / T^3 (so x1.5 margin covers it and the first hold)
  const double T = 0.1, dt = 0.001, jump = 2 * err;
  const double v_bound = A * w + 1.875 * jump / T;
  const double a_bound = 1.5 * (A * w * w + 5.774 * jump / (T * T) + 60 * jump / (T * T * T) / 267.0);
  double v_max = 0, a_max = 0;
  for (size_t k = 1; k < q_log.size(); ++k)
    for (int j = 0; j < kNJ; ++j) {
      const double v = (q_log[k][static_cast<size_t>(j)] - q_log[k - 1][static_cast<size_t>(j)]) / dt;
      const double a = (qd_log[k][static_cast<size_t>(j)] - qd_log[k - 1][static_cast<size_t>(j)]) / dt;
      v_max = std::max(v_max, std::fabs(v));
      a_max = std::max(a_max, std::fabs(a));
      // the reported velocity is the derivative of the reported position (to the cycle's curvature)
      EXPECT_NEAR(v, 0.5 * (qd_log[k][static_cast<size_t>(j)] + qd_log[k - 1][static_cast<size_t>(j)]),
                  a_bound * dt);
    }
  EXPECT_LE(v_max, v_bound);
  EXPECT_LE(a_max, a_bound);
  EXPECT_GT(a_max, 0.1 * a_bound);  // the test sees real transitions, not a flat line
}

TEST(RefProc, ForceBlendStartsAtTheForceInExecutionAndEndsOnTheNewChunk) {
  tao_refproc_state_t s;
  const tao_refproc_params_t p = Params();
  ASSERT_EQ(tao_refproc_init(&s, &p, 0.001), 0);
  const Limits lim;
  const Traj flat = [](int, double) { return 0.1; };
  double q0[kNJ] = {0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1};
  tao_refproc_hold(&s, q0);
  tao_core_chunk_t c1 = MakeChunk(1, 0, 30, flat, 5.0);
  ASSERT_EQ(tao_refproc_offer(&s, &c1, 0, lim.lo, lim.hi), TAO_REFPROC_ACCEPTED);
  double q[kNJ], qd[kNJ], f[6], f_prev = 0.0;
  tao_refproc_eval(&s, 0, q, qd, f);
  EXPECT_EQ(f[2], 0.0);  // the first chunk blends in from zero
  for (int64_t t = 0; t < 300000; t += kDtUs) tao_refproc_eval(&s, t, q, qd, f);
  EXPECT_NEAR(f[2], 5.0, 1e-12);
  // halfway through a blend of c2, c3 arrives: its blend starts at the blended value in execution
  tao_core_chunk_t c2 = MakeChunk(2, 250000, 30, flat, 15.0);
  const int64_t t2 = 300000;
  tao_refproc_eval(&s, t2, q, qd, f);
  f_prev = f[2];
  ASSERT_EQ(tao_refproc_offer(&s, &c2, t2, lim.lo, lim.hi), TAO_REFPROC_ACCEPTED);
  tao_refproc_eval(&s, t2, q, qd, f);
  EXPECT_NEAR(f[2], f_prev, 1e-12);
  double last = f[2];
  for (int64_t t = t2; t < t2 + 50000; t += kDtUs) {
    tao_refproc_eval(&s, t, q, qd, f);
    EXPECT_GE(f[2], last - 1e-12);  // monotone from 5 towards 15
    last = f[2];
  }
  const double f_mid = f[2];
  EXPECT_GT(f_mid, 5.5);
  EXPECT_LT(f_mid, 14.5);
  tao_core_chunk_t c3 = MakeChunk(3, 300000, 30, flat, -3.0);
  const int64_t t3 = t2 + 50000;
  tao_refproc_eval(&s, t3, q, qd, f);
  f_prev = f[2];
  ASSERT_EQ(tao_refproc_offer(&s, &c3, t3, lim.lo, lim.hi), TAO_REFPROC_ACCEPTED);
  tao_refproc_eval(&s, t3, q, qd, f);
  EXPECT_NEAR(f[2], f_prev, 1e-12);
  for (int64_t t = t3; t <= t3 + 100000; t += kDtUs) tao_refproc_eval(&s, t, q, qd, f);
  EXPECT_NEAR(f[2], -3.0, 1e-12);  // after force_blend_time: the new chunk alone
}

TEST(RefProc, InvalidOrOutOfOrderChunksAreRejectedAndChangeNothing) {
  tao_refproc_state_t s;
  const tao_refproc_params_t p = Params();
  ASSERT_EQ(tao_refproc_init(&s, &p, 0.001), 0);
  const Limits lim;
  const Traj flat = [](int, double) { return 0.2; };
  tao_core_chunk_t good = MakeChunk(5, 100000, 20, flat, 1.0);
  ASSERT_EQ(tao_refproc_offer(&s, &good, 100000, lim.lo, lim.hi), TAO_REFPROC_ACCEPTED);
  const tao_refproc_state_t before = s;
  auto expect_reject = [&](tao_core_chunk_t c, int64_t t, tao_refproc_result_t why) {
    EXPECT_EQ(tao_refproc_offer(&s, &c, t, lim.lo, lim.hi), why);
    EXPECT_EQ(0, std::memcmp(&s, &before, sizeof(s)));
  };
  tao_core_chunk_t c = MakeChunk(6, 120000, 20, flat, 1.0);
  c.q_target[3][2] = NAN;
  expect_reject(c, 130000, TAO_REFPROC_REJECT_INVALID);
  c = MakeChunk(6, 120000, 20, flat, 1.0);
  c.wrench_d[0][1] = INFINITY;
  expect_reject(c, 130000, TAO_REFPROC_REJECT_INVALID);
  c = MakeChunk(6, 120000, 20, flat, 1.0);
  c.q_target[0][0] = 3.5;  // beyond the joint limit
  expect_reject(c, 130000, TAO_REFPROC_REJECT_INVALID);
  c = MakeChunk(6, 120000, 20, flat, 1.0);
  c.num_joints = 6;
  expect_reject(c, 130000, TAO_REFPROC_REJECT_INVALID);
  c.num_joints = kNJ;
  c.num_frames = 65;
  expect_reject(c, 130000, TAO_REFPROC_REJECT_INVALID);
  c.num_frames = 0;
  expect_reject(c, 130000, TAO_REFPROC_REJECT_INVALID);
  c = MakeChunk(6, 120000, 20, flat, 1.0);
  c.frame_period_us = 0;
  expect_reject(c, 130000, TAO_REFPROC_REJECT_INVALID);
  c = MakeChunk(6, 120000, 20, flat, 1.0);
  c.p_contact = 1.5;
  expect_reject(c, 130000, TAO_REFPROC_REJECT_INVALID);
  expect_reject(MakeChunk(5, 120000, 20, flat, 1.0), 130000, TAO_REFPROC_REJECT_ORDER);  // repeated seq
  expect_reject(MakeChunk(7, 90000, 20, flat, 1.0), 130000, TAO_REFPROC_REJECT_ORDER);   // t_obs backwards
  expect_reject(MakeChunk(7, 140000, 20, flat, 1.0), 130000, TAO_REFPROC_REJECT_ORDER);  // from the future
}

TEST(RefProc, QuinticTransitionMeetsBothEndStates) {
  double c[6];
  const double T = 0.25;
  tao_quintic_coef(0.1, -0.4, 2.0, 0.7, 0.3, -1.0, T, c);
  auto at = [&](double tau, int d) {
    double v = 0;
    for (int i = d; i < 6; ++i) {
      double f = 1;
      for (int k = 0; k < d; ++k) f *= i - k;
      v += f * c[i] * std::pow(tau, i - d);
    }
    return v / std::pow(T, d);
  };
  EXPECT_NEAR(at(0, 0), 0.1, 1e-14);
  EXPECT_NEAR(at(0, 1), -0.4, 1e-13);
  EXPECT_NEAR(at(0, 2), 2.0, 1e-12);
  EXPECT_NEAR(at(1, 0), 0.7, 1e-13);
  EXPECT_NEAR(at(1, 1), 0.3, 1e-12);
  EXPECT_NEAR(at(1, 2), -1.0, 1e-10);
}

// Fast, legal chunk streams are followed, not stretched (issue 13): chunks every 200 ms of 30 frames at 30 Hz,
// observed 50 ms before they arrive, sampling sines within the config's limits (2 rad/s, 20 rad/s^2). Once the start
// from rest has caught up (third chunk), the reference stays within `tol` of the motion the chunks sample:
//   0.5 rad at 0.5 Hz (1.57 rad/s, the case; before: 0.27 rad off): 3 mrad, no transition stretched;
//   0.3 rad at 1 Hz (1.88 rad/s, 11.8 rad/s^2): 6 mrad, transitions at most 1.5 x transition_time (the degree-5 fit
//   of one full period leaves state jumps between chunks that use up the 6 % of velocity headroom).
// Faster content (two periods of a sine in one 1 s chunk) is beyond what a degree-5 fit of the chunk represents.
TEST(RefProc, FastLegalSinesAreFollowedWithoutStretchingTheTransitions) {
  struct Case { double amp, hz, tol, T_factor; };
  for (const Case cs : {Case{0.5, 0.5, 3e-3, 1.0}, Case{0.3, 1.0, 6e-3, 1.5}}) {
    tao_refproc_state_t s;
    tao_refproc_params_t p = Params();
    p.transition_peaks = 1;
    ASSERT_EQ(tao_refproc_init(&s, &p, 0.001), 0);
    double qd_max[kNJ], qdd_max[kNJ];
    for (int j = 0; j < kNJ; ++j) {
      qd_max[j] = 2.0;
      qdd_max[j] = 20.0;
    }
    tao_refproc_set_limits(&s, qd_max, qdd_max);
    const Limits lim;
    const double w = 2 * kPi * cs.hz;
    ASSERT_LE(cs.amp * w, 1.9);
    ASSERT_LE(cs.amp * w * w, 12.0);
    auto motion = [&](int j, double t) { return cs.amp * std::sin(w * t + 0.4 * j); };
    double q0[kNJ];
    for (int j = 0; j < kNJ; ++j) q0[j] = motion(j, 0.05);
    tao_refproc_hold(&s, q0);
    double err_max = 0.0, T_max = 0.0;
    for (int64_t t = 50000; t < 4000000; t += kDtUs) {
      if ((t - 50000) % 200000 == 0) {
        const int64_t n = (t - 50000) / 200000;
        tao_core_chunk_t c = MakeChunk(n + 1, t - 50000, 30, motion, 0.0);
        ASSERT_EQ(tao_refproc_offer(&s, &c, t, lim.lo, lim.hi), TAO_REFPROC_ACCEPTED) << t;
        if (n == 0) {
          ASSERT_EQ(tao_refproc_resume(&s, t), 0);
        }
        if (n >= 3) T_max = std::max(T_max, s.last_transition_T);  // from rest, and the catch-up after it: may stretch
      }
      double q[kNJ], qd[kNJ], f[6];
      tao_refproc_eval(&s, t, q, qd, f);
      if (t < 650000) continue;  // from rest at 50 ms, caught up by the third chunk
      for (int j = 0; j < kNJ; ++j) err_max = std::max(err_max, std::fabs(q[j] - motion(j, t * 1e-6)));
    }
    EXPECT_LE(err_max, cs.tol) << cs.amp << " rad at " << cs.hz << " Hz";
    EXPECT_LE(T_max, cs.T_factor * p.transition_time) << "transitions stretched at " << cs.hz << " Hz";
  }
}

// A jump the limits cannot take in transition_time is stretched until they can: a chunk 0.6 rad away from the
// hold needs 1.875 * 0.6 / 2 = 0.56 s at qd_max = 2 rad/s; the reference then never exceeds qd_max or qdd_max.
TEST(RefProc, AJumpBeyondTheLimitsIsStretchedUntilItFits) {
  for (int32_t peaks : {0, 1}) {  // both rules
  tao_refproc_state_t s;
  tao_refproc_params_t p = Params();
  p.transition_peaks = peaks;
  ASSERT_EQ(tao_refproc_init(&s, &p, 0.001), 0);
  double qd_max[kNJ], qdd_max[kNJ], q0[kNJ] = {0};
  for (int j = 0; j < kNJ; ++j) {
    qd_max[j] = 2.0;
    qdd_max[j] = 20.0;
  }
  tao_refproc_set_limits(&s, qd_max, qdd_max);
  tao_refproc_hold(&s, q0);
  const Limits lim;
  tao_core_chunk_t c = MakeChunk(1, 0, 60, [](int j, double) { return j == 3 ? 0.6 : 0.0; }, 0.0);
  ASSERT_EQ(tao_refproc_offer(&s, &c, 0, lim.lo, lim.hi), TAO_REFPROC_ACCEPTED);
  ASSERT_EQ(tao_refproc_resume(&s, 0), 0);
  EXPECT_GE(s.last_transition_T, 1.875 * 0.6 / 2.0);
  double v_max = 0, a_max = 0, qd_prev = 0;
  for (int64_t t = 0; t < 1500000; t += kDtUs) {
    double q[kNJ], qd[kNJ], f[6];
    tao_refproc_eval(&s, t, q, qd, f);
    v_max = std::max(v_max, std::fabs(qd[3]));
    a_max = std::max(a_max, std::fabs(qd[3] - qd_prev) / 1e-3);
    qd_prev = qd[3];
    if (t == 1499000) {
      EXPECT_NEAR(q[3], 0.6, 1e-9);
    }
  }
  EXPECT_LE(v_max, 2.0) << peaks;
  EXPECT_LE(a_max, 20.0 * 1.1) << peaks;  // 10 %: the Hermite interpolation between the 267 Hz grid samples
  }
}

}  // namespace
