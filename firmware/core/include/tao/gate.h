/* tao/gate.h — steps 4 and 6 of the control cycle (ARCHITECTURE.md): contact gate and recovery (Algorithm 1 of
 * the paper; the recovery goes beyond it by default, see below).
 *
 *   g = [p_c >= eta]                      (optional hysteresis: once open, closes only below eta - h; h = 0 default)
 *   g = 1: force control (admittance -> IK -> q_cmd = q_cmd_prev + dt qd), b_f = false
 *   g = 0: right after contact (g_prev = 1) a recovery starts (b_f = true); while it runs q_cmd = q_pos + e(t), the
 *          residual e going to 0; after it, q_cmd = q_pos. Contact again (g = 1) cancels it at once.
 *
 * Two recoveries (params.recovery):
 *   TAO_GATE_RECOVERY_PAPER (0): Algorithm 1 exactly: dq = q_cmd_prev - q_pos, e = w(s) dq, s rising by dt/blend_time,
 *     w(s) = 1 - 10 s^3 + 15 s^4 - 6 s^5. w(0) = 1 makes the first position command equal to the last contact
 *     command: when contact ends while the admittance moves, the command's velocity drops to 0 in one cycle (a
 *     second difference far above anything the quintic asks), and a large dq over blend_time exceeds qd_max /
 *     qdd_max, so the limiter shapes it without braking logic: it misses the reference and overshoots.
 *   TAO_GATE_RECOVERY_C2 (1, config/default.toml): a quintic on the residual with full boundary conditions, per
 *     joint: from the residual's position, velocity and acceleration at the last contact command (e = q_cmd - q_pos
 *     and its backward differences after the limiter, tao_gate_track) to (0, 0, 0) after T:
 *       e(tau) = e0 w(tau) + v0 T B(tau) + a0 T^2 C(tau),  tau = t / T,
 *       B = tau (1 - tau)^3 (1 + 3 tau),  C = tau^2 (1 - tau)^3 / 2   (w, B, C: the quintic's boundary basis),
 *     with v0 taken half a cycle later than the backward difference (+ a0 dt / 2) so the first recovery command
 *     continues the command's last second difference. The command is C^2 across the exit and at the end (e, e', e''
 *     = 0 at tau = 1), and Algorithm 1's recovery is the special case v0 = a0 = 0. Why not the paper's: see above;
 *     the point of the blend is a smooth hand-over, which needs the command's velocity and acceleration too.
 *     T is the larger of blend_time and what the limits need for (e0, v0, a0) on the reference's rate at the exit
 *     (vr, ar, taken as kept over the recovery). With the exact ranges of the basis' derivatives (B' in
 *     [-0.512, 1], C'' in [-0.374, 1]; peaks |w'| 1.875, |w''| 5.774, |B''| 3.940, |C'| 0.0678) the command's
 *       velocity  |q_pos' + e'|  <= max(|vr + v0|, |vr - 0.512 v0|) + 1.875 |e0| / T + 0.0678 |a0| T
 *       accel.    |q_pos'' + e''| <= max(|ar + a0|, |ar - 0.374 a0|) + 5.774 |e0| / T^2 + 3.940 |v0| / T
 *     and both must stay within 90 % of qd_max / qdd_max (the terms in T get at least 10 % of the limit). The
 *     velocity bound is convex in T (a0 drifts the residual over a long T): a start state that no T fits gets the
 *     T of the smallest bound. T is rounded up to whole cycles (at most 60 s): at the planned last cycle tau = 1
 *     exactly, e = 0 and q_cmd = q_pos. The limiter stays in the loop as the safety net.
 */
#ifndef TAO_GATE_H
#define TAO_GATE_H

#include <stdint.h>

#include "tao/kin.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The recovery after contact (see the top). 0 is the paper's, so zero-initialised params are Algorithm 1. */
typedef enum { TAO_GATE_RECOVERY_PAPER = 0, TAO_GATE_RECOVERY_C2 = 1, TAO_GATE_RECOVERY_COUNT = 2 } tao_gate_recovery_t;

typedef struct {
  double eta;        /* contact threshold on p_c [-], 0 < eta <= 1 (paper's evaluation uses 0.8) */
  double hysteresis; /* [-], 0 <= h < eta; 0 = no hysteresis (the paper) */
  double blend_time; /* residual-removal time after contact ends [s], >= dt (C2: the shortest recovery) */
  int32_t recovery;  /* tao_gate_recovery_t */
} tao_gate_params_t;

/* The C2 recovery's plan and the residual history it starts from (one set per arm). */
typedef struct {
  double qd_max[TAO_KIN_NJ];  /* command limits the plan fits under [rad/s] (tao_gate_set_limits; 0 = none) */
  double qdd_max[TAO_KIN_NJ]; /* [rad/s^2] */
  double dt;                  /* [s] */
  /* States */
  int32_t n_hist;             /* valid entries of the histories (0..3) */
  double e_hist[3][TAO_KIN_NJ];   /* residual q_cmd - q_pos of the last three RUN cycles, newest first [rad] */
  double qpos_hist[3][TAO_KIN_NJ]; /* q_pos of the same cycles [rad] (the reference's headroom) */
  int32_t k;                  /* cycles since the last contact command */
  int32_t n;                  /* planned recovery length [cycles] (T = n dt) */
  double e0[TAO_KIN_NJ];      /* residual at the last contact command [rad] */
  double vT[TAO_KIN_NJ];      /* v0 T [rad] */
  double aT2[TAO_KIN_NJ];     /* a0 T^2 [rad] */
} tao_gate_c2_t;

typedef struct {
  tao_gate_params_t p;
  double ds;                 /* s increment per cycle = dt / blend_time [-] */
  /* States */
  int32_t g;                 /* gate this cycle */
  int32_t g_prev;            /* gate of the previous cycle (g^-) */
  int32_t blending;          /* b_f */
  double s;                  /* blend phase [-] */
  double dq[TAO_KIN_NJ];     /* residual q_cmd_prev - q_pos captured at contact exit [rad] (paper) */
  tao_gate_c2_t c2;          /* the C2 recovery (unused by the paper's) */
} tao_gate_state_t;

int tao_gate_init(tao_gate_state_t *s, const tao_gate_params_t *p, double dt_s);

/* w(s) and its first and second derivatives d/ds (s clamped to [0, 1]). */
double tao_gate_w(double s);
double tao_gate_w_d1(double s);
double tao_gate_w_d2(double s);

/* Line 3 of Algorithm 1 (with the optional hysteresis); p_c must be finite. Returns g. */
int32_t tao_gate_update(tao_gate_state_t *s, double p_c);

/* Contact branch bookkeeping (b_f = false): call when g = 1. */
void tao_gate_contact(tao_gate_state_t *s);

/* Position branch (g = 0): q_cmd from q_pos, the captured residual and w(s); advances s. */
void tao_gate_position(tao_gate_state_t *s, const double q_cmd_prev[TAO_KIN_NJ],
                       const double q_pos[TAO_KIN_NJ], double q_cmd[TAO_KIN_NJ]);

/* End of cycle: g^- = g. */
void tao_gate_end_cycle(tao_gate_state_t *s);

/* The command limits the C2 recovery plans under [rad/s], [rad/s^2] (the safety limits; the core sets them). */
void tao_gate_set_limits(tao_gate_state_t *s, const double qd_max[TAO_KIN_NJ], const double qdd_max[TAO_KIN_NJ]);

/* After the limiter, every RUN cycle: the final command and the reference of this cycle, the history the C2 recovery
 * starts from. */
void tao_gate_track(tao_gate_state_t *s, const double q_cmd[TAO_KIN_NJ], const double q_pos[TAO_KIN_NJ]);

/* The C2 recovery's residual and its derivatives at t [s] after the last contact command (e', e'' per second). */
void tao_gate_c2_residual(const tao_gate_state_t *s, double t, double e[TAO_KIN_NJ], double ed[TAO_KIN_NJ],
                          double edd[TAO_KIN_NJ]);

/* Back to the state after init: no contact now or last cycle, no blend running (s = 1), no residual, no history
 * (the limits stay). The core
 * calls it while it does not run the law (HOLD, FAULT): RUN starts afresh in position control. */
void tao_gate_reset(tao_gate_state_t *s);

#ifdef __cplusplus
}
#endif
#endif /* TAO_GATE_H */
