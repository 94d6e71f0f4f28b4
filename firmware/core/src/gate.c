/* gate.c — steps 4 and 6: contact gate and post-contact recovery, Algorithm 1 of the paper (see tao/gate.h). */
#include "tao/gate.h"

#include <string.h>

int tao_gate_init(tao_gate_state_t *s, const tao_gate_params_t *p, double dt_s) {
  if (!(dt_s > 0.0) || !(p->eta > 0.0 && p->eta <= 1.0) || !(p->hysteresis >= 0.0 && p->hysteresis < p->eta) ||
      !(p->blend_time >= dt_s))
    return -1;
  memset(s, 0, sizeof(*s));
  s->p = *p;
  s->ds = dt_s / p->blend_time;
  s->s = 1.0;
  return 0;
}

static double clamp01(double s) { return s < 0.0 ? 0.0 : (s > 1.0 ? 1.0 : s); }

double tao_gate_w(double s) {
  s = clamp01(s);
  return 1.0 - s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
}

double tao_gate_w_d1(double s) {
  s = clamp01(s);
  return -30.0 * s * s * (1.0 - s) * (1.0 - s); /* -30 s^2 + 60 s^3 - 30 s^4 */
}

double tao_gate_w_d2(double s) {
  s = clamp01(s);
  return -60.0 * s * (1.0 - s) * (1.0 - 2.0 * s); /* -60 s + 180 s^2 - 120 s^3 */
}

int32_t tao_gate_update(tao_gate_state_t *s, double p_c) {
  /* g = [p_c >= eta]; with hysteresis an open gate stays open down to eta - h. */
  const double thr = s->g_prev ? s->p.eta - s->p.hysteresis : s->p.eta;
  s->g = p_c >= thr ? 1 : 0;
  return s->g;
}

void tao_gate_contact(tao_gate_state_t *s) {
  s->blending = 0; /* b_f = false: a re-contact cancels the blend */
  s->s = 1.0;
}

void tao_gate_position(tao_gate_state_t *s, const double q_cmd_prev[TAO_KIN_NJ], const double q_pos[TAO_KIN_NJ],
                       double q_cmd[TAO_KIN_NJ]) {
  if (s->g_prev) { /* contact just ended: capture the residual, start the blend */
    for (int j = 0; j < TAO_KIN_NJ; ++j) s->dq[j] = q_cmd_prev[j] - q_pos[j];
    s->s = 0.0;
    s->blending = 1;
  }
  if (s->blending) {
    const double w = tao_gate_w(s->s);
    for (int j = 0; j < TAO_KIN_NJ; ++j) q_cmd[j] = q_pos[j] + w * s->dq[j];
    s->s += s->ds; /* update s toward 1 */
    if (s->s >= 1.0) {
      s->s = 1.0;
      if (w == 0.0) s->blending = 0; /* w(1) = 0 was applied: the residual is gone */
    }
  } else {
    for (int j = 0; j < TAO_KIN_NJ; ++j) q_cmd[j] = q_pos[j];
  }
}

void tao_gate_end_cycle(tao_gate_state_t *s) { s->g_prev = s->g; }

void tao_gate_reset(tao_gate_state_t *s) {
  s->g = s->g_prev = 0;
  s->blending = 0;
  s->s = 1.0;
  memset(s->dq, 0, sizeof(s->dq)); /* read only after a contact exit captures it anew */
}
