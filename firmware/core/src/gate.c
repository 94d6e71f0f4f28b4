/* gate.c — steps 4 and 6: contact gate and post-contact recovery, Algorithm 1 of the paper and the C2 recovery
 * (see tao/gate.h). */
#include "tao/gate.h"

#include <math.h>
#include <string.h>

int tao_gate_init(tao_gate_state_t *s, const tao_gate_params_t *p, double dt_s) {
  if (!(dt_s > 0.0) || !(p->eta > 0.0 && p->eta <= 1.0) || !(p->hysteresis >= 0.0 && p->hysteresis < p->eta) ||
      !(p->blend_time >= dt_s) || p->recovery < 0 || p->recovery >= TAO_GATE_RECOVERY_COUNT)
    return -1;
  memset(s, 0, sizeof(*s));
  s->p = *p;
  s->ds = dt_s / p->blend_time;
  s->s = 1.0;
  s->c2.dt = dt_s;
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

/* ---------- the C2 recovery (tao/gate.h) ---------- */

/* Peaks over tau in [0, 1] of the boundary basis' derivatives d/dtau, d2/dtau2, rounded up: w (1.875, 10/sqrt(3)),
 * B' in [-0.512, 1], |B''| <= 3.940234, |C'| <= 0.0677878, C'' in [-0.373931, 1]. */
static const double kW1 = 1.875, kW2 = 5.773503, kB1Min = 0.512, kB2 = 3.940234, kC1 = 0.0677878, kC2Min = 0.373931;
static const double kLimitUse = 0.9;     /* share of qd_max / qdd_max the recovering command may use [-] */
static const double kRoomMin = 0.1;      /* room left to the residual's own terms at least, share of the limit [-] */
static const double kRecoveryMax = 60.0; /* longest recovery [s] (= the longest blend_time) */

static double basis_b(double t) { return t * (1.0 - t) * (1.0 - t) * (1.0 - t) * (1.0 + 3.0 * t); }
static double basis_c(double t) { return 0.5 * t * t * (1.0 - t) * (1.0 - t) * (1.0 - t); }

/* [T_lo, T_hi] [s] within which the terms of |e0| = E, |v0| = V, |a0| = A that grow as T shrinks (or, for A, as T
 * grows) fit the room left under the limits: E 1.875/T + A 0.0678 T <= room_v (convex in T: a0 drifts the residual
 * over a long T) and E 5.774/T^2 + V 3.94/T <= room_a. */
static void recovery_window(double E, double V, double A, double room_v, double room_a, double *T_lo, double *T_hi) {
  double lo = 0.0, hi = INFINITY;
  const double k1 = E * kW1, k3 = A * kC1, disc = room_v * room_v - 4.0 * k3 * k1;
  if (disc >= 0.0) {
    const double r = room_v + sqrt(disc);
    lo = 2.0 * k1 / r;
    if (k3 > 0.0) hi = r / (2.0 * k3);
  } else { /* no T fits: the one with the smallest bound */
    lo = hi = sqrt(k1 / k3);
  }
  const double m1 = E * kW2, m2 = V * kB2;
  if (m1 > 0.0 || m2 > 0.0) lo = fmax(lo, (m2 + sqrt(m2 * m2 + 4.0 * m1 * room_a)) / (2.0 * room_a));
  *T_lo = lo;
  *T_hi = hi;
}

/* Contact just ended: plan the quintic from the residual's state at the last contact command to (0, 0, 0). */
static void c2_plan(tao_gate_state_t *s) {
  tao_gate_c2_t *c = &s->c2;
  const double dt = c->dt;
  const int n = c->n_hist;
  const double *e[3], *qp[3];
  for (int i = 0; i < 3; ++i) { /* missing older cycles: the command rested there (RUN starts at rest) */
    e[i] = c->e_hist[i < n ? i : (n > 0 ? n - 1 : 0)];
    qp[i] = c->qpos_hist[i < n ? i : (n > 0 ? n - 1 : 0)];
  }
  double v0[TAO_KIN_NJ], a0[TAO_KIN_NJ], T_lo = 0.0, T_hi = INFINITY;
  for (int j = 0; j < TAO_KIN_NJ; ++j) {
    c->e0[j] = e[0][j];
    a0[j] = (e[0][j] - 2.0 * e[1][j] + e[2][j]) / (dt * dt);
    v0[j] = (e[0][j] - e[1][j]) / dt + 0.5 * a0[j] * dt; /* half a cycle on: continues the last 2nd difference */
    if (!(c->qd_max[j] > 0.0) || !(c->qdd_max[j] > 0.0)) continue;
    /* the reference's rate at the exit (taken as kept over the recovery) plus the start state's terms, whose
     * range over tau is known exactly: q_pos' + v0 B' runs from the command's velocity to vr - 0.512 v0 */
    const double vr = (qp[0][j] - qp[1][j]) / dt, ar = (qp[0][j] - 2.0 * qp[1][j] + qp[2][j]) / (dt * dt);
    const double pv = fmax(fabs(vr + v0[j]), fabs(vr - kB1Min * v0[j]));
    const double pa = fmax(fabs(ar + a0[j]), fabs(ar - kC2Min * a0[j]));
    const double room_v = fmax(kLimitUse * c->qd_max[j] - pv, kRoomMin * c->qd_max[j]);
    const double room_a = fmax(kLimitUse * c->qdd_max[j] - pa, kRoomMin * c->qdd_max[j]);
    double lo, hi;
    recovery_window(fabs(c->e0[j]), fabs(v0[j]), fabs(a0[j]), room_v, room_a, &lo, &hi);
    T_lo = fmax(T_lo, lo);
    T_hi = fmin(T_hi, hi);
  }
  double T = fmax(s->p.blend_time, T_lo);
  if (T > T_hi) T = fmax(T_hi, T_lo); /* a drifting start: as long as the limits need, no longer */
  T = fmin(T, kRecoveryMax);
  c->n = (int32_t)ceil(T / dt - 1e-9); /* whole cycles: the recovery ends on a cycle it knows */
  if (c->n < 1) c->n = 1;
  T = (double)c->n * dt;
  for (int j = 0; j < TAO_KIN_NJ; ++j) {
    c->vT[j] = v0[j] * T;
    c->aT2[j] = a0[j] * T * T;
  }
  c->k = 0;
}

/* The planned residual at tau = x [rad]. */
static void c2_residual_at(const tao_gate_c2_t *c, double x, double e[TAO_KIN_NJ]) {
  const double w = tao_gate_w(x), b = basis_b(x), c_ = basis_c(x);
  for (int j = 0; j < TAO_KIN_NJ; ++j) e[j] = c->e0[j] * w + c->vT[j] * b + c->aT2[j] * c_;
}

void tao_gate_c2_residual(const tao_gate_state_t *s, double t, double e[TAO_KIN_NJ], double ed[TAO_KIN_NJ],
                          double edd[TAO_KIN_NJ]) {
  const tao_gate_c2_t *c = &s->c2;
  const double T = (double)c->n * c->dt, x = clamp01(t / T), u = 1.0 - x;
  c2_residual_at(c, x, e);
  const double b1 = u * u * (1.0 - 3.0 * x) * (1.0 + 5.0 * x), c1 = 0.5 * x * u * u * (2.0 - 5.0 * x);
  const double b2 = -12.0 * x * u * (3.0 - 5.0 * x), c2 = u * (1.0 - 8.0 * x + 10.0 * x * x);
  for (int j = 0; j < TAO_KIN_NJ; ++j) {
    ed[j] = (c->e0[j] * tao_gate_w_d1(x) + c->vT[j] * b1 + c->aT2[j] * c1) / T;
    edd[j] = (c->e0[j] * tao_gate_w_d2(x) + c->vT[j] * b2 + c->aT2[j] * c2) / (T * T);
  }
}

static void c2_position(tao_gate_state_t *s, const double q_pos[TAO_KIN_NJ], double q_cmd[TAO_KIN_NJ]) {
  tao_gate_c2_t *c = &s->c2;
  if (s->g_prev) {
    c2_plan(s);
    s->blending = 1;
  }
  if (!s->blending) {
    memcpy(q_cmd, q_pos, sizeof(double) * TAO_KIN_NJ);
    return;
  }
  c->k += 1;
  const double x = (double)c->k / (double)c->n; /* exactly 1 at the last cycle: e = 0 there, q_cmd = q_pos */
  double e[TAO_KIN_NJ];
  c2_residual_at(c, x, e);
  for (int j = 0; j < TAO_KIN_NJ; ++j) q_cmd[j] = q_pos[j] + e[j];
  s->s = x;
  if (c->k >= c->n) s->blending = 0;
}

/* ---------- the position branch ---------- */

void tao_gate_position(tao_gate_state_t *s, const double q_cmd_prev[TAO_KIN_NJ], const double q_pos[TAO_KIN_NJ],
                       double q_cmd[TAO_KIN_NJ]) {
  if (s->p.recovery == TAO_GATE_RECOVERY_C2) {
    c2_position(s, q_pos, q_cmd);
    return;
  }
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

void tao_gate_set_limits(tao_gate_state_t *s, const double qd_max[TAO_KIN_NJ], const double qdd_max[TAO_KIN_NJ]) {
  memcpy(s->c2.qd_max, qd_max, sizeof(s->c2.qd_max));
  memcpy(s->c2.qdd_max, qdd_max, sizeof(s->c2.qdd_max));
}

void tao_gate_track(tao_gate_state_t *s, const double q_cmd[TAO_KIN_NJ], const double q_pos[TAO_KIN_NJ]) {
  tao_gate_c2_t *c = &s->c2;
  memmove(c->e_hist[1], c->e_hist[0], sizeof(c->e_hist[0]) * 2);
  memmove(c->qpos_hist[1], c->qpos_hist[0], sizeof(c->qpos_hist[0]) * 2);
  for (int j = 0; j < TAO_KIN_NJ; ++j) {
    c->e_hist[0][j] = q_cmd[j] - q_pos[j];
    c->qpos_hist[0][j] = q_pos[j];
  }
  if (c->n_hist < 3) c->n_hist += 1;
}

void tao_gate_reset(tao_gate_state_t *s) {
  s->g = s->g_prev = 0;
  s->blending = 0;
  s->s = 1.0;
  memset(s->dq, 0, sizeof(s->dq)); /* read only after a contact exit captures it anew */
  tao_gate_c2_t *c = &s->c2;
  c->n_hist = c->k = c->n = 0;
  memset(c->e_hist, 0, sizeof(c->e_hist));
  memset(c->qpos_hist, 0, sizeof(c->qpos_hist));
  memset(c->e0, 0, sizeof(c->e0));
  memset(c->vT, 0, sizeof(c->vT));
  memset(c->aT2, 0, sizeof(c->aT2));
}
