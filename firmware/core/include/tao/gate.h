/* tao/gate.h — steps 4 and 6 of the control cycle (ARCHITECTURE.md): contact gate and recovery, Algorithm 1 of
 * the paper, exactly.
 *
 *   g = [p_c >= eta]                      (optional hysteresis: once open, closes only below eta - h; h = 0 default)
 *   g = 1: force control (admittance -> IK -> q_cmd = q_cmd_prev + dt qd), b_f = false
 *   g = 0: if g_prev = 1: dq = q_cmd_prev - q_pos, s = 0, b_f = true
 *          b_f: q_cmd = q_pos + w(s) dq, s rises towards 1 by dt / blend_time; else q_cmd = q_pos
 *   w(s) = 1 - 10 s^3 + 15 s^4 - 6 s^5  (quintic smoothstep: w(0)=1, w(1)=0, w', w'' = 0 at both ends)
 * Contact again (g = 1) cancels the blend and force control resumes at once.
 */
#ifndef TAO_GATE_H
#define TAO_GATE_H

#include <stdint.h>

#include "tao/kin.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  double eta;        /* contact threshold on p_c [-], 0 < eta <= 1 (paper's evaluation uses 0.8) */
  double hysteresis; /* [-], 0 <= h < eta; 0 = no hysteresis (the paper) */
  double blend_time; /* residual-removal time after contact ends [s], >= dt */
} tao_gate_params_t;

typedef struct {
  tao_gate_params_t p;
  double ds;                 /* s increment per cycle = dt / blend_time [-] */
  /* States */
  int32_t g;                 /* gate this cycle */
  int32_t g_prev;            /* gate of the previous cycle (g^-) */
  int32_t blending;          /* b_f */
  double s;                  /* blend phase [-] */
  double dq[TAO_KIN_NJ];     /* residual q_cmd_prev - q_pos captured at contact exit [rad] */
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

/* Back to the state after init: no contact now or last cycle, no blend running (s = 1), no residual. The core
 * calls it while it does not run the law (HOLD, FAULT): RUN starts afresh in position control. */
void tao_gate_reset(tao_gate_state_t *s);

#ifdef __cplusplus
}
#endif
#endif /* TAO_GATE_H */
