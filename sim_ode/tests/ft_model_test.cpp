// The two F/T models (model.hpp FtModel) on one motion with every load the sensor sees: approach in free
// space, press the compliant pad, slide on it (friction at its limit), lift off, swing fast in free space.
// The Newton-Euler reading (the default, no constraint rows) must equal the ODE fixed joint's feedback.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "sim_test_util.hpp"
#include "tao/sim/sim.hpp"

namespace tao::sim {
namespace {

// Joint offset that moves the sensor origin by dx [m] (world), from a finite-difference position Jacobian
// of the URDF's forward kinematics at q (least-norm solution). Joint 6 stays put: at the pressing pose it is
// 0.05 rad from its stop (1.74 rad), which a least-norm lift would drive it into.
std::vector<double> offset_for(const Model& m, const std::vector<double>& q, const Eigen::Vector3d& dx) {
  const size_t s = static_cast<size_t>(m.ft_sensor_link());
  Eigen::Matrix<double, 3, 7> J;
  for (int i = 0; i < 7; ++i) {
    if (i == 5) {
      J.col(i).setZero();
      continue;
    }
    std::vector<double> qp = q, qm = q;
    qp[static_cast<size_t>(i)] += 1e-6;
    qm[static_cast<size_t>(i)] -= 1e-6;
    J.col(i) = (m.fk(qp)[s].translation() - m.fk(qm)[s].translation()) / 2e-6;
  }
  const Eigen::Matrix<double, 7, 1> dq = J.transpose() * (J * J.transpose()).ldlt().solve(dx);
  return std::vector<double>(dq.data(), dq.data() + 7);
}

double smooth(double u) {  // 0 -> 1 with zero slope at both ends
  u = std::clamp(u, 0.0, 1.0);
  return 0.5 - 0.5 * std::cos(M_PI * u);
}

struct Trace {
  std::vector<Wrench> w;
  std::vector<bool> contact;
};

Trace run(FtModel model) {
  SceneSpec sc = test::load("compliant_surface.toml");
  std::string err;
  sc.ft = FtSensorParams{};
  sc.robot.ft_model = model;
  sc.duration_s = 1e9;
  Sim probe;
  EXPECT_TRUE(probe.init(sc, 1, &err)) << err;
  const std::vector<double> q_press = sc.robot.q0;  // the pad's top 5 mm into the eraser: ~10 N
  const std::vector<double> d_up = offset_for(probe.model(), q_press, Eigen::Vector3d(0, 0, 0.02));
  const std::vector<double> d_side = offset_for(probe.model(), q_press, Eigen::Vector3d(0.03, 0, 0));
  auto q_at = [&](int k) {
    // 0-0.3 s lifted 20 mm, 0.3-0.8 s down onto the pad, 0.8-1.4 s slide 30 mm, 1.4-1.8 s up 60 mm,
    // 1.8-2.6 s swing the shoulder and the wrist at 2 Hz (free-space inertial loads on the tool).
    const double t = k * sc.dt_control;
    const double up = 1.0 - smooth((t - 0.3) / 0.5) + 3.0 * smooth((t - 1.4) / 0.4);
    const double side = smooth((t - 0.8) / 0.6);
    std::vector<double> q(7);
    for (size_t i = 0; i < 7; ++i) q[i] = q_press[i] + up * d_up[i] + side * d_side[i];
    if (t > 1.8) {
      const double a = smooth((t - 1.8) / 0.2) * std::sin(2 * M_PI * 2.0 * (t - 1.8));
      q[0] += 0.15 * a;
      q[5] += 0.4 * a;
      q[6] += 0.6 * a;
    }
    return q;
  };
  sc.robot.q0 = q_at(0);
  Sim s;
  EXPECT_TRUE(s.init(sc, 1, &err)) << err;
  Trace r;
  for (int k = 0; k < 2600; ++k) {
    const Command c = test::hold_at(q_at(k));
    s.step(&c, false);
    r.w.push_back(s.wrench_true());
    r.contact.push_back(s.objects()[0].in_contact);
  }
  EXPECT_EQ(s.faults(), 0u);
  return r;
}

TEST(FtModel, TheNewtonEulerReadingEqualsTheFixedJointFeedbackThroughContactAndFastMotion) {
  const Trace ne = run(FtModel::kNewtonEuler);
  const Trace jf = run(FtModel::kJointFeedback);
  ASSERT_EQ(ne.w.size(), jf.w.size());
  double f_peak = 0, t_peak = 0, f_err = 0, t_err = 0, f_err_contact = 0;
  int contact_periods = 0;
  for (size_t k = 0; k < ne.w.size(); ++k) {
    const Eigen::Map<const Eigen::Vector3d> fn(ne.w[k].data()), tn(ne.w[k].data() + 3);
    const Eigen::Map<const Eigen::Vector3d> fj(jf.w[k].data()), tj(jf.w[k].data() + 3);
    if (k >= 100) {  // the peaks of the motion, not of the first periods' settling (bodies placed by FK)
      f_peak = std::max(f_peak, fj.norm());
      t_peak = std::max(t_peak, tj.norm());
    }
    f_err = std::max(f_err, (fn - fj).norm());
    t_err = std::max(t_err, (tn - tj).norm());
    if (jf.contact[k]) {
      ++contact_periods;
      f_err_contact = std::max(f_err_contact, (fn - fj).norm());
    }
  }
  std::printf("F/T models over %zu periods (%d in contact): peak |f| %.3f N, |tau| %.4f N m; "
              "worst difference %.3g N (in contact %.3g N), %.3g N m\n",
              ne.w.size(), contact_periods, f_peak, t_peak, f_err, f_err_contact, t_err);
  // The run must really load the sensor in every way: contact well beyond the tool weight (2.55 N).
  ASSERT_GT(contact_periods, 800);
  ASSERT_GT(f_peak, 8.0);
  // Tolerances: see the note printed above and the comment in model.hpp. The two worlds are not identical:
  // the fixed joint is a soft constraint (ERP/CFM), so the tool lags link 7 by its constraint error, and the
  // trajectories drift apart by that much. 1 % of the peak force and torque bounds what that can explain;
  // a wrong sign, frame, lever arm or a missing term (gravity, contact, inertia) is the size of the term itself.
  EXPECT_LT(f_err, 0.01 * f_peak);
  EXPECT_LT(t_err, 0.01 * t_peak);
}

}  // namespace
}  // namespace tao::sim
