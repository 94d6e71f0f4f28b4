/* gains.c — online gain changes: the ramp and its application to the admittance and the gate (tao/gains.h).
 * Validation lives with the parameter check in core.c (the config loader's bounds, one set of them). */
#include "tao/gains.h"

#include <string.h>

void tao_gains_of(const tao_admittance_params_t *adm, const tao_gate_params_t *gate, tao_gain_set_t *out) {
  memcpy(out->M, adm->M, sizeof(out->M));
  memcpy(out->D, adm->D, sizeof(out->D));
  memcpy(out->K, adm->K, sizeof(out->K));
  out->eta = gate->eta;
  out->blend_time = gate->blend_time;
}

void tao_gains_init(tao_gains_state_t *s, const tao_gain_set_t *now) {
  memset(s, 0, sizeof(*s));
  s->from = s->to = s->now = *now;
  s->s = 1.0;
  s->last_seq = -1;
}

void tao_gains_start(tao_gains_state_t *s, const tao_gain_set_t *to, double ramp_time, double dt_s, int64_t seq) {
  s->from = s->now; /* a change during a ramp starts where the values are */
  s->to = *to;
  s->s = 0.0;
  s->ds = dt_s / ramp_time;
  s->active = 1;
  s->last_seq = seq;
}

static double lerp(double a, double b, double w) { return a + w * (b - a); }

int tao_gains_advance(tao_gains_state_t *s) {
  if (!s->active) return 0;
  s->s += s->ds;
  if (s->s >= 1.0) {
    s->s = 1.0;
    s->active = 0;
    s->now = s->to; /* the end is exact, not an interpolation */
    return 1;
  }
  const double w = 1.0 - tao_gate_w(s->s); /* the quintic smoothstep 10 s^3 - 15 s^4 + 6 s^5 */
  for (int i = 0; i < 6; ++i) {
    s->now.M[i] = lerp(s->from.M[i], s->to.M[i], w);
    s->now.D[i] = lerp(s->from.D[i], s->to.D[i], w);
    s->now.K[i] = lerp(s->from.K[i], s->to.K[i], w);
  }
  s->now.eta = lerp(s->from.eta, s->to.eta, w);
  s->now.blend_time = lerp(s->from.blend_time, s->to.blend_time, w);
  return 1;
}

void tao_gains_apply(const tao_gain_set_t *g, tao_admittance_state_t *adm, tao_gate_state_t *gate) {
  /* The admittance: tao_admittance_init() computes the discretization (one formula for both paths); the state
   * it clears is put back. Convex combinations of valid values are valid, so init cannot refuse them. */
  tao_admittance_params_t p = adm->p;
  memcpy(p.M, g->M, sizeof(p.M));
  memcpy(p.D, g->D, sizeof(p.D));
  memcpy(p.K, g->K, sizeof(p.K));
  double e[6], e_dot[6];
  memcpy(e, adm->e, sizeof(e));
  memcpy(e_dot, adm->e_dot, sizeof(e_dot));
  const uint32_t saturated = adm->saturated;
  (void)tao_admittance_init(adm, &p, adm->dt);
  memcpy(adm->e, e, sizeof(e));
  memcpy(adm->e_dot, e_dot, sizeof(e_dot));
  adm->saturated = saturated;
  /* The gate: only its threshold and the blend's rate (both stages run at the core's dt). */
  gate->p.eta = g->eta;
  gate->p.blend_time = g->blend_time;
  gate->ds = adm->dt / g->blend_time;
}
