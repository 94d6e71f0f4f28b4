/* admittance.c — step 5 of the control cycle: the 6-DoF admittance law of eq. (1), Tustin-discretized
 * (see tao/admittance.h). */
#include "tao/admittance.h"

#include <math.h>
#include <string.h>

#include "tao/kin_math.h"

int tao_admittance_init(tao_admittance_state_t *s, const tao_admittance_params_t *p, double dt_s) {
  if (!(dt_s > 0.0) || !(p->k_track >= 0.0) || !(p->k_track <= 0.5 / dt_s)) return -1;
  for (int i = 0; i < 6; ++i)
    if (!(p->M[i] > 0.0) || !(p->D[i] > 0.0) || !(p->K[i] >= 0.0) || !(p->vel_max[i] > 0.0) ||
        !(p->offset_max[i] > 0.0) || (p->selection[i] != 0 && p->selection[i] != 1))
      return -1;
  memset(s, 0, sizeof(*s));
  s->p = *p;
  s->dt = dt_s;
  const double h = dt_s;
  for (int i = 0; i < 6; ++i) {
    if (!p->selection[i]) continue; /* Ad = Bd = 0: a rigid axis keeps e = 0 */
    /* z' = A z + B u with A = [0 1; -k -d], B = [0; 1/M], k = K/M, d = D/M.
     * Tustin: z+ = P^-1 (Q z + h B u), P = I - h/2 A, Q = I + h/2 A. */
    const double k = p->K[i] / p->M[i], d = p->D[i] / p->M[i];
    const double det = 1.0 + 0.5 * h * d + 0.25 * h * h * k;
    const double Pi[4] = {(1.0 + 0.5 * h * d) / det, 0.5 * h / det, -0.5 * h * k / det, 1.0 / det};
    const double Q[4] = {1.0, 0.5 * h, -0.5 * h * k, 1.0 - 0.5 * h * d};
    s->Ad[i][0] = Pi[0] * Q[0] + Pi[1] * Q[2];
    s->Ad[i][1] = Pi[0] * Q[1] + Pi[1] * Q[3];
    s->Ad[i][2] = Pi[2] * Q[0] + Pi[3] * Q[2];
    s->Ad[i][3] = Pi[2] * Q[1] + Pi[3] * Q[3];
    s->Bd[i][0] = Pi[1] * h / p->M[i];
    s->Bd[i][1] = Pi[3] * h / p->M[i];
  }
  return 0;
}

double tao_admittance_damping_from_ratio(double M, double K, double zeta) { return 2.0 * zeta * sqrt(M * K); }

void tao_admittance_reset(tao_admittance_state_t *s, const double e[6], const double e_dot[6]) {
  for (int i = 0; i < 6; ++i) {
    s->e[i] = s->p.selection[i] ? e[i] : 0.0;
    s->e_dot[i] = s->p.selection[i] ? e_dot[i] : 0.0;
  }
  s->saturated = 0;
}

void tao_admittance_step(tao_admittance_state_t *s, const double wrench_ext[6], const double wrench_d[6]) {
  uint32_t sat = 0;
  for (int i = 0; i < 6; ++i) {
    const double u = wrench_ext[i] - wrench_d[i];
    const double e = s->e[i], v = s->e_dot[i];
    double e_new = s->Ad[i][0] * e + s->Ad[i][1] * v + s->Bd[i][0] * u;
    double v_new = s->Ad[i][2] * e + s->Ad[i][3] * v + s->Bd[i][1] * u;
    /* Saturations: rate first, then offset; at the offset bound the outward rate is dropped (no wind-up). */
    if (fabs(v_new) > s->p.vel_max[i]) {
      v_new = copysign(s->p.vel_max[i], v_new);
      sat |= 1u << i;
    }
    if (fabs(e_new) > s->p.offset_max[i]) {
      e_new = copysign(s->p.offset_max[i], e_new);
      if (v_new * e_new > 0.0) v_new = 0.0;
      sat |= 1u << (8 + i);
    }
    s->e[i] = e_new;
    s->e_dot[i] = v_new;
  }
  s->saturated = sat;
}

void tao_admittance_target_pose(const tao_pose_t *T_d, const double e[6], tao_pose_t *T_target) {
  double Re[9];
  tao_so3_exp(e + 3, Re);
  tao_mat3_mul(Re, T_d->R, T_target->R);
  for (int i = 0; i < 3; ++i) T_target->p[i] = T_d->p[i] + e[i];
}

void tao_admittance_twist(const tao_admittance_state_t *s, const tao_pose_t *T_d, const double twist_d[6],
                          const tao_pose_t *T_cmd, double twist_cmd[6]) {
  tao_pose_t T_target;
  double err[6];
  tao_admittance_target_pose(T_d, s->e, &T_target);
  tao_pose_error(&T_target, T_cmd, err);
  for (int i = 0; i < 6; ++i) twist_cmd[i] = twist_d[i] + s->e_dot[i] + s->p.k_track * err[i];
}
