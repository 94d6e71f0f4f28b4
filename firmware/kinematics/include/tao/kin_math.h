/* tao/kin_math.h — the rigid-body arithmetic of the firmware, once: row-major 3x3 products, pose composition,
 * SO(3) exp and log, pose error. Shared by the control core (C11) and the kinematics (C++17, behind tao/kin.h).
 *
 * Static inline on purpose: each user compiles it with its own flags (the core: -ffp-contract=off), so every
 * expression is evaluated exactly as written there; the core's outputs, and the replays that check them bit
 * for bit, depend on this order of operations. Kept out of the public headers the cffi declarations are made
 * from (cffi takes no function bodies): include it from .c/.cpp files and tests only.
 * Rotations are row-major R[3 * row + col] [-]; rotation vectors w [rad] (|w| <= pi from the log). */
#ifndef TAO_KIN_MATH_H
#define TAO_KIN_MATH_H

#include <math.h>

#include "tao/kin.h"

/* C = A B */
static inline void tao_mat3_mul(const double A[9], const double B[9], double C[9]) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) C[3 * r + c] = A[3 * r] * B[c] + A[3 * r + 1] * B[3 + c] + A[3 * r + 2] * B[6 + c];
}

/* C = A B^T */
static inline void tao_mat3_mul_bt(const double A[9], const double B[9], double C[9]) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      C[3 * r + c] = A[3 * r] * B[3 * c] + A[3 * r + 1] * B[3 * c + 1] + A[3 * r + 2] * B[3 * c + 2];
}

/* out = R v */
static inline void tao_mat3_vec(const double R[9], const double v[3], double out[3]) {
  for (int i = 0; i < 3; ++i) out[i] = R[3 * i + 0] * v[0] + R[3 * i + 1] * v[1] + R[3 * i + 2] * v[2];
}

/* out = R^T v */
static inline void tao_mat3t_vec(const double R[9], const double v[3], double out[3]) {
  for (int i = 0; i < 3; ++i) out[i] = R[0 + i] * v[0] + R[3 + i] * v[1] + R[6 + i] * v[2];
}

/* out = a x b (out must not alias a or b) */
static inline void tao_cross3(const double a[3], const double b[3], double out[3]) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

/* T_ac = T_ab T_bc: R = R_ab R_bc, p = R_ab p_bc + p_ab */
static inline void tao_pose_mul(const tao_pose_t *ab, const tao_pose_t *bc, tao_pose_t *ac) {
  tao_mat3_mul(ab->R, bc->R, ac->R);
  tao_mat3_vec(ab->R, bc->p, ac->p);
  for (int r = 0; r < 3; ++r) ac->p[r] += ab->p[r];
}

/* Rodrigues: R = exp([w]x). */
static inline void tao_so3_exp(const double w[3], double R[9]) {
  const double th2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
  const double th = sqrt(th2);
  double a, b; /* R = I + a [w]x + b [w]x^2 */
  if (th < 1e-6) {
    a = 1.0 - th2 / 6.0; /* Taylor terms: exact to double precision below 1e-6 rad */
    b = 0.5 - th2 / 24.0;
  } else {
    a = sin(th) / th;
    b = (1.0 - cos(th)) / th2;
  }
  const double x = w[0], y = w[1], z = w[2];
  R[0] = 1.0 - b * (y * y + z * z);
  R[1] = -a * z + b * x * y;
  R[2] = a * y + b * x * z;
  R[3] = a * z + b * x * y;
  R[4] = 1.0 - b * (x * x + z * z);
  R[5] = -a * x + b * y * z;
  R[6] = -a * y + b * x * z;
  R[7] = a * x + b * y * z;
  R[8] = 1.0 - b * (x * x + y * y);
}

/* Rotation vector of R (the log map), |w| <= pi; well conditioned at every angle (atan2, not acos). */
static inline void tao_so3_log(const double R[9], double w[3]) {
  const double pi = 3.14159265358979323846;
  const double v[3] = {R[7] - R[5], R[2] - R[6], R[3] - R[1]}; /* 2 sin(th) * axis */
  const double c = 0.5 * (R[0] + R[4] + R[8] - 1.0);        /* cos(th) */
  const double sn = 0.5 * sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  const double th = atan2(sn, c);
  if (th < 1e-6) {
    for (int i = 0; i < 3; ++i) w[i] = 0.5 * v[i] * (1.0 + th * th / 6.0);
  } else if (pi - th < 1e-4) {
    /* Near pi the direction of v is lost: the symmetric part is c I + (1 - c) a a^T, so its column k minus
     * c e_k is parallel to the axis a; k = the largest diagonal (largest |a_k|); the sign comes from v. */
    int k = 0;
    for (int i = 1; i < 3; ++i)
      if (R[4 * i] > R[4 * k]) k = i;
    double a[3];
    for (int i = 0; i < 3; ++i) a[i] = 0.5 * (R[3 * i + k] + R[3 * k + i]) + (i == k ? -c : 0.0);
    double n = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    if (a[0] * v[0] + a[1] * v[1] + a[2] * v[2] < 0.0) n = -n;
    for (int i = 0; i < 3; ++i) w[i] = th * a[i] / n;
  } else {
    const double f = 0.5 * th / sn;
    for (int i = 0; i < 3; ++i) w[i] = f * v[i];
  }
}

/* Pose error a (-) b: (p_a - p_b, log(R_a R_b^T)) [m, rad], so that R_a = exp(e_rot) R_b. */
static inline void tao_pose_error(const tao_pose_t *a, const tao_pose_t *b, double err[6]) {
  double Rab[9];
  tao_mat3_mul_bt(a->R, b->R, Rab);
  for (int i = 0; i < 3; ++i) err[i] = a->p[i] - b->p[i];
  tao_so3_log(Rab, err + 3);
}

#endif /* TAO_KIN_MATH_H */
