/* tao/admittance.h — step 5 of the control cycle (ARCHITECTURE.md): the 6-DoF admittance law, paper eq. (1):
 *
 *   M (xdd - xdd_d) + D (xd - xd_d) + K (x - x_d) = F_ext - F_d
 *
 * written on the offset e = x - x_d of the compliant pose from the reference pose x_d = FK(q_pos):
 *   M e'' + D e' + K e = F_ext - F_d        (diagonal M, D, K; one decoupled 2nd-order system per axis)
 * Axes 0..2: translation of the controller point in base axes [m]; axes 3..5: the rotation vector of
 * R_target R_d^T [rad] (orientation on SO(3): R_target = exp([e_rot]x) R_d; exp, log and the pose error are
 * tao/kin_math.h's, shared with the kinematics).
 * F_ext is the compensated wrench the environment applies on the tool (ftcomp.h), F_d its desired value,
 * both in the controller frame. K is the "small stiffness" that anchors the tool to FK(q_pos).
 *
 * Discretization: the trapezoidal rule (Tustin) on the state (e, e'), input held over the step. Tustin maps
 * the open left half plane into the open unit disk, so the discrete law is stable for ANY positive M, D, K
 * (and K = 0 leaves the exact velocity integrator, steady velocity F/D); it adds no numerical damping, so
 * overshoot and settling follow zeta and omega_n (frequency warping ~(omega_n dt)^2/12). Its fixed point is
 * exact: steady state e = (F_ext - F_d)/K.
 */
#ifndef TAO_ADMITTANCE_H
#define TAO_ADMITTANCE_H

#include <stdint.h>

#include "tao/kin.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  double M[6];          /* virtual mass [kg] x3, virtual inertia [kg m^2] x3, > 0 */
  double D[6];          /* damping [N s/m] x3, [Nm s/rad] x3, > 0 (config may give a ratio: D = 2 zeta sqrt(M K)) */
  double K[6];          /* anchoring stiffness [N/m] x3, [Nm/rad] x3, >= 0 */
  int32_t selection[6]; /* 1 = axis is compliant; 0 = axis follows the reference rigidly (e = 0) */
  double vel_max[6];    /* saturation of |e'| [m/s] x3, [rad/s] x3, > 0 */
  double offset_max[6]; /* saturation of |e| [m] x3, [rad] x3, > 0 */
  double k_track;       /* IK drift correction towards the target pose [1/s], 0 <= k_track <= 0.5/dt */
} tao_admittance_params_t;

typedef struct {
  tao_admittance_params_t p;
  double dt;            /* [s] */
  /* Per-axis discrete system z+ = Ad z + Bd u, z = (e, e'), u = F_ext - F_d (Tustin). */
  double Ad[6][4];      /* row-major 2x2 */
  double Bd[6][2];
  /* States */
  double e[6];          /* offset x - x_d: [m] x3, rotation vector [rad] x3 */
  double e_dot[6];      /* its rate [m/s] x3, [rad/s] x3 */
  uint32_t saturated;   /* bit i: axis i hit vel_max (bit i) or offset_max (bit 8+i) on the last step */
} tao_admittance_state_t;

/* 0 on success, -1 on invalid parameters (state untouched). */
int tao_admittance_init(tao_admittance_state_t *s, const tao_admittance_params_t *p, double dt_s);

/* D from a damping ratio: D = 2 zeta sqrt(M K) [N s/m or Nm s/rad]. */
double tao_admittance_damping_from_ratio(double M, double K, double zeta);

/* Set the offset and its rate (contact entry: e = pose error of q_cmd from FK(q_pos), e' = 0). */
void tao_admittance_reset(tao_admittance_state_t *s, const double e[6], const double e_dot[6]);

/* One step of the law with wrench error u = F_ext - F_d [N, Nm] (controller frame); inputs finite. */
void tao_admittance_step(tao_admittance_state_t *s, const double wrench_ext[6], const double wrench_d[6]);

/* Target pose x_d (+) e: p = p_d + e_p, R = exp(e_rot) R_d. */
void tao_admittance_target_pose(const tao_pose_t *T_d, const double e[6], tao_pose_t *T_target);

/* Commanded twist of the controller point (base frame): xd_d + e' + k_track * (x_target (-) x_cmd),
 * where x_cmd = FK(q_cmd_prev) closes the loop on what the IK integrated. */
void tao_admittance_twist(const tao_admittance_state_t *s, const tao_pose_t *T_d, const double twist_d[6],
                          const tao_pose_t *T_cmd, double twist_cmd[6]);

#ifdef __cplusplus
}
#endif
#endif /* TAO_ADMITTANCE_H */
