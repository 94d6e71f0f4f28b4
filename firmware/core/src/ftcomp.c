/* ftcomp.c — step 2 of the control cycle: wrist F/T compensation (see tao/ftcomp.h). */
#include "tao/ftcomp.h"

#include <math.h>
#include <string.h>

#include "tao/kin_math.h"

static const double kPi = 3.14159265358979323846;

int tao_ftcomp_init(tao_ftcomp_state_t *s, const tao_ftcomp_params_t *p, double dt_s) {
  if (!(dt_s > 0.0) || !(p->lpf_cutoff_hz > 0.0) || !(p->lpf_cutoff_hz < 0.4 / dt_s) || p->rezero_samples < 1 ||
      !(p->tool_mass >= 0.0))
    return -1;
  memset(s, 0, sizeof(*s));
  s->p = *p;
  /* 2nd-order Butterworth by the bilinear transform, cutoff pre-warped so |H(f_c)| = 1/sqrt(2) exactly. */
  const double k = tan(kPi * p->lpf_cutoff_hz * dt_s);
  const double norm = 1.0 / (1.0 + sqrt(2.0) * k + k * k);
  s->b0 = k * k * norm;
  s->b1 = 2.0 * s->b0;
  s->b2 = s->b0;
  s->a1 = 2.0 * (k * k - 1.0) * norm;
  s->a2 = (1.0 - sqrt(2.0) * k + k * k) * norm;
  memcpy(s->bias_sensor, p->bias_sensor, sizeof(s->bias_sensor));
  return 0;
}

void tao_ftcomp_gravity_wrench_sensor(const tao_ftcomp_params_t *p, const double R_base_sensor[9],
                                      double wrench_gravity_sensor[6]) {
  /* Weight m g acts at the CoM; the sensor reads it in its own axes: f = R^T m g, tau = c x f. */
  const double weight_base[3] = {p->tool_mass * p->gravity_base[0], p->tool_mass * p->gravity_base[1],
                                 p->tool_mass * p->gravity_base[2]};
  tao_mat3t_vec(R_base_sensor, weight_base, wrench_gravity_sensor);
  tao_cross3(p->tool_com_sensor, wrench_gravity_sensor, wrench_gravity_sensor + 3);
}

void tao_ftcomp_compensate_sensor(const tao_ftcomp_params_t *p, const double bias_sensor[6],
                                  const double wrench_raw_sensor[6], const double R_base_sensor[9],
                                  double wrench_comp_sensor[6]) {
  double g[6];
  tao_ftcomp_gravity_wrench_sensor(p, R_base_sensor, g);
  for (int i = 0; i < 6; ++i) wrench_comp_sensor[i] = wrench_raw_sensor[i] - bias_sensor[i] - g[i];
}

void tao_ftcomp_sensor_to_ctrl(const tao_pose_t *T_base_sensor, const double p_base_tcp[3],
                               const double wrench_sensor[6], double wrench_ctrl[6]) {
  /* Rotate into base axes, then move the moment's reference point: tau_tcp = tau_s + (p_s - p_tcp) x f. */
  double f[3], tau[3], r[3], rxf[3];
  tao_mat3_vec(T_base_sensor->R, wrench_sensor, f);
  tao_mat3_vec(T_base_sensor->R, wrench_sensor + 3, tau);
  for (int i = 0; i < 3; ++i) r[i] = T_base_sensor->p[i] - p_base_tcp[i];
  tao_cross3(r, f, rxf);
  for (int i = 0; i < 3; ++i) {
    wrench_ctrl[i] = f[i];
    wrench_ctrl[3 + i] = tau[i] + rxf[i];
  }
}

void tao_ftcomp_request_rezero(tao_ftcomp_state_t *s) {
  memset(s->rezero_sum, 0, sizeof(s->rezero_sum));
  s->rezero_count = 0;
  s->rezero_active = 1;
}

void tao_ftcomp_step(tao_ftcomp_state_t *s, const double wrench_raw_sensor[6], const tao_pose_t *T_base_sensor,
                     const double p_base_tcp[3], double wrench_ctrl[6]) {
  if (s->rezero_active) {
    /* The bias is what remains of the reading once the tool's weight is removed, averaged over the window. */
    double g[6];
    tao_ftcomp_gravity_wrench_sensor(&s->p, T_base_sensor->R, g);
    for (int i = 0; i < 6; ++i) s->rezero_sum[i] += wrench_raw_sensor[i] - g[i];
    if (++s->rezero_count >= s->p.rezero_samples) {
      for (int i = 0; i < 6; ++i) s->bias_sensor[i] = s->rezero_sum[i] / (double)s->rezero_count;
      s->rezero_active = 0;
      s->rezero_done++;
    }
  }
  double x[6], y[6];
  tao_ftcomp_compensate_sensor(&s->p, s->bias_sensor, wrench_raw_sensor, T_base_sensor->R, x);
  if (!s->primed) {
    /* Start the filter in its steady state for the first sample: no start-up transient, no false contact. */
    for (int i = 0; i < 6; ++i) {
      s->z1[i] = (1.0 - s->b0) * x[i];
      s->z2[i] = (s->b2 - s->a2) * x[i];
    }
    s->primed = 1;
  }
  for (int i = 0; i < 6; ++i) { /* direct form II transposed */
    y[i] = s->b0 * x[i] + s->z1[i];
    s->z1[i] = s->b1 * x[i] - s->a1 * y[i] + s->z2[i];
    s->z2[i] = s->b2 * x[i] - s->a2 * y[i];
  }
  tao_ftcomp_sensor_to_ctrl(T_base_sensor, p_base_tcp, y, wrench_ctrl);
}
