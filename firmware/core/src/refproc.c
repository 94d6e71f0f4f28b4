/* refproc.c — step 3 of the control cycle: action and force processors (see tao/refproc.h for the method). */
#include "tao/refproc.h"

#include <math.h>
#include <string.h>

int tao_refproc_init(tao_refproc_state_t *s, const tao_refproc_params_t *p, double dt_s) {
  if (!(dt_s > 0.0) || !(p->ref_rate_hz >= 0.05 / dt_s && p->ref_rate_hz <= 1.0 / dt_s) || p->poly_degree < 1 ||
      p->poly_degree > TAO_REFPROC_MAX_DEGREE || !(p->transition_time > 0.0) || !(p->force_blend_time > 0.0))
    return -1;
  memset(s, 0, sizeof(*s));
  s->p = *p;
  s->dt = dt_s;
  s->T_grid = 1.0 / p->ref_rate_hz;
  s->last_seq = -1;
  return 0;
}

/* Core time t_us as seconds since the epoch (the first cycle): doubles stay exact to well below a
 * microsecond however large the firmware's clock is (epoch-based utime included). */
static double rel_s(const tao_refproc_state_t *s, int64_t t_us) { return (double)(t_us - s->epoch_us) * 1e-6; }

void tao_refproc_set_epoch(tao_refproc_state_t *s, int64_t epoch_us) { s->epoch_us = epoch_us; }

/* Grid point j of the 267 Hz reference [s]; every knot time is computed this one way. */
static double knot(const tao_refproc_state_t *s, double j) { return j / s->p.ref_rate_hz; }

static double smoothstep5(double x) { /* 10x^3 - 15x^4 + 6x^5 = 1 - w(x) */
  x = x < 0.0 ? 0.0 : (x > 1.0 ? 1.0 : x);
  return x * x * x * (10.0 + x * (-15.0 + 6.0 * x));
}

void tao_quintic_coef(double p0, double v0, double a0, double p1, double v1, double a1, double T, double c[6]) {
  /* q(tau) = sum c_i tau^i, tau = t/T: c0..c2 from the start state, c3..c5 solve the end conditions
   * (minimum jerk between two states: Flash & Hogan 1985). */
  c[0] = p0;
  c[1] = v0 * T;
  c[2] = 0.5 * a0 * T * T;
  const double h0 = p1 - c[0] - c[1] - c[2];
  const double h1 = v1 * T - c[1] - 2.0 * c[2];
  const double h2 = a1 * T * T - 2.0 * c[2];
  c[3] = 10.0 * h0 - 4.0 * h1 + 0.5 * h2;
  c[4] = -15.0 * h0 + 7.0 * h1 - h2;
  c[5] = 6.0 * h0 - 3.0 * h1 + 0.5 * h2;
}

/* Value and first two derivatives (in x) of sum c_i x^i, Horner. */
static void horner(const double *c, int deg, double x, double *y, double *dy, double *ddy) {
  double v = c[deg], d = 0.0, dd = 0.0;
  for (int i = deg - 1; i >= 0; --i) {
    dd = dd * x + 2.0 * d;
    d = d * x + v;
    v = v * x + c[i];
  }
  *y = v;
  *dy = d;
  *ddy = dd;
}

static void poly_eval(const tao_refproc_joint_ref_t *r, double t, double q[TAO_KIN_NJ], double qd[TAO_KIN_NJ],
                      double qdd[TAO_KIN_NJ]) {
  const double span = r->t_end - r->t_start;
  const int inside = span > 0.0 && t > r->t_start && t < r->t_end;
  double u = -1.0;
  if (span > 0.0) u = t <= r->t_start ? -1.0 : (t >= r->t_end ? 1.0 : 2.0 * (t - r->t_start) / span - 1.0);
  const double du = span > 0.0 ? 2.0 / span : 0.0; /* du/dt [1/s] */
  for (int j = 0; j < TAO_KIN_NJ; ++j) {
    double y, dy, ddy;
    horner(r->coef[j], r->degree, u, &y, &dy, &ddy);
    q[j] = y;
    /* outside the window the reference holds its end value */
    qd[j] = inside ? dy * du : 0.0;
    qdd[j] = inside ? ddy * du * du : 0.0;
  }
}

void tao_refproc_joint_ref_eval(const tao_refproc_joint_ref_t *r, double t, double q[TAO_KIN_NJ],
                                double qd[TAO_KIN_NJ], double qdd[TAO_KIN_NJ]) {
  if (!r->follow) {
    for (int j = 0; j < TAO_KIN_NJ; ++j) {
      q[j] = r->q_hold[j];
      qd[j] = 0.0;
      qdd[j] = 0.0;
    }
  } else if (r->in_transition && t < r->tr_t0) {
    for (int j = 0; j < TAO_KIN_NJ; ++j) { /* the one grid point before the transition (see the header) */
      q[j] = r->pre_q[j];
      qd[j] = r->pre_qd[j];
      qdd[j] = 0.0;
    }
  } else if (r->in_transition && t < r->tr_t0 + r->tr_T) {
    const double tau = (t - r->tr_t0) / r->tr_T, iT = 1.0 / r->tr_T;
    for (int j = 0; j < TAO_KIN_NJ; ++j) {
      double y, dy, ddy;
      horner(r->tr_coef[j], 5, tau, &y, &dy, &ddy);
      q[j] = y;
      qd[j] = dy * iT;
      qdd[j] = ddy * iT * iT;
    }
  } else {
    poly_eval(r, t, q, qd, qdd);
  }
}

/* Least squares fit of the frames [k0, K) of one chunk: modified Gram-Schmidt QR of the Vandermonde matrix
 * in normalized time u in [-1, 1] (well conditioned for degree <= 7; no normal equations). */
static void fit_poly(const tao_refproc_state_t *s, tao_refproc_joint_ref_t *r, const tao_core_chunk_t *c, int k0,
                     int degree) {
  const int n = c->num_frames - k0, m = degree + 1;
  double V[TAO_CHUNK_MAX_FRAMES][TAO_REFPROC_MAX_DEGREE + 1];
  double R[TAO_REFPROC_MAX_DEGREE + 1][TAO_REFPROC_MAX_DEGREE + 1];
  memset(R, 0, sizeof(R));
  const double span = r->t_end - r->t_start;
  for (int i = 0; i < n; ++i) {
    const double t = rel_s(s, c->t_obs_us + (int64_t)(k0 + i) * c->frame_period_us);
    const double u = span > 0.0 ? 2.0 * (t - r->t_start) / span - 1.0 : 0.0;
    double x = 1.0;
    for (int a = 0; a < m; ++a, x *= u) V[i][a] = x;
  }
  for (int a = 0; a < m; ++a) {
    for (int b = 0; b < a; ++b) {
      double dot = 0.0;
      for (int i = 0; i < n; ++i) dot += V[i][b] * V[i][a];
      R[b][a] = dot;
      for (int i = 0; i < n; ++i) V[i][a] -= dot * V[i][b];
    }
    double nrm = 0.0;
    for (int i = 0; i < n; ++i) nrm += V[i][a] * V[i][a];
    nrm = sqrt(nrm);
    R[a][a] = nrm;
    for (int i = 0; i < n; ++i) V[i][a] /= nrm;
  }
  /* Q^T y of every joint at once: the seven sums of a column run side by side, each still over i in index
   * order (the same number as summed alone); one joint after another they were one long chain of dependent
   * adds, most of a chunk's fit. */
  double qty[TAO_REFPROC_MAX_DEGREE + 1][TAO_KIN_NJ];
  for (int a = 0; a < m; ++a) {
    double dot[TAO_KIN_NJ] = {0.0};
    for (int i = 0; i < n; ++i) {
      const double q = V[i][a];
      for (int j = 0; j < TAO_KIN_NJ; ++j) dot[j] += q * c->q_target[k0 + i][j];
    }
    memcpy(qty[a], dot, sizeof(dot));
  }
  for (int j = 0; j < TAO_KIN_NJ; ++j) {
    for (int a = m - 1; a >= 0; --a) { /* back substitution R c = Q^T y */
      double v = qty[a][j];
      for (int b = a + 1; b < m; ++b) v -= R[a][b] * r->coef[j][b];
      r->coef[j][a] = v / R[a][a];
    }
    for (int a = m; a <= TAO_REFPROC_MAX_DEGREE; ++a) r->coef[j][a] = 0.0;
  }
  r->degree = degree;
}

void tao_refproc_set_limits(tao_refproc_state_t *s, const double qd_max[TAO_KIN_NJ],
                            const double qdd_max[TAO_KIN_NJ]) {
  memcpy(s->qd_max, qd_max, sizeof(s->qd_max));
  memcpy(s->qdd_max, qdd_max, sizeof(s->qdd_max));
}

/* The largest |velocity| and |acceleration| of each joint's quintic c[j] over [0, T], sampled at kPeakSamples + 1
 * points (tau = t/T): the quintic's own peaks, not a bound on a jump (a transition onto a fast chunk carries the
 * chunk's motion, which a bound of the jump alone mistook for a jump and stretched). The joints side by side: each
 * joint's evaluation is a chain of dependent multiply-adds, seven of them interleave. The running maximum as a
 * comparison, not fmax() (a libm call here): the same value for every input, a NaN sample included (skipped). */
enum { kPeakSamples = 32 };
static void quintic_peaks(const double c[TAO_KIN_NJ][6], double T, double v_peak[TAO_KIN_NJ],
                          double a_peak[TAO_KIN_NJ]) {
  double vm[TAO_KIN_NJ] = {0.0}, am[TAO_KIN_NJ] = {0.0};
  for (int i = 0; i <= kPeakSamples; ++i) {
    const double x = (double)i / kPeakSamples;
    for (int j = 0; j < TAO_KIN_NJ; ++j) {
      double y, dy, ddy;
      horner(c[j], 5, x, &y, &dy, &ddy);
      const double v = fabs(dy), a = fabs(ddy);
      vm[j] = v > vm[j] ? v : vm[j];
      am[j] = a > am[j] ? a : am[j];
    }
  }
  for (int j = 0; j < TAO_KIN_NJ; ++j) {
    v_peak[j] = vm[j] / T;
    a_peak[j] = am[j] / (T * T);
  }
}

/* The length a transition of length T onto (p1, v1, a1) needs (T when it fits).
 * "jump" (transition_peaks = 0, the rule of every record made before issue 13): the move counted as a jump d, whose
 * minimum-jerk peaks are 1.875 d/T and 5.774 d/T^2 (with what the end velocity adds over T; 10 % margin). Exact
 * from rest, but a chunk's own motion counts as jump too: every transition of a stream faster than ~1 rad/s was
 * stretched, and the reference fell behind the chunks.
 * "peaks" (transition_peaks = 1): the quintic's own sampled peaks (5 % margin) against the limits, or against its
 * end states' where those are already beyond them (a limit the chunk itself breaks is the limiter's business). */
static double transition_need(const tao_refproc_state_t *s, double T, const double p0[TAO_KIN_NJ],
                              const double v0[TAO_KIN_NJ], const double a0[TAO_KIN_NJ], const double p1[TAO_KIN_NJ],
                              const double v1[TAO_KIN_NJ], const double a1[TAO_KIN_NJ]) {
  double T_need = T;
  if (!s->p.transition_peaks) {
    for (int j = 0; j < TAO_KIN_NJ; ++j) {
      const double d = fabs(p1[j] - p0[j]) + fabs(v0[j] - v1[j]) * T;
      if (s->qd_max[j] > 0.0) T_need = fmax(T_need, 1.1 * 1.875 * d / s->qd_max[j]);
      if (s->qdd_max[j] > 0.0) T_need = fmax(T_need, 1.1 * sqrt(5.774 * d / s->qdd_max[j]));
    }
    return T_need;
  }
  double c[TAO_KIN_NJ][6], v_peak[TAO_KIN_NJ], a_peak[TAO_KIN_NJ];
  for (int j = 0; j < TAO_KIN_NJ; ++j) tao_quintic_coef(p0[j], v0[j], a0[j], p1[j], v1[j], a1[j], T, c[j]);
  quintic_peaks(c, T, v_peak, a_peak);
  for (int j = 0; j < TAO_KIN_NJ; ++j) {
    const double vp = v_peak[j], ap = a_peak[j];
    const double v_lim = fmax(s->qd_max[j], fmax(fabs(v0[j]), fabs(v1[j])));
    const double a_lim = fmax(s->qdd_max[j], fmax(fabs(a0[j]), fabs(a1[j])));
    /* at least 10 % per stretch, so the iteration gets somewhere where the peaks shrink slowly */
    if (s->qd_max[j] > 0.0 && 1.05 * vp > v_lim) T_need = fmax(T_need, T * fmax(1.1, 1.05 * vp / v_lim));
    if (s->qdd_max[j] > 0.0 && 1.05 * ap > a_lim) T_need = fmax(T_need, T * fmax(1.1, sqrt(1.05 * ap / a_lim)));
  }
  return T_need;
}

static void start_transition(tao_refproc_state_t *s, double t0, const double p0[TAO_KIN_NJ],
                             const double v0[TAO_KIN_NJ], const double a0[TAO_KIN_NJ]) {
  tao_refproc_joint_ref_t *r = &s->ref;
  double T = s->p.transition_time;
  double p1[TAO_KIN_NJ], v1[TAO_KIN_NJ], a1[TAO_KIN_NJ];
  /* Stretch T until the transition fits the limits (transition_need); the target moves with T, so iterate. */
  for (int it = 0; it < (s->p.transition_peaks ? 4 : 3); ++it) {
    poly_eval(r, t0 + T, p1, v1, a1);
    const double T_need = transition_need(s, T, p0, v0, a0, p1, v1, a1);
    if (T_need <= T) break;
    T = fmin(T_need, 10.0);
  }
  poly_eval(r, t0 + T, p1, v1, a1);
  s->last_transition_T = T;
  for (int j = 0; j < TAO_KIN_NJ; ++j) tao_quintic_coef(p0[j], v0[j], a0[j], p1[j], v1[j], a1[j], T, r->tr_coef[j]);
  r->tr_t0 = t0;
  r->tr_T = T;
  r->in_transition = 1;
}

void tao_refproc_hold(tao_refproc_state_t *s, const double q[TAO_KIN_NJ]) {
  s->ref.follow = 0;
  s->ref.in_transition = 0;
  memcpy(s->ref.q_hold, q, sizeof(s->ref.q_hold));
}

int tao_refproc_resume(tao_refproc_state_t *s, int64_t t_us) {
  if (!s->ref.poly_valid) return -1;
  const double jn = ceil(rel_s(s, t_us) * s->p.ref_rate_hz);
  double zero[TAO_KIN_NJ] = {0};
  double q0[TAO_KIN_NJ];
  memcpy(q0, s->ref.q_hold, sizeof(q0));
  s->ref.follow = 1;
  s->ref.pre_t = knot(s, jn - 1.0);
  memcpy(s->ref.pre_q, q0, sizeof(q0));
  memset(s->ref.pre_qd, 0, sizeof(s->ref.pre_qd));
  start_transition(s, knot(s, jn), q0, zero, zero);
  return 0;
}

static int all_finite(const double *v, int n) {
  for (int i = 0; i < n; ++i)
    if (!isfinite(v[i])) return 0;
  return 1;
}

tao_core_chunk_check_t tao_core_chunk_check(const tao_core_chunk_t *c) {
  if (c->num_joints != TAO_KIN_NJ || c->num_frames < 1 || c->num_frames > TAO_CHUNK_MAX_FRAMES)
    return TAO_CORE_CHUNK_BAD_SIZE;
  if (!isfinite(c->p_contact)) return TAO_CORE_CHUNK_BAD_NONFINITE;
  for (int k = 0; k < c->num_frames; ++k)
    if (!all_finite(c->q_target[k], TAO_KIN_NJ) || !all_finite(c->wrench_d[k], 6)) return TAO_CORE_CHUNK_BAD_NONFINITE;
  if (!all_finite(c->gripper, c->num_frames)) return TAO_CORE_CHUNK_BAD_NONFINITE;
  if (c->p_contact < 0.0 || c->p_contact > 1.0) return TAO_CORE_CHUNK_BAD_RANGE;
  for (int k = 0; k < c->num_frames; ++k)
    if (c->gripper[k] < 0.0 || c->gripper[k] > TAO_CHUNK_GRIPPER_MAX_M) return TAO_CORE_CHUNK_BAD_RANGE;
  if (c->frame_period_us < TAO_CHUNK_PERIOD_MIN_US || c->frame_period_us > TAO_CHUNK_PERIOD_MAX_US)
    return TAO_CORE_CHUNK_BAD_RANGE;
  return TAO_CORE_CHUNK_OK;
}

tao_refproc_result_t tao_refproc_offer(tao_refproc_state_t *s, const tao_core_chunk_t *c, int64_t t_us,
                                       const double q_min[TAO_KIN_NJ], const double q_max[TAO_KIN_NJ]) {
  /* --- checks at the door: form, joint limits, order, lateness --- */
  if (tao_core_chunk_check(c) != TAO_CORE_CHUNK_OK) return TAO_REFPROC_REJECT_INVALID;
  for (int k = 0; k < c->num_frames; ++k)
    for (int j = 0; j < TAO_KIN_NJ; ++j)
      if (c->q_target[k][j] < q_min[j] || c->q_target[k][j] > q_max[j]) return TAO_REFPROC_REJECT_INVALID;
  if (c->t_obs_us > t_us) return TAO_REFPROC_REJECT_ORDER;
  if (s->last_seq >= 0 && (c->seq <= s->last_seq || c->t_obs_us < s->last_t_obs_us)) return TAO_REFPROC_REJECT_ORDER;
  /* frames k with t_obs + k P < t_us are already in the past */
  const int64_t late_us = t_us - c->t_obs_us;
  const int64_t n_past = late_us <= 0 ? 0 : (late_us + c->frame_period_us - 1) / c->frame_period_us;
  if (n_past >= c->num_frames) return TAO_REFPROC_REJECT_LATE;

  /* --- accepted: the force in execution and the joint reference state at the next grid point --- */
  double q_now[TAO_KIN_NJ], qd_now[TAO_KIN_NJ], f_exec[6];
  tao_refproc_eval(s, t_us, q_now, qd_now, f_exec);
  const double t = rel_s(s, t_us);
  const double jn = ceil(t * s->p.ref_rate_hz);
  const double t0 = knot(s, jn);
  tao_refproc_joint_ref_t *r = &s->ref;
  double p0[TAO_KIN_NJ], v0[TAO_KIN_NJ], a0[TAO_KIN_NJ], pre_q[TAO_KIN_NJ], pre_qd[TAO_KIN_NJ], pre_qdd[TAO_KIN_NJ];
  tao_refproc_joint_ref_eval(r, t0, p0, v0, a0);
  tao_refproc_joint_ref_eval(r, knot(s, jn - 1.0), pre_q, pre_qd, pre_qdd);

  /* fit frames [k0, K): the future ones plus one anchor in the past, so the window covers t_us */
  const int k0 = n_past > 0 ? (int)n_past - 1 : 0;
  const int n_pts = c->num_frames - k0;
  const int degree = n_pts - 1 < (int)s->p.poly_degree ? n_pts - 1 : (int)s->p.poly_degree;
  r->t_start = rel_s(s, c->t_obs_us + (int64_t)k0 * c->frame_period_us);
  r->t_end = rel_s(s, c->t_obs_us + (int64_t)(c->num_frames - 1) * c->frame_period_us);
  fit_poly(s, r, c, k0, degree);
  r->poly_valid = 1;
  if (r->follow) {
    r->pre_t = knot(s, jn - 1.0);
    memcpy(r->pre_q, pre_q, sizeof(pre_q));
    memcpy(r->pre_qd, pre_qd, sizeof(pre_qd));
    start_transition(s, t0, p0, v0, a0);
  }

  /* force processor: the new force frames on their timeline, blended in from the force in execution */
  s->f_t_obs = rel_s(s, c->t_obs_us);
  s->f_period = (double)c->frame_period_us * 1e-6;
  s->f_num = c->num_frames;
  memcpy(s->f_frames, c->wrench_d, sizeof(double) * 6 * (size_t)c->num_frames);
  memcpy(s->f_blend_start, f_exec, sizeof(f_exec));
  s->f_blend_t0 = t;
  s->f_blending = 1;
  s->has_force = 1;

  s->last_seq = c->seq;
  s->last_t_obs_us = c->t_obs_us;
  s->frames_skipped = (int32_t)n_past;
  return TAO_REFPROC_ACCEPTED;
}

/* Desired wrench of the chunk at time t: the action index (t - t_obs)/P read on the force timeline. */
static void force_at(const tao_refproc_state_t *s, double t, double f[6]) {
  double x = (t - s->f_t_obs) / s->f_period;
  const double last = (double)(s->f_num - 1);
  x = x < 0.0 ? 0.0 : (x > last ? last : x);
  int k = (int)x;
  if (k >= s->f_num - 1) k = s->f_num > 1 ? s->f_num - 2 : 0;
  const double a = s->f_num > 1 ? x - (double)k : 0.0;
  const int k1 = s->f_num > 1 ? k + 1 : k;
  for (int i = 0; i < 6; ++i) f[i] = (1.0 - a) * s->f_frames[k][i] + a * s->f_frames[k1][i];
}

void tao_refproc_eval(const tao_refproc_state_t *s, int64_t t_us, double q_pos[TAO_KIN_NJ],
                      double qd_pos[TAO_KIN_NJ], double wrench_d[6]) {
  const double t = rel_s(s, t_us);
  const double j = floor(t * s->p.ref_rate_hz);
  const double ta = knot(s, j), tb = knot(s, j + 1.0), h = tb - ta;
  const double tau = (t - ta) / h;
  /* joints: cubic Hermite between the two grid samples around t */
  if (!s->ref.follow) {
    for (int i = 0; i < TAO_KIN_NJ; ++i) {
      q_pos[i] = s->ref.q_hold[i];
      qd_pos[i] = 0.0;
    }
  } else {
    double qa[TAO_KIN_NJ], va[TAO_KIN_NJ], aa[TAO_KIN_NJ], qb[TAO_KIN_NJ], vb[TAO_KIN_NJ], ab[TAO_KIN_NJ];
    tao_refproc_joint_ref_eval(&s->ref, ta, qa, va, aa);
    tao_refproc_joint_ref_eval(&s->ref, tb, qb, vb, ab);
    const double t2 = tau * tau, t3 = t2 * tau;
    const double h00 = 2 * t3 - 3 * t2 + 1, h10 = t3 - 2 * t2 + tau, h01 = -2 * t3 + 3 * t2, h11 = t3 - t2;
    const double d00 = 6 * t2 - 6 * tau, d10 = 3 * t2 - 4 * tau + 1, d01 = -6 * t2 + 6 * tau, d11 = 3 * t2 - 2 * tau;
    for (int i = 0; i < TAO_KIN_NJ; ++i) {
      q_pos[i] = h00 * qa[i] + h10 * h * va[i] + h01 * qb[i] + h11 * h * vb[i];
      qd_pos[i] = (d00 * qa[i] + d01 * qb[i]) / h + d10 * va[i] + d11 * vb[i];
    }
  }
  /* force: the chunk's force at the two grid samples, linear in between, blended in after a new chunk */
  if (!s->has_force) {
    for (int i = 0; i < 6; ++i) wrench_d[i] = 0.0;
    return;
  }
  double fa[6], fb[6];
  force_at(s, ta, fa);
  force_at(s, tb, fb);
  const double w = s->f_blending ? smoothstep5((t - s->f_blend_t0) / s->p.force_blend_time) : 1.0;
  for (int i = 0; i < 6; ++i) {
    const double f_new = fa[i] + tau * (fb[i] - fa[i]);
    wrench_d[i] = (1.0 - w) * s->f_blend_start[i] + w * f_new;
  }
}
