// Kinematics benchmark: ns per call of FK + Jacobian and of one DLS velocity-IK step, over >= 1e6 calls on the
// right arm with the gripper (tool frame), beside Pinocchio's C++ on the same chain (the composed URDF reduced
// to that arm) and the same configurations, in the same run. Prints p50 / p99 / p99.9 / max, and issue 21's
// target for FK + Jacobian: p50 <= 0.5x Pinocchio's in the same run, with FK and J within 1e-12 of Pinocchio's.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "tao/kin.h"

#ifdef TAO_HAVE_PINOCCHIO
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/parsers/urdf.hpp>
#endif

namespace {

constexpr int kCalls = 1'000'000;
constexpr double kTargetRatio = 0.5;  // tao p50 / Pinocchio p50, FK + Jacobian
constexpr double kTolerance = 1e-12;  // max |difference| to Pinocchio of R, p [m] and J
constexpr int kConfigs = 4096;  // cycled through: more than fit in L1, like a real trajectory's variety
using Clock = std::chrono::steady_clock;
using Jac = Eigen::Matrix<double, 6, 7>;

struct Stats {
  double p50, p99, p999, max;
};

// Time every call on its own; the clock's own cost (median of back-to-back reads) is subtracted.
template <class F>
Stats time_calls(F &&f) {
  std::vector<double> ns(kCalls);
  std::vector<double> empty(10000);
  for (double &e : empty) {
    const auto t0 = Clock::now();
    const auto t1 = Clock::now();
    e = std::chrono::duration<double, std::nano>(t1 - t0).count();
  }
  std::nth_element(empty.begin(), empty.begin() + 5000, empty.end());
  const double overhead = empty[5000];
  for (int i = 0; i < 10000; ++i) f(i);  // warm caches and branch predictors
  for (int i = 0; i < kCalls; ++i) {
    const auto t0 = Clock::now();
    f(i);
    const auto t1 = Clock::now();
    ns[static_cast<size_t>(i)] = std::chrono::duration<double, std::nano>(t1 - t0).count() - overhead;
  }
  std::sort(ns.begin(), ns.end());
  const auto at = [&](double q) { return ns[static_cast<size_t>(q * (kCalls - 1))]; };
  return Stats{at(0.5), at(0.99), at(0.999), ns.back()};
}

void print(const char *name, const Stats &s) {
  std::printf("%-34s p50 %8.1f  p99 %8.1f  p99.9 %8.1f  max %10.1f  [ns/call, %d calls]\n", name, s.p50, s.p99,
              s.p999, s.max, kCalls);
}

volatile double g_sink;  // keeps results alive so no call is optimised away

// The library's DLS rule (src/kin.cpp) on a given Jacobian: used with Pinocchio's J for a like-for-like step.
Eigen::Matrix<double, 7, 1> dls_step(const Jac &J, const Eigen::Matrix<double, 6, 1> &v, double eps, double lmax) {
  const Eigen::Matrix<double, 6, 6> A0 = J * J.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(A0, Eigen::EigenvaluesOnly);
  const double smin = std::sqrt(std::max(0.0, es.eigenvalues()(0)));
  const double r = smin / eps;
  const double lam2 = smin >= eps ? 0.0 : (1 - r * r) * lmax * lmax;
  Eigen::Matrix<double, 6, 6> A = A0;
  A.diagonal().array() += lam2;
  return J.transpose() * Eigen::LLT<Eigen::Matrix<double, 6, 6>>(A).solve(v);
}

}  // namespace

int main() {
  tao_kin_chain_t chain;
  tao_kin_chain_init(&chain, TAO_ARM_RIGHT, TAO_TOOL_GRIPPER);
  std::mt19937_64 rng(7);
  std::vector<Eigen::Matrix<double, 7, 1>> qs(kConfigs);
  for (auto &q : qs)
    for (int j = 0; j < 7; ++j)
      q(j) = std::uniform_real_distribution<double>(chain.joint[j].lower, chain.joint[j].upper)(rng);
  const Eigen::Matrix<double, 6, 1> twist = (Eigen::Matrix<double, 6, 1>() << 0.1, -0.05, 0.02, 0.1, 0.0, -0.2).finished();
  tao_kin_dls_params_t dp{};
  dp.lambda_max = 0.1;
  dp.sigma_threshold = 0.05;
  dp.qd_max = 3.14;

  std::printf("right arm + gripper, tool frame; %d random configurations within the limits, cycled\n", kConfigs);
  double J[42], qd[7];
  tao_pose_t T;
  auto tao_fk_jacobian = [&](int i) {
    tao_kin_jacobian(&chain, qs[static_cast<size_t>(i % kConfigs)].data(), TAO_FRAME_TOOL, J, &T);
    g_sink = J[5] + T.p[0];
  };
  auto tao_dls = [&](int i) {
    tao_kin_dls_velocity(&chain, qs[static_cast<size_t>(i % kConfigs)].data(), TAO_FRAME_TOOL, twist.data(), &dp, qd,
                         nullptr);
    g_sink = qd[3];
  };

#ifdef TAO_HAVE_PINOCCHIO
  namespace pin = pinocchio;
  pin::Model full;
  pin::urdf::buildModel(TAO_URDF_COMPOSED_DIR "/g1_dual_arm_gripper.urdf", full);
  std::vector<pin::JointIndex> lock;
  for (pin::JointIndex j = 1; j < static_cast<pin::JointIndex>(full.njoints); ++j)
    if (full.names[j].find("_right_arm_") == std::string::npos) lock.push_back(j);  // the left arm, the fingers
  const pin::Model model = pin::buildReducedModel(full, lock, pin::neutral(full));
  pin::Data data(model);
  const pin::FrameIndex fid = model.getFrameId("right_gripper_tcp_link");
  if (model.nq != 7) {
    std::printf("reduced Pinocchio model has nq = %d, expected 7\n", model.nq);
    return 1;
  }
  // same chain, same numbers: check before timing so the comparison is like for like
  double worst_J = 0.0, worst_fk = 0.0;
  pin::Data::Matrix6x Jp(6, 7);
  for (const auto &q : qs) {
    Jp.setZero();
    pin::computeFrameJacobian(model, data, q, fid, pin::LOCAL_WORLD_ALIGNED, Jp);
    const pin::SE3 &oMf = pin::updateFramePlacement(model, data, fid);
    tao_kin_jacobian(&chain, q.data(), TAO_FRAME_TOOL, J, &T);
    worst_J = std::max(worst_J, (Jp - Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>>(J)).cwiseAbs().maxCoeff());
    const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> R(T.R);
    const Eigen::Map<const Eigen::Vector3d> p(T.p);
    worst_fk = std::max({worst_fk, (R - oMf.rotation()).cwiseAbs().maxCoeff(),
                         (p - oMf.translation()).cwiseAbs().maxCoeff()});
  }
  std::printf("over the configurations: max |J_tao - J_pinocchio| %.1e, max |FK_tao - FK_pinocchio| (R, p [m]) "
              "%.1e (bound %.0e)\n", worst_J, worst_fk, kTolerance);
  if (!(worst_J <= kTolerance && worst_fk <= kTolerance)) {
    std::printf("FK + Jacobian: NOT met (differs from Pinocchio by more than %.0e)\n", kTolerance);
    return 1;
  }
  // ours and the anchor back to back, so that both see the same machine load
  const Stats tao_fkj = time_calls(tao_fk_jacobian);
  const Stats pin_fkj = time_calls([&](int i) {
    const auto &q = qs[static_cast<size_t>(i % kConfigs)];
    pin::computeFrameJacobian(model, data, q, fid, pin::LOCAL_WORLD_ALIGNED, Jp);
    g_sink = Jp(0, 5) + pin::updateFramePlacement(model, data, fid).translation()(0);
  });
  print("tao_kin FK + Jacobian", tao_fkj);
  print("Pinocchio FK + Jacobian", pin_fkj);
  print("tao_kin DLS step (J + damped solve)", time_calls(tao_dls));
  print("Pinocchio J + same DLS solve", time_calls([&](int i) {
          const auto &q = qs[static_cast<size_t>(i % kConfigs)];
          pin::computeFrameJacobian(model, data, q, fid, pin::LOCAL_WORLD_ALIGNED, Jp);
          g_sink = dls_step(Jac(Jp), twist, dp.sigma_threshold, dp.lambda_max)(3);
        }));
  const double ratio = tao_fkj.p50 / pin_fkj.p50;
  std::printf("FK + Jacobian p50: tao_kin %.1f ns, Pinocchio %.1f ns, ratio %.2fx (target <= %.1fx Pinocchio in the "
              "same run): %s\n", tao_fkj.p50, pin_fkj.p50, ratio, kTargetRatio, ratio <= kTargetRatio ? "MET" : "NOT met");
#else
  print("tao_kin FK + Jacobian", time_calls(tao_fk_jacobian));
  print("tao_kin DLS step (J + damped solve)", time_calls(tao_dls));
  std::printf("(Pinocchio C++ not found at configure time: no Pinocchio column)\n");
  std::printf("FK + Jacobian: target <= %.1fx Pinocchio in the same run: NOT met (no Pinocchio to compare with)\n",
              kTargetRatio);
#endif
  return 0;
}
