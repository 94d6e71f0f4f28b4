/* gripper.c — the chunk's gripper stream: reference, limits, hold (tao/gripper.h). */
#include "tao/gripper.h"

#include <math.h>
#include <string.h>

static double clamp(double v, double lo, double hi) { return v < lo ? lo : v > hi ? hi : v; }

void tao_gripper_init(tao_gripper_state_t *s, const tao_gripper_params_t *p, double dt_s) {
  memset(s, 0, sizeof *s);
  s->p = *p;
  s->dt = dt_s;
}

void tao_gripper_start(tao_gripper_state_t *s, double opening_m) {
  if (s->started || !isfinite(opening_m)) return;
  s->cmd = clamp(opening_m, 0.0, s->p.opening_max);
  s->ref = s->cmd;
  s->started = 1;
}

int tao_gripper_check(const tao_gripper_state_t *s, const tao_core_chunk_t *c) {
  if (s->p.opening_max <= 0.0) return 0; /* no gripper: the form check is all */
  for (int32_t k = 0; k < c->num_frames && k < TAO_CHUNK_MAX_FRAMES; ++k)
    if (!(c->gripper[k] <= s->p.opening_max)) return -1;
  return 0;
}

void tao_gripper_offer(tao_gripper_state_t *s, const tao_core_chunk_t *c) {
  s->has_ref = 1;
  s->t_obs_us = c->t_obs_us;
  s->period_us = c->frame_period_us;
  s->num = c->num_frames;
  memcpy(s->frames, c->gripper, sizeof(double) * (size_t)c->num_frames);
}

/* The column at t_us: linear between the frames around it, held beyond the first and the last. */
static double column_at(const tao_gripper_state_t *s, int64_t t_us) {
  const double u = (double)(t_us - s->t_obs_us) / (double)s->period_us; /* frames since frame 0 */
  if (!(u > 0.0)) return s->frames[0];
  if (u >= (double)(s->num - 1)) return s->frames[s->num - 1];
  const int32_t k = (int32_t)u;
  const double w = u - (double)k;
  return s->frames[k] + w * (s->frames[k + 1] - s->frames[k]);
}

tao_gripper_mode_t tao_gripper_step(tao_gripper_state_t *s, int64_t t_us, int follow) {
  s->limited = 0;
  if (!s->started) return TAO_GRIPPER_NONE;
  if (!follow || !s->has_ref) {
    s->ref = s->cmd;
    return TAO_GRIPPER_HOLD;
  }
  s->ref = clamp(column_at(s, t_us), 0.0, s->p.opening_max);
  const double max_step = s->p.rate_max * s->dt; /* [m] per cycle */
  const double d = s->ref - s->cmd;
  s->limited = fabs(d) > max_step;
  s->cmd = s->limited ? s->cmd + (d > 0.0 ? max_step : -max_step) : s->ref;
  return TAO_GRIPPER_FOLLOW;
}
