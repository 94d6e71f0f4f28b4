// F/T compensation alone: gravity of a known tool at random orientations, moving the moment to the TCP,
// the Butterworth filter's DC gain and cutoff, re-zero against drift.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "tao/kin_math.h"  // tao_so3_exp for random orientations
#include "tao/ftcomp.h"

namespace {

constexpr double kDt = 0.001;
constexpr double kPi = 3.14159265358979323846;

tao_ftcomp_params_t Params() {
  tao_ftcomp_params_t p{};
  const double bias[6] = {3.0, -2.0, 15.0, 0.1, -0.2, 0.05};
  for (int i = 0; i < 6; ++i) p.bias_sensor[i] = bias[i];
  p.tool_mass = 0.65;
  p.tool_com_sensor[0] = 0.01;
  p.tool_com_sensor[1] = -0.02;
  p.tool_com_sensor[2] = 0.062;
  p.gravity_base[2] = -9.81;
  p.lpf_cutoff_hz = 30.0;
  p.rezero_samples = 100;
  return p;
}

void Mat(const double R[9], const double v[3], double o[3]) {
  for (int i = 0; i < 3; ++i) o[i] = R[3 * i] * v[0] + R[3 * i + 1] * v[1] + R[3 * i + 2] * v[2];
}
void MatT(const double R[9], const double v[3], double o[3]) {
  for (int i = 0; i < 3; ++i) o[i] = R[i] * v[0] + R[3 + i] * v[1] + R[6 + i] * v[2];
}
void Cross(const double a[3], const double b[3], double o[3]) {
  o[0] = a[1] * b[2] - a[2] * b[1];
  o[1] = a[2] * b[0] - a[0] * b[2];
  o[2] = a[0] * b[1] - a[1] * b[0];
}

// What an ideal sensor at pose T reads for the tool's weight plus an external force f_base at point p_base,
// computed in the base frame (a different route than the implementation, which works in sensor axes).
void SensorReading(const tao_ftcomp_params_t &p, const tao_pose_t &T, const double f_ext_base[3],
                   const double p_ext_base[3], double w[6]) {
  double com_base[3], r_com[3], weight[3], f_total[3], tau_base[3], tmp[3], r_ext[3];
  Mat(T.R, p.tool_com_sensor, r_com);  // CoM offset in base axes
  for (int i = 0; i < 3; ++i) {
    com_base[i] = T.p[i] + r_com[i];
    weight[i] = p.tool_mass * p.gravity_base[i];
    f_total[i] = weight[i] + f_ext_base[i];
    r_ext[i] = p_ext_base[i] - T.p[i];
  }
  (void)com_base;
  Cross(r_com, weight, tau_base);
  Cross(r_ext, f_ext_base, tmp);
  for (int i = 0; i < 3; ++i) tau_base[i] += tmp[i];
  MatT(T.R, f_total, w);
  MatT(T.R, tau_base, w + 3);
  for (int i = 0; i < 6; ++i) w[i] += p.bias_sensor[i];
}

tao_pose_t RandomPose(std::mt19937_64 &rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> a(0.0, kPi);
  double axis[3] = {n(rng), n(rng), n(rng)};
  const double na = std::sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]), th = a(rng);
  const double w[3] = {axis[0] / na * th, axis[1] / na * th, axis[2] / na * th};
  tao_pose_t T{};
  tao_so3_exp(w, T.R);
  T.p[0] = 0.3 * n(rng);
  T.p[1] = 0.3 * n(rng);
  T.p[2] = 1.0 + 0.3 * n(rng);
  return T;
}

TEST(FtComp, KnownToolCompensatesToZeroAtHundredRandomOrientations) {
  const tao_ftcomp_params_t p = Params();
  std::mt19937_64 rng(2024);
  const double none[3] = {0, 0, 0};
  for (int t = 0; t < 100; ++t) {
    const tao_pose_t T = RandomPose(rng);
    double raw[6], comp[6];
    SensorReading(p, T, none, T.p, raw);
    tao_ftcomp_compensate_sensor(&p, p.bias_sensor, raw, T.R, comp);
    // no noise: only rounding of ~10 N terms remains (1e-9 is 1e-10 relative)
    for (int i = 0; i < 6; ++i) EXPECT_NEAR(comp[i], 0.0, 1e-9) << "orientation " << t << " axis " << i;
  }
}

TEST(FtComp, ExternalForceAtTheToolCentrePointIsRecoveredThereInBaseAxes) {
  const tao_ftcomp_params_t p = Params();
  std::mt19937_64 rng(99);
  std::normal_distribution<double> n(0.0, 10.0);
  for (int t = 0; t < 100; ++t) {
    const tao_pose_t T = RandomPose(rng);
    double tcp_off[3] = {0.0, 0.0, 0.15}, tcp[3];
    Mat(T.R, tcp_off, tcp);
    for (int i = 0; i < 3; ++i) tcp[i] += T.p[i];
    const double f[3] = {n(rng), n(rng), n(rng)};
    double raw[6], comp[6], ctrl[6];
    SensorReading(p, T, f, tcp, raw);
    tao_ftcomp_compensate_sensor(&p, p.bias_sensor, raw, T.R, comp);
    tao_ftcomp_sensor_to_ctrl(&T, tcp, comp, ctrl);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(ctrl[i], f[i], 1e-9);
    for (int i = 3; i < 6; ++i) EXPECT_NEAR(ctrl[i], 0.0, 1e-9);  // a force through the TCP has no moment there
  }
}

TEST(FtComp, ButterworthHasUnitDcGainAndMinus3dBAtTheCutoff) {
  tao_ftcomp_params_t p = Params();
  p.tool_mass = 0.0;
  for (double &b : p.bias_sensor) b = 0.0;
  tao_pose_t T{};
  T.R[0] = T.R[4] = T.R[8] = 1.0;
  const double tcp[3] = {0, 0, 0};
  // DC: a step settles to the input; no start transient (the filter starts in steady state)
  tao_ftcomp_state_t s;
  ASSERT_EQ(tao_ftcomp_init(&s, &p, kDt), 0);
  double raw[6] = {5, 0, 0, 0, 0, 0}, out[6];
  tao_ftcomp_step(&s, raw, &T, tcp, out);
  EXPECT_NEAR(out[0], 5.0, 1e-12);
  raw[0] = 10.0;
  for (int k = 0; k < 500; ++k) tao_ftcomp_step(&s, raw, &T, tcp, out);
  EXPECT_NEAR(out[0], 10.0, 1e-9);
  // a sine at f_c: amplitude 1/sqrt(2) (bilinear transform pre-warped at f_c; 1 % for the amplitude estimate)
  ASSERT_EQ(tao_ftcomp_init(&s, &p, kDt), 0);
  double peak = 0.0;
  for (int k = 0; k < 4000; ++k) {
    raw[0] = std::sin(2 * kPi * 30.0 * k * kDt);
    tao_ftcomp_step(&s, raw, &T, tcp, out);
    if (k > 2000) peak = std::max(peak, std::fabs(out[0]));
  }
  EXPECT_NEAR(peak, 1.0 / std::sqrt(2.0), 0.01);
}

TEST(FtComp, ReZeroCapturesTheDriftedBiasAtTheCurrentOrientation) {
  const tao_ftcomp_params_t p = Params();
  tao_ftcomp_state_t s;
  ASSERT_EQ(tao_ftcomp_init(&s, &p, kDt), 0);
  std::mt19937_64 rng(5);
  const tao_pose_t T = RandomPose(rng);
  tao_ftcomp_params_t drifted = p;
  const double drift[6] = {25.0, -12.0, 30.0, 0.8, -0.5, 0.3};  // "tens of newtons over a session"
  for (int i = 0; i < 6; ++i) drifted.bias_sensor[i] += drift[i];
  const double none[3] = {0, 0, 0};
  double raw[6], out[6];
  SensorReading(drifted, T, none, T.p, raw);
  for (int k = 0; k < 300; ++k) tao_ftcomp_step(&s, raw, &T, T.p, out);
  EXPECT_GT(std::fabs(out[0]) + std::fabs(out[1]) + std::fabs(out[2]), 20.0);
  tao_ftcomp_request_rezero(&s);
  for (int k = 0; k < 100; ++k) tao_ftcomp_step(&s, raw, &T, T.p, out);
  EXPECT_FALSE(s.rezero_active);
  EXPECT_EQ(s.rezero_done, 1u);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(s.bias_sensor[i], drifted.bias_sensor[i], 1e-9);
  for (int k = 0; k < 500; ++k) tao_ftcomp_step(&s, raw, &T, T.p, out);  // the filter settles on the new bias
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(out[i], 0.0, 1e-6);
}

TEST(FtComp, InvalidParametersAreRejected) {
  tao_ftcomp_state_t s;
  tao_ftcomp_params_t p = Params();
  p.lpf_cutoff_hz = 500.0;  // >= 0.4 / dt: the bilinear map degenerates near Nyquist
  EXPECT_EQ(tao_ftcomp_init(&s, &p, kDt), -1);
  p = Params();
  p.rezero_samples = 0;
  EXPECT_EQ(tao_ftcomp_init(&s, &p, kDt), -1);
  p = Params();
  p.tool_mass = NAN;
  EXPECT_EQ(tao_ftcomp_init(&s, &p, kDt), -1);
}

}  // namespace
