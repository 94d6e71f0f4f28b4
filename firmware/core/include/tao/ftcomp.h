/* tao/ftcomp.h — step 2 of the control cycle (ARCHITECTURE.md): wrist F/T compensation (paper Sec. III-A).
 *
 *   raw wrench (sensor frame) - bias - tool gravity wrench  -> 2nd-order Butterworth low-pass
 *   -> expressed in the controller frame (base-frame axes, reference point = tool centre point).
 *
 * Sign convention: the compensated wrench is the wrench the ENVIRONMENT applies on the tool
 * (what the sensor reads once bias and the tool's own weight are removed), force [N] then torque [Nm].
 * The bias can be re-captured on command (re-zero) while out of contact: real sensors drift tens of
 * newtons over a session, and drift causes false contacts.
 */
#ifndef TAO_FTCOMP_H
#define TAO_FTCOMP_H

#include <stdint.h>

#include "tao/kin.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  double bias_sensor[6];     /* calibrated sensor bias at start, sensor frame [N,N,N,Nm,Nm,Nm] */
  double tool_mass;          /* everything the sensor carries (mount + tool) [kg], >= 0 */
  double tool_com_sensor[3]; /* its centre of mass in the sensor frame [m] */
  double gravity_base[3];    /* gravity in the base frame [m/s^2], e.g. (0, 0, -9.81) */
  double lpf_cutoff_hz;      /* 2nd-order Butterworth cutoff [Hz], 0 < f_c < 0.4 / dt */
  uint32_t rezero_samples;   /* bias re-capture averages this many cycles [-], >= 1 */
} tao_ftcomp_params_t;

typedef struct {
  tao_ftcomp_params_t p;
  /* Filter: biquad coefficients (bilinear transform with pre-warping), direct form II transposed. */
  double b0, b1, b2, a1, a2;
  double z1[6], z2[6];
  int primed;                /* 0 until the first sample sets the filter to its steady state */
  /* States */
  double bias_sensor[6];     /* bias in use [N, Nm] */
  double rezero_sum[6];      /* running sum of (raw - gravity) during a re-capture */
  uint32_t rezero_count;     /* samples summed so far */
  int rezero_active;         /* 1 while a re-capture runs */
  uint32_t rezero_done;      /* number of completed re-captures */
} tao_ftcomp_state_t;

/* 0 on success, -1 on invalid parameters (state untouched). */
int tao_ftcomp_init(tao_ftcomp_state_t *s, const tao_ftcomp_params_t *p, double dt_s);

/* Gravity wrench of the carried mass, as the sensor reads it, in the sensor frame [N, Nm]. Pure. */
void tao_ftcomp_gravity_wrench_sensor(const tao_ftcomp_params_t *p, const double R_base_sensor[9],
                                      double wrench_gravity_sensor[6]);

/* Unfiltered compensation: raw - bias - gravity, sensor frame. Pure (used by the step and by tests). */
void tao_ftcomp_compensate_sensor(const tao_ftcomp_params_t *p, const double bias_sensor[6],
                                  const double wrench_raw_sensor[6], const double R_base_sensor[9],
                                  double wrench_comp_sensor[6]);

/* Re-express a wrench measured about the sensor origin (sensor axes) about the tool centre point, base axes. */
void tao_ftcomp_sensor_to_ctrl(const tao_pose_t *T_base_sensor, const double p_base_tcp[3],
                               const double wrench_sensor[6], double wrench_ctrl[6]);

/* Start a bias re-capture (the caller checks the arm is out of contact). */
void tao_ftcomp_request_rezero(tao_ftcomp_state_t *s);

/* One cycle. Inputs must be finite (the core checks at its door). Writes the filtered, compensated
 * wrench in the controller frame. */
void tao_ftcomp_step(tao_ftcomp_state_t *s, const double wrench_raw_sensor[6], const tao_pose_t *T_base_sensor,
                     const double p_base_tcp[3], double wrench_ctrl[6]);

#ifdef __cplusplus
}
#endif
#endif /* TAO_FTCOMP_H */
