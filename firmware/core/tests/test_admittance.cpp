// The admittance law alone (no kinematics): closed-form step responses, stability, saturation, SO(3) maps.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <random>
#include <vector>

#include "tao/admittance.h"
#include "tao/kin_math.h"

namespace {

constexpr double kDt = 0.001;  // [s] the 1 kHz loop
constexpr double kPi = 3.14159265358979323846;

tao_admittance_params_t Params(double M, double D, double K) {
  tao_admittance_params_t p{};
  for (int i = 0; i < 6; ++i) {
    p.M[i] = M;
    p.D[i] = D;
    p.K[i] = K;
    p.selection[i] = 1;
    p.vel_max[i] = 100.0;    // effectively unsaturated
    p.offset_max[i] = 100.0;
  }
  p.k_track = 0.0;
  return p;
}

// Analytic unit-step response of x'' + 2 z w x' + w^2 x = w^2 (underdamped), x(0) = x'(0) = 0.
double StepResponse(double zeta, double wn, double t) {
  const double wd = wn * std::sqrt(1.0 - zeta * zeta);
  return 1.0 - std::exp(-zeta * wn * t) * (std::cos(wd * t) + zeta / std::sqrt(1.0 - zeta * zeta) * std::sin(wd * t));
}

// Last time |x/x_ss - 1| > band on a sampled response.
double SettlingTime(const std::vector<double> &x, double x_ss, double dt, double band) {
  for (size_t i = x.size(); i-- > 0;)
    if (std::fabs(x[i] / x_ss - 1.0) > band) return static_cast<double>(i + 1) * dt;
  return 0.0;
}

class AdmittanceStep : public ::testing::TestWithParam<double> {};

TEST_P(AdmittanceStep, TranslationStepMatchesClosedFormSteadyStateOvershootAndSettling) {
  const double zeta = GetParam();
  const double M = 2.0, K = 200.0;  // omega_n = 10 rad/s: the anchor stiffness range of the config
  const double wn = std::sqrt(K / M);
  const double D = tao_admittance_damping_from_ratio(M, K, zeta);
  tao_admittance_params_t p = Params(M, D, K);
  tao_admittance_state_t s;
  ASSERT_EQ(tao_admittance_init(&s, &p, kDt), 0);
  const double F_ext[6] = {0, 0, 12.0, 0, 0, 0}, F_d[6] = {0, 0, 2.0, 0, 0, 0};
  const double e_ss = (F_ext[2] - F_d[2]) / K;
  const int n = 8000;  // 8 s >> 4/(zeta wn) for zeta >= 0.2
  std::vector<double> z(n), z_ref(n);
  double peak = 0.0, t_peak = 0.0;
  for (int k = 0; k < n; ++k) {
    tao_admittance_step(&s, F_ext, F_d);
    z[static_cast<size_t>(k)] = s.e[2];
    z_ref[static_cast<size_t>(k)] = e_ss * StepResponse(zeta, wn, (k + 1) * kDt);
    if (s.e[2] > peak) {
      peak = s.e[2];
      t_peak = (k + 1) * kDt;
    }
    EXPECT_EQ(s.e[0], 0.0);  // decoupled axes: no force, no motion
  }
  // steady state (F_ext - F_d)/K within 0.5 %
  EXPECT_NEAR(z.back(), e_ss, 0.005 * e_ss);
  // overshoot exp(-pi zeta / sqrt(1 - zeta^2)) and peak time pi/omega_d within 2 %
  const double os_expected = std::exp(-kPi * zeta / std::sqrt(1.0 - zeta * zeta));
  EXPECT_NEAR(peak / e_ss - 1.0, os_expected, 0.02 * os_expected);
  EXPECT_NEAR(t_peak, kPi / (wn * std::sqrt(1.0 - zeta * zeta)), 0.02 * t_peak);
  // 2 % settling time of the discrete law vs the continuous closed form, within 2 %
  const double ts = SettlingTime(z, e_ss, kDt, 0.02), ts_ref = SettlingTime(z_ref, e_ss, kDt, 0.02);
  EXPECT_NEAR(ts, ts_ref, 0.02 * ts_ref);
}

INSTANTIATE_TEST_SUITE_P(DampingRatios, AdmittanceStep, ::testing::Values(0.2, 0.4, 0.7));

TEST(Admittance, ZeroStiffnessGivesSteadyVelocityForceOverDamping) {
  const double M = 2.0, D = 40.0;  // time constant M/D = 50 ms
  tao_admittance_params_t p = Params(M, D, 0.0);
  tao_admittance_state_t s;
  ASSERT_EQ(tao_admittance_init(&s, &p, kDt), 0);
  const double F_ext[6] = {8.0, 0, 0, 0, 0, 0}, F_d[6] = {0};
  for (int k = 0; k < 1000; ++k) tao_admittance_step(&s, F_ext, F_d);  // 20 time constants
  EXPECT_NEAR(s.e_dot[0], 8.0 / D, 0.005 * 8.0 / D);
  const double e1 = s.e[0];
  tao_admittance_step(&s, F_ext, F_d);
  EXPECT_NEAR((s.e[0] - e1) / kDt, 8.0 / D, 0.005 * 8.0 / D);  // the offset keeps ramping: no anchor
}

TEST(Admittance, TorqueStepRotatesAboutTheTorqueAxisWithItsSign) {
  tao_admittance_params_t p = Params(0.05, 1.0, 5.0);
  tao_admittance_state_t s;
  ASSERT_EQ(tao_admittance_init(&s, &p, kDt), 0);
  const double F_d[6] = {0};
  for (int axis = 0; axis < 3; ++axis)
    for (double sign : {1.0, -1.0}) {
      const double zero[6] = {0};
      tao_admittance_reset(&s, zero, zero);
      double F_ext[6] = {0};
      F_ext[3 + axis] = 0.5 * sign;  // [Nm] about a base axis
      for (int k = 0; k < 3000; ++k) tao_admittance_step(&s, F_ext, F_d);
      // reference pose: some rotation; the target is exp(e) R_d, so R_target R_d^T rotates about the torque
      tao_pose_t T_d{}, T_t{};
      const double w_d[3] = {0.3, -0.2, 0.5};
      tao_so3_exp(w_d, T_d.R);
      tao_admittance_target_pose(&T_d, s.e, &T_t);
      double err[6];
      tao_pose_error(&T_t, &T_d, err);
      EXPECT_NEAR(err[3 + axis], sign * 0.5 / 5.0, 0.005 * 0.1);  // steady angle tau/K within 0.5 %
      for (int o = 0; o < 3; ++o) {
        if (o != axis) {
          EXPECT_NEAR(err[3 + o], 0.0, 1e-12);
        }
      }
      for (int o = 0; o < 3; ++o) EXPECT_EQ(err[o], 0.0);  // no translation from a torque
    }
}

// Spectral radius of the 2x2 discrete transition matrix.
double SpectralRadius(const double A[4]) {
  const double tr = A[0] + A[3], det = A[0] * A[3] - A[1] * A[2];
  const std::complex<double> disc = std::sqrt(std::complex<double>(tr * tr - 4.0 * det, 0.0));
  return std::max(std::abs((tr + disc) / 2.0), std::abs((tr - disc) / 2.0));
}

TEST(Admittance, DiscretizationIsStableForAnyPositiveMassDampingStiffness) {
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> log10u(-4.0, 6.0);  // 1e-4 .. 1e6: far beyond omega_n dt = 1
  for (int trial = 0; trial < 2000; ++trial) {
    const double M = std::pow(10.0, log10u(rng)), D = std::pow(10.0, log10u(rng)), K = std::pow(10.0, log10u(rng));
    tao_admittance_params_t p = Params(M, D, K);
    tao_admittance_state_t s;
    ASSERT_EQ(tao_admittance_init(&s, &p, kDt), 0);
    // strictly inside the unit circle (Tustin maps Re < 0 into |z| < 1); 1e-12 absorbs rounding
    EXPECT_LT(SpectralRadius(s.Ad[0]), 1.0 + 1e-12) << "M=" << M << " D=" << D << " K=" << K;
    const double e0[6] = {0.01, 0, 0, 0, 0, 0}, v0[6] = {0};
    tao_admittance_reset(&s, e0, v0);
    const double zero[6] = {0};
    double peak = 0.0;
    for (int k = 0; k < 2000; ++k) {
      tao_admittance_step(&s, zero, zero);
      peak = std::max(peak, std::fabs(s.e[0]));
    }
    EXPECT_TRUE(std::isfinite(s.e[0]));
    // trapezoidal rule: the quadratic energy never grows, so |e| <= e0 (1e-9 relative for rounding)
    EXPECT_LE(peak, 0.01 * (1.0 + 1e-9)) << "free response grew";
  }
}

TEST(Admittance, SaturationClampsRateAndOffsetAndFlagsThem) {
  tao_admittance_params_t p = Params(1.0, 10.0, 0.0);
  p.vel_max[1] = 0.05;
  p.offset_max[1] = 0.02;
  tao_admittance_state_t s;
  ASSERT_EQ(tao_admittance_init(&s, &p, kDt), 0);
  const double F_ext[6] = {0, 50.0, 0, 0, 0, 0}, F_d[6] = {0};
  bool rate_seen = false;
  for (int k = 0; k < 2000; ++k) {
    tao_admittance_step(&s, F_ext, F_d);
    EXPECT_LE(std::fabs(s.e_dot[1]), 0.05);
    EXPECT_LE(std::fabs(s.e[1]), 0.02);
    rate_seen |= (s.saturated & (1u << 1)) != 0;
  }
  EXPECT_TRUE(rate_seen);
  EXPECT_TRUE(s.saturated & (1u << (8 + 1)));
  EXPECT_EQ(s.e_dot[1], 0.0);  // held at the bound, no wind-up
  // releasing the force: the offset returns at once (no integrator to unwind); K = 0 so it only stops
  const double none[6] = {0};
  tao_admittance_step(&s, none, none);
  EXPECT_LE(s.e[1], 0.02);
}

TEST(Admittance, DeselectedAxisFollowsTheReferenceRigidly) {
  tao_admittance_params_t p = Params(1.0, 10.0, 50.0);
  p.selection[2] = 0;
  tao_admittance_state_t s;
  ASSERT_EQ(tao_admittance_init(&s, &p, kDt), 0);
  const double e0[6] = {0.01, 0.01, 0.01, 0, 0, 0}, v0[6] = {0};
  tao_admittance_reset(&s, e0, v0);
  EXPECT_EQ(s.e[2], 0.0);
  const double F_ext[6] = {5, 5, 5, 0, 0, 0}, F_d[6] = {0};
  for (int k = 0; k < 100; ++k) tao_admittance_step(&s, F_ext, F_d);
  EXPECT_EQ(s.e[2], 0.0);
  EXPECT_GT(s.e[0], 0.01);
}

TEST(Admittance, HigherVirtualMassRespondsMoreSlowly) {
  double reach[2];
  for (int i = 0; i < 2; ++i) {
    tao_admittance_params_t p = Params(i == 0 ? 1.0 : 4.0, 20.0, 100.0);
    tao_admittance_state_t s;
    ASSERT_EQ(tao_admittance_init(&s, &p, kDt), 0);
    const double F_ext[6] = {10, 0, 0, 0, 0, 0}, F_d[6] = {0};
    for (int k = 0; k < 50; ++k) tao_admittance_step(&s, F_ext, F_d);
    reach[i] = s.e[0];
  }
  EXPECT_GT(reach[0], reach[1]);
}

TEST(Admittance, InvalidParametersAreRejected) {
  tao_admittance_state_t s;
  tao_admittance_params_t p = Params(1.0, 1.0, 1.0);
  p.M[3] = 0.0;
  EXPECT_EQ(tao_admittance_init(&s, &p, kDt), -1);
  p = Params(1.0, 1.0, 1.0);
  p.D[0] = NAN;
  EXPECT_EQ(tao_admittance_init(&s, &p, kDt), -1);
  p = Params(1.0, 1.0, -1.0);
  EXPECT_EQ(tao_admittance_init(&s, &p, kDt), -1);
}

TEST(So3, ExpAndLogAreInverseUpToPi) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> ang(0.0, kPi - 1e-7);
  for (int t = 0; t < 2000; ++t) {
    double a[3] = {n(rng), n(rng), n(rng)};
    const double na = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    double th = t < 100 ? kPi - std::pow(10.0, -1.0 - 0.05 * t) : (t < 200 ? std::pow(10.0, -(t - 100) * 0.1) : ang(rng));
    double w[3] = {a[0] / na * th, a[1] / na * th, a[2] / na * th}, R[9], w2[3];
    tao_so3_exp(w, R);
    // orthonormal to 1e-12
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        double d = R[3 * r] * R[3 * c] + R[3 * r + 1] * R[3 * c + 1] + R[3 * r + 2] * R[3 * c + 2];
        EXPECT_NEAR(d, r == c ? 1.0 : 0.0, 1e-12);
      }
    tao_so3_log(R, w2);
    // the log is ill-conditioned near pi (sin th -> 0): allow 1e-12/(pi - th) there, 1e-10 elsewhere
    const double tol = 1e-10 + 1e-12 / (kPi - th);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(w2[i], w[i], tol) << "theta=" << th;
  }
}

}  // namespace
