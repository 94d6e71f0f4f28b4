/* LCM tao_chunk_t <-> io_chunk_t (see tao/io_chunk_lcm.h). */
#include "tao/io_chunk_lcm.h"

#include <string.h>

_Static_assert(TAO_CHUNK_MAX_FRAMES == TAO_CHUNK_T_MAX_FRAMES, "the core's frame bound is tao.chunk_t.MAX_FRAMES");

static int32_t clamp_count(int32_t n, int32_t max) { return n < 0 ? 0 : n > max ? max : n; }

void io_chunk_from_lcm(const tao_chunk_t *m, io_chunk_t *out) {
  memset(out, 0, sizeof *out);
  out->utime = m->utime;
  out->arm = m->arm;
  if (m->model_id) strncpy(out->model_id, m->model_id, sizeof out->model_id - 1);
  tao_core_chunk_t *c = &out->chunk;
  c->seq = m->seq;
  c->t_obs_us = m->obs_utime;
  c->obs_cycle = m->obs_cycle;
  c->frame_period_us = m->frame_period_us;
  c->num_frames = m->num_frames;
  c->num_joints = m->num_joints;
  c->p_contact = m->p_contact;
  const int32_t nk = clamp_count(m->num_frames, TAO_CHUNK_MAX_FRAMES), nj = clamp_count(m->num_joints, TAO_KIN_NJ);
  if (m->gripper) memcpy(c->gripper, m->gripper, sizeof(double) * (size_t)nk);
  if (!m->q_target || !m->wrench_d) return;
  for (int32_t k = 0; k < nk; ++k) {
    if (m->q_target[k]) memcpy(c->q_target[k], m->q_target[k], sizeof(double) * (size_t)nj);
    if (m->wrench_d[k]) memcpy(c->wrench_d[k], m->wrench_d[k], sizeof c->wrench_d[k]);
  }
}

tao_chunk_t io_chunk_to_lcm(const io_chunk_t *c, double *rows_q[], double *rows_w[]) {
  const tao_core_chunk_t *k = &c->chunk;
  for (int32_t f = 0; f < k->num_frames; ++f) {
    rows_q[f] = (double *)k->q_target[f];
    rows_w[f] = (double *)k->wrench_d[f];
  }
  return (tao_chunk_t){.utime = c->utime, .seq = k->seq, .obs_utime = k->t_obs_us, .obs_cycle = k->obs_cycle,
                       .arm = (int8_t)c->arm, .frame_period_us = k->frame_period_us, .num_frames = k->num_frames,
                       .num_joints = TAO_KIN_NJ, .q_target = rows_q, .wrench_d = rows_w,
                       .gripper = (double *)k->gripper, .p_contact = k->p_contact, .model_id = (char *)c->model_id};
}
