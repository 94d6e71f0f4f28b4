// tao/kin.h implementation: FK, geometric Jacobian, DLS velocity IK, position IK of one G1 arm.
// C++17, fixed-size Eigen only (EIGEN_NO_MALLOC is defined for this file: any heap use aborts), no
// exceptions, no global mutable state. Every number of the arm comes from the generated tao_kin_table.h.
#include "tao/kin.h"

#include "tao/kin_math.h"

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <cmath>

#include "tao_kin_table.h"
#include "tao_kin_walk.h"

namespace {

using Vec3 = Eigen::Vector3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Vec7 = Eigen::Matrix<double, 7, 1>;
using Mat3 = Eigen::Matrix3d;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Mat7 = Eigen::Matrix<double, 7, 7>;
using Jac = Eigen::Matrix<double, 6, 7>;
using MapR = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>;

// A rigid transform T_a_b: frame b in frame a.
struct Tf {
  Mat3 R;
  Vec3 p;
  Tf operator*(const Tf &o) const { return Tf{R * o.R, R * o.p + p}; }
};

Tf from_pose(const tao_pose_t &P) { return Tf{MapR(P.R), Vec3(P.p[0], P.p[1], P.p[2])}; }

bool finite(const double *x, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(x[i])) return false;
  return true;
}

bool chain_ok(const tao_kin_chain_t *c) {
  return c != nullptr && c->arm >= TAO_ARM_RIGHT && c->arm < TAO_ARM_COUNT && c->tool >= TAO_TOOL_NONE &&
         c->tool < TAO_TOOL_COUNT;
}

bool frame_ok(tao_frame_t f) { return f >= TAO_FRAME_FLANGE && f < TAO_FRAME_COUNT; }

// The pose and Jacobian arithmetic below is plain scalar code in a fixed order; three-term sums of a 3x3
// product are evaluated in the order the previous Eigen (SSE2) expression-template code used, rows 0 and 1
// left to right, row 2 as x0 + (x1 + x2), so that every output is bit-identical to it (recorded replays).
inline double sum3(int row, double x0, double x1, double x2) { return row < 2 ? (x0 + x1) + x2 : x0 + (x1 + x2); }

// T.p += T.R * v (row-major R, as in tao_pose_t).
inline void translate(tao_pose_t &T, const double v[3]) {
#pragma GCC unroll 3
  for (int i = 0; i < 3; ++i) T.p[i] = T.p[i] + sum3(i, T.R[3 * i] * v[0], T.R[3 * i + 1] * v[1], T.R[3 * i + 2] * v[2]);
}

// T.R = T.R * O (both row-major).
inline void rotate(tao_pose_t &T, const double O[9]) {
  double R[9];
#pragma GCC unroll 3
  for (int i = 0; i < 3; ++i)
#pragma GCC unroll 3
    for (int k = 0; k < 3; ++k)
      R[3 * i + k] = sum3(i, T.R[3 * i] * O[k], T.R[3 * i + 1] * O[3 + k], T.R[3 * i + 2] * O[6 + k]);
  for (int i = 0; i < 9; ++i) T.R[i] = R[i];
}

// T = T * F for a fixed transform F: R * F.p + p, then R * F.R.
inline void compose(tao_pose_t &T, const tao_pose_t &F) {
  translate(T, F.p);
  rotate(T, F.R);
}

// T.R = T.R * Rot(axis, q). All G1 axes are +z (the URDF's convention), for which only two columns change;
// any other unit axis takes Rodrigues' formula.
void rotate_about_axis(tao_pose_t &T, const double axis[3], double q) {
  const double c = std::cos(q), s = std::sin(q);
  if (axis[0] == 0.0 && axis[1] == 0.0 && axis[2] == 1.0) {
#pragma GCC unroll 3
    for (int i = 0; i < 3; ++i) {
      const double r0 = T.R[3 * i], r1 = T.R[3 * i + 1];
      T.R[3 * i] = c * r0 + s * r1;
      T.R[3 * i + 1] = c * r1 - s * r0;
    }
    return;
  }
  const Vec3 a(axis[0], axis[1], axis[2]);
  Mat3 K;
  K << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  const Mat3 R = MapR(T.R) * (Mat3::Identity() + s * K + (1.0 - c) * K * K);
  Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(T.R) = R;
}

// Geometric Jacobian, row-major 6x7: column j = [z_j x (p - o_j); z_j], z_j the joint axis, o_j the joint origin
// and p the frame's origin, all in base.
void assemble_jacobian(const double z[TAO_KIN_NJ][3], const double o[TAO_KIN_NJ][3], const double p[3], double *J) {
  for (int j = 0; j < TAO_KIN_NJ; ++j) {
    const double d0 = p[0] - o[j][0], d1 = p[1] - o[j][1], d2 = p[2] - o[j][2];
    J[0 * TAO_KIN_NJ + j] = z[j][1] * d2 - z[j][2] * d1;
    J[1 * TAO_KIN_NJ + j] = z[j][2] * d0 - z[j][0] * d2;
    J[2 * TAO_KIN_NJ + j] = z[j][0] * d1 - z[j][1] * d0;
    for (int i = 0; i < 3; ++i) J[(3 + i) * TAO_KIN_NJ + j] = z[j][i];
  }
}

// Walk any chain to `frame`: T_base_frame, and each joint's axis z[j] and origin o[j] in base. Reads every number
// from the chain and assumes nothing about it, so an edited chain (tests do that) is honoured.
void walk_generic(const tao_kin_chain_t &c, const double *q, tao_frame_t frame, tao_pose_t &T,
                  double z[TAO_KIN_NJ][3], double o[TAO_KIN_NJ][3]) {
  T = c.T_base_armbase;
#pragma GCC unroll 7
  for (int j = 0; j < TAO_KIN_NJ; ++j) {
    const tao_kin_joint_t &jt = c.joint[j];
    compose(T, jt.origin);
#pragma GCC unroll 3
    for (int i = 0; i < 3; ++i) {
      z[j][i] = sum3(i, T.R[3 * i] * jt.axis[0], T.R[3 * i + 1] * jt.axis[1], T.R[3 * i + 2] * jt.axis[2]);
      o[j][i] = T.p[i];
    }
    rotate_about_axis(T, jt.axis, q[j]);
  }
  if (frame != TAO_FRAME_FLANGE) compose(T, c.T_flange_sensor);
  if (frame == TAO_FRAME_TOOL) compose(T, c.T_sensor_tool);
}

// Walk the chain to `frame`: T_base_frame, and if J != nullptr the Jacobian (row-major). A chain with the URDF's
// structure (any chain from tao_kin_chain_init) takes the walk generated for its arm and tool from the URDF
// (tao_kin_walk.h: its exact zeros left out, its +z axes as two-column turns), bit-identical to the generic one
// and ~30 % faster (bench_kin); anything else takes the generic walk.
// T is written once, entry by entry (a pose built in scalars and copied as a struct would be reloaded in
// 16-byte pieces: a store-forwarding stall per copy).
void walk_chain(const tao_kin_chain_t &c, const double *q, tao_frame_t frame, tao_pose_t &T, double *J) {
  double z[TAO_KIN_NJ][3], o[TAO_KIN_NJ][3];
  if (!tao_kin_walk::walk(c, q, frame, T, z, o)) {
    tao_pose_t G;  // a local: stores to it cannot alias the chain's numbers
    walk_generic(c, q, frame, G, z, o);
    T = G;
  }
  if (J != nullptr) assemble_jacobian(z, o, T.p, J);
}

// The walk for the solvers, in Eigen types.
Tf walk(const tao_kin_chain_t &c, const double *q, tao_frame_t frame, Jac *J) {
  tao_pose_t T;
  double Jr[6 * TAO_KIN_NJ];
  walk_chain(c, q, frame, T, J != nullptr ? Jr : nullptr);
  if (J != nullptr) *J = Eigen::Map<const Eigen::Matrix<double, 6, 7, Eigen::RowMajor>>(Jr);
  return from_pose(T);
}

Vec7 as_vec7(const double *q) { return Eigen::Map<const Vec7>(q); }

// log(R_a R_b^T) as a rotation vector [rad]: the firmware's one SO(3) log (tao/kin_math.h, the core's too).
Vec3 rotvec_error(const Mat3 &Ra, const Mat3 &Rb) {
  double a[9], b[9], ab[9];
  Vec3 e;
  Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>{a} = Ra;
  Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>{b} = Rb;
  tao_mat3_mul_bt(a, b, ab);
  tao_so3_log(ab, e.data());
  return e;
}

// Damping rule (Nakamura & Hanafusa 1986; Maciejewski & Klein 1988):
//   lambda^2 = 0                                        if sigma_min >= eps
//   lambda^2 = (1 - (sigma_min / eps)^2) * lambda_max^2 otherwise
// so the damping rises smoothly from 0 at sigma_min = eps to lambda_max at the singularity.
double damping_sq(double sigma_min, double eps, double lambda_max) {
  if (sigma_min >= eps) return 0.0;
  const double r = sigma_min / eps;
  return (1.0 - r * r) * lambda_max * lambda_max;
}

// Smallest singular value of a 6x7 J: sqrt of the smallest eigenvalue of J J^T (6x6, symmetric).
double sigma_min_of(const Jac &J) {
  Eigen::SelfAdjointEigenSolver<Mat6> es(J * J.transpose(), Eigen::EigenvaluesOnly);
  const double lmin = es.eigenvalues()(0);
  return lmin > 0.0 ? std::sqrt(lmin) : 0.0;
}

bool pose_ok(const tao_pose_t *P) {
  if (P == nullptr || !finite(P->R, 9) || !finite(P->p, 3)) return false;
  const Mat3 R = MapR(P->R);
  // a rotation to 1e-6: orthonormal and right-handed
  return (R * R.transpose() - Mat3::Identity()).cwiseAbs().maxCoeff() < 1e-6 && R.determinant() > 0.0;
}

void clamp_to_limits(const tao_kin_chain_t &c, Vec7 &q) {
  for (int j = 0; j < TAO_KIN_NJ; ++j) q(j) = std::fmin(std::fmax(q(j), c.joint[j].lower), c.joint[j].upper);
}

// Pose error of `frame` at q against the target: [p_t - p; log(R_t R^T)] in base, [m; rad].
Vec6 pose_error(const tao_kin_chain_t &c, const Vec7 &q, tao_frame_t frame, const Tf &Tt, Jac *J) {
  const Tf T = walk(c, q.data(), frame, J);
  Vec6 e;
  e.head<3>() = Tt.p - T.p;
  e.tail<3>() = rotvec_error(Tt.R, T.R);
  return e;
}

// Shoulder point in base: origin of joint 1 (joint 2's origin coincides with it in the G1).
Vec3 shoulder(const tao_kin_chain_t &c) {
  return (from_pose(c.T_base_armbase) * from_pose(c.joint[0].origin)).p;
}

// Upper bound on |p_frame - shoulder| over all q: the summed lengths of every offset beyond the shoulder [m].
double reach(const tao_kin_chain_t &c, tao_frame_t frame) {
  double r = 0.0;
  for (int j = 1; j < TAO_KIN_NJ; ++j) r += Eigen::Map<const Vec3>(c.joint[j].origin.p).norm();
  if (frame != TAO_FRAME_FLANGE) r += Eigen::Map<const Vec3>(c.T_flange_sensor.p).norm();
  if (frame == TAO_FRAME_TOOL) r += Eigen::Map<const Vec3>(c.T_sensor_tool.p).norm();
  return r;
}

// Radical inverse of k in base b: the Halton sequence, a stateless deterministic spread of restart seeds.
double halton(int k, int b) {
  double f = 1.0, r = 0.0;
  for (int i = k; i > 0; i /= b) {
    f /= b;
    r += f * (i % b);
  }
  return r;
}

}  // namespace

extern "C" {

int tao_kin_chain_init(tao_kin_chain_t *chain, tao_arm_t arm, tao_tool_t tool) {
  if (chain == nullptr || arm < TAO_ARM_RIGHT || arm >= TAO_ARM_COUNT || tool < TAO_TOOL_NONE ||
      tool >= TAO_TOOL_COUNT)
    return TAO_KIN_EINVAL;
  *chain = tao_kin_table[arm][tool];
  return TAO_KIN_OK;
}

int tao_kin_fk(const tao_kin_chain_t *chain, const double q[TAO_KIN_NJ], tao_frame_t frame,
               tao_pose_t *T_base_frame) {
  if (!chain_ok(chain) || q == nullptr || !frame_ok(frame) || T_base_frame == nullptr || !finite(q, TAO_KIN_NJ))
    return TAO_KIN_EINVAL;
  walk_chain(*chain, q, frame, *T_base_frame, nullptr);
  return TAO_KIN_OK;
}

int tao_kin_jacobian(const tao_kin_chain_t *chain, const double q[TAO_KIN_NJ], tao_frame_t frame,
                     double J[6 * TAO_KIN_NJ], tao_pose_t *T_base_frame) {
  if (!chain_ok(chain) || q == nullptr || !frame_ok(frame) || J == nullptr || !finite(q, TAO_KIN_NJ))
    return TAO_KIN_EINVAL;
  tao_pose_t T;
  walk_chain(*chain, q, frame, T_base_frame != nullptr ? *T_base_frame : T, J);
  return TAO_KIN_OK;
}

// qd = J# v + (I - J# J) z,  J# = J^T (J J^T + lambda^2 I)^-1  (damped least squares, Wampler 1986),
// z = k_posture (q_posture - q) + k_limit * joint-limit term (Liegeois 1977 style gradient descent):
//   z_lim_j = -(q_j - mid_j) * ((q_j - mid_j) / half_j)^2  [rad]: 0 at mid-range, -half_j*sign at a limit.
// Finally, if any |qd_j| > qd_max the whole vector is scaled down (direction kept).
// Bounds: |qd_j| <= qd_max always; before the clamp |J# v| <= |v| * max_s s / (s^2 + lambda(s)^2), which is
// finite for lambda_max > 0 (tests/ test_kin_dls.cpp checks both).
int tao_kin_dls_velocity(const tao_kin_chain_t *chain, const double q[TAO_KIN_NJ], tao_frame_t frame,
                         const double twist[6], const tao_kin_dls_params_t *params, double qd[TAO_KIN_NJ],
                         tao_kin_dls_info_t *info) {
  if (!chain_ok(chain) || q == nullptr || !frame_ok(frame) || twist == nullptr || params == nullptr ||
      qd == nullptr || !finite(q, TAO_KIN_NJ) || !finite(twist, 6) || !finite(params->q_posture, TAO_KIN_NJ))
    return TAO_KIN_EINVAL;
  const tao_kin_dls_params_t &P = *params;
  if (!(P.lambda_max > 0.0) || !(P.sigma_threshold > 0.0) || !(P.k_posture >= 0.0) || !(P.k_limit >= 0.0) ||
      !(P.qd_max > 0.0) || !std::isfinite(P.lambda_max) || !std::isfinite(P.sigma_threshold) ||
      !std::isfinite(P.k_posture) || !std::isfinite(P.k_limit) || !std::isfinite(P.qd_max))
    return TAO_KIN_EINVAL;
  for (int j = 0; j < TAO_KIN_NJ; ++j)
    if (P.qd_max > chain->joint[j].velocity) return TAO_KIN_EINVAL;

  Jac J;
  walk(*chain, q, frame, &J);
  const double smin = sigma_min_of(J);
  const double lam2 = damping_sq(smin, P.sigma_threshold, P.lambda_max);
  Mat6 A = J * J.transpose();
  A.diagonal().array() += lam2;
  // A is SPD when lam2 > 0, and when lam2 == 0 its smallest eigenvalue is >= eps^2 > 0.
  const Eigen::LLT<Mat6> llt(A);

  const Vec7 qv = as_vec7(q);
  Vec7 z = P.k_posture * (as_vec7(P.q_posture) - qv);
  for (int j = 0; j < TAO_KIN_NJ; ++j) {
    const double mid = 0.5 * (chain->joint[j].upper + chain->joint[j].lower);
    const double half = 0.5 * (chain->joint[j].upper - chain->joint[j].lower);
    const double d = (qv(j) - mid) / half;
    z(j) -= P.k_limit * (qv(j) - mid) * d * d;
  }
  const Vec6 v = Eigen::Map<const Vec6>(twist);
  Vec7 out = J.transpose() * llt.solve(v);
  out += z - J.transpose() * llt.solve(J * z);

  const double peak = out.cwiseAbs().maxCoeff();
  const int clamped = peak > P.qd_max;
  if (clamped) out *= P.qd_max / peak;
  if (!out.allFinite()) return TAO_KIN_EINVAL;  // unreachable for valid inputs; never hand out NaN
  Eigen::Map<Vec7>{qd} = out;
  if (info != nullptr) {
    info->sigma_min = smin;
    info->lambda = std::sqrt(lam2);
    info->clamped = clamped;
  }
  return smin < P.sigma_threshold ? TAO_KIN_SINGULAR : TAO_KIN_OK;
}

// Levenberg-Marquardt on the 6-D pose error with Sugihara's damping (IEEE T-RO 27(5), 2011):
//   dq = (J^T J + (E + lambda_bar) I)^-1 J^T e,  E = e^T e / 2,
// steps accepted only when they lower E (else the damping grows 10x), q kept inside the joint limits.
// An attempt ends after kAttemptIter iterations or when it stalls; the next starts from a Halton-spread seed
// (deterministic), until params->max_iter iterations are spent in total.
int tao_kin_ik_position(const tao_kin_chain_t *chain, const double q_init[TAO_KIN_NJ], tao_frame_t frame,
                        const tao_pose_t *T_base_target, const tao_kin_ik_params_t *params,
                        double q_out[TAO_KIN_NJ], tao_kin_ik_info_t *info) {
  if (!chain_ok(chain) || q_init == nullptr || !frame_ok(frame) || !pose_ok(T_base_target) || params == nullptr ||
      q_out == nullptr || !finite(q_init, TAO_KIN_NJ))
    return TAO_KIN_EINVAL;
  const tao_kin_ik_params_t &P = *params;
  if (P.max_iter <= 0 || !(P.tol_pos > 0.0) || !(P.tol_rot > 0.0) || !std::isfinite(P.tol_pos) ||
      !std::isfinite(P.tol_rot))
    return TAO_KIN_EINVAL;
  constexpr int kAttemptIter = 60;      // LM converges in ~5-20 iterations from a good seed
  constexpr double kLambdaBar = 1e-9;  // Sugihara's bias [m^2]: finite steps at E -> 0 on a singular J, small
                                        // enough not to slow the final quadratic convergence (1e-4: 97.7 % success)
  constexpr double kStallRatio = 1e-9;  // relative decrease below which an accepted step counts as stalled

  const Tf Tt = from_pose(*T_base_target);

  // Reach test: joints 1 and 2 share the shoulder point; nothing beyond it is farther than the summed offsets.
  const bool out_of_reach = (Tt.p - shoulder(*chain)).norm() > reach(*chain, frame) + P.tol_pos;

  Vec7 q = as_vec7(q_init);
  clamp_to_limits(*chain, q);
  Vec7 best_q = q;
  double best_cost = HUGE_VAL;
  Vec6 best_e = Vec6::Zero();
  int used = 0;
  bool converged = false;
  for (int attempt = 0; used < P.max_iter && !converged; ++attempt) {
    if (attempt > 0) {
      for (int j = 0; j < TAO_KIN_NJ; ++j) {
        static constexpr int kPrimes[TAO_KIN_NJ] = {2, 3, 5, 7, 11, 13, 17};
        const tao_kin_joint_t &jt = chain->joint[j];
        q(j) = jt.lower + (jt.upper - jt.lower) * halton(attempt, kPrimes[j]);
      }
    }
    Jac J;
    Vec6 e = pose_error(*chain, q, frame, Tt, &J);
    double E = 0.5 * e.squaredNorm();
    double mu = 1.0;  // multiplier on the damping, grown on rejected steps
    for (int it = 0; it < kAttemptIter && used < P.max_iter; ++it, ++used) {
      if (E < best_cost) {
        best_cost = E;
        best_q = q;
        best_e = e;
      }
      if (e.head<3>().norm() < P.tol_pos && e.tail<3>().norm() < P.tol_rot) {
        converged = true;
        break;
      }
      Mat7 H = J.transpose() * J;
      H.diagonal().array() += mu * (E + kLambdaBar);
      Vec7 qn = q + Eigen::LLT<Mat7>(H).solve(J.transpose() * e);
      clamp_to_limits(*chain, qn);
      Jac Jn;
      const Vec6 en = pose_error(*chain, qn, frame, Tt, &Jn);
      const double En = 0.5 * en.squaredNorm();
      if (En < E) {
        const bool stalled = (E - En) < kStallRatio * E && mu > 1e3;
        q = qn;
        e = en;
        J = Jn;
        E = En;
        mu = std::fmax(mu * 0.1, 1.0);
        if (stalled) break;
      } else {
        mu *= 10.0;
        if (mu > 1e8) break;  // no descent direction left inside the limits: a local minimum
      }
    }
    if (E < best_cost) {
      best_cost = E;
      best_q = q;
      best_e = e;
      converged = converged || (e.head<3>().norm() < P.tol_pos && e.tail<3>().norm() < P.tol_rot);
    }
  }
  Eigen::Map<Vec7>{q_out} = best_q;
  if (info != nullptr) {
    info->iterations = used;
    info->err_pos = best_e.head<3>().norm();
    info->err_rot = best_e.tail<3>().norm();
  }
  if (converged) return TAO_KIN_OK;
  return out_of_reach ? TAO_KIN_UNREACHABLE : TAO_KIN_NOT_CONVERGED;
}

void tao_kin_rotvec_error(const double R_a[9], const double R_b[9], double e[3]) {
  if (R_a == nullptr || R_b == nullptr || e == nullptr) return;
  if (!finite(R_a, 9) || !finite(R_b, 9)) {
    e[0] = e[1] = e[2] = 0.0;  // no status channel here: a defined, finite answer for garbage input
    return;
  }
  double ab[9];
  tao_mat3_mul_bt(R_a, R_b, ab);
  tao_so3_log(ab, e);
}

}  // extern "C"
