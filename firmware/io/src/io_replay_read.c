#define _GNU_SOURCE
/* Reading a record log back (see tao/io_replay.h). */
#include <lcm/eventlog.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tao/io_chunk_lcm.h"
#include "tao/io_gains_lcm.h"
#include "tao/io_replay.h"
#include "tao_rec_chunk_t.h"
#include "tao_rec_gains_t.h"
#include "tao_rec_input_t.h"
#include "tao_rec_meta_t.h"
#include "tao_rec_output_t.h"
#include "tao_rec_chunk_v0_t.h"
#include "tao_rec_input_v0_t.h"

struct io_replay_reader {
  lcm_eventlog_t *log;
};

io_replay_reader_t *io_replay_open(const char *path, io_rec_meta_t *meta, char *err, size_t errlen) {
  memset(meta, 0, sizeof *meta);
  lcm_eventlog_t *log = lcm_eventlog_create(path, "r");
  if (!log) {
    snprintf(err, errlen, "cannot open log %s", path);
    return NULL;
  }
  lcm_eventlog_event_t *ev = lcm_eventlog_read_next_event(log);
  tao_rec_meta_t m;
  if (!ev || strcmp(ev->channel, "TAO_REC_META") != 0 || tao_rec_meta_t_decode(ev->data, 0, ev->datalen, &m) < 0) {
    snprintf(err, errlen, "%s: the first event is not a valid TAO_REC_META (not a firmware record log?)", path);
    if (ev) lcm_eventlog_free_event(ev);
    lcm_eventlog_destroy(log);
    return NULL;
  }
  snprintf(meta->firmware_version, sizeof meta->firmware_version, "%s", m.firmware_version);
  snprintf(meta->config_path, sizeof meta->config_path, "%s", m.config_path);
  meta->config_text = strdup(m.config_text);
  meta->narms = m.num_arms < 1 || m.num_arms > IO_NARMS ? 0 : m.num_arms;
  for (int a = 0; a < meta->narms; ++a) meta->arms[a] = m.arms[a];
  meta->period_us = m.period_us;
  meta->input_size = m.input_size;
  meta->output_size = m.output_size;
  meta->rt_mode = m.rt_mode;
  tao_rec_meta_t_decode_cleanup(&m);
  lcm_eventlog_free_event(ev);
  if (meta->narms == 0) {
    snprintf(err, errlen, "%s: meta names no arms", path);
    free(meta->config_text);
    meta->config_text = NULL;
    lcm_eventlog_destroy(log);
    return NULL;
  }
  io_replay_reader_t *r = (io_replay_reader_t *)calloc(1, sizeof *r);
  r->log = log;
  return r;
}

/* One decoder per record channel: the message into its plain record, validated. IO_REC_ERROR when it does not
 * decode or does not fit. */
typedef struct {
  int64_t *utime;
  io_rec_input_t *in;
  io_rec_chunk_t *chunk;
  io_rec_gains_t *gains;
  io_rec_output_t *out;
} rec_dst_t;

/* The fields every layout of tao.rec_input_t has (today's, and rec_input_v0_t: before the gripper). */
#define COPY_INPUT(in, m)                                       \
  do {                                                          \
    memset((in), 0, sizeof *(in));                              \
    *d->utime = (m).utime;                                      \
    (in)->cycle = (m).cycle;                                    \
    (in)->arm = (m).arm;                                        \
    (in)->feedback_fresh = (m).feedback_fresh;                  \
    (in)->joint_status = (m).joint_status;                      \
    (in)->wrench_status = (m).wrench_status;                    \
    (in)->commands = (m).commands;                              \
    memcpy((in)->q, (m).q, sizeof (in)->q);                     \
    memcpy((in)->qd, (m).qd, sizeof (in)->qd);                  \
    memcpy((in)->tau, (m).tau, sizeof (in)->tau);               \
    memcpy((in)->wrench_raw, (m).wrench_raw, sizeof (in)->wrench_raw); \
  } while (0)

/* A record of the layout before the gripper (tao.rec_input_v0_t, lcmtypes/tao_rec_v0.lcm): no gripper feedback. */
static io_rec_kind_t read_input_v0(const lcm_eventlog_event_t *ev, const rec_dst_t *d) {
  tao_rec_input_v0_t m;
  if (tao_rec_input_v0_t_decode(ev->data, 0, ev->datalen, &m) < 0) return IO_REC_ERROR;
  io_rec_kind_t kind = IO_REC_ERROR;
  if (m.num_joints == TAO_KIN_NJ) {
    COPY_INPUT(d->in, m);
    kind = IO_REC_INPUT;
  }
  tao_rec_input_v0_t_decode_cleanup(&m);
  return kind;
}

static io_rec_kind_t read_input(const lcm_eventlog_event_t *ev, const rec_dst_t *d) {
  tao_rec_input_t m;
  if (tao_rec_input_t_decode(ev->data, 0, ev->datalen, &m) < 0) return read_input_v0(ev, d);
  io_rec_kind_t kind = IO_REC_ERROR;
  if (m.num_joints == TAO_KIN_NJ) {
    io_rec_input_t *in = d->in;
    COPY_INPUT(in, m);
    in->gripper_opening = m.gripper_opening;
    in->gripper_force = m.gripper_force;
    in->gripper_status = m.gripper_status;
    in->gripper_fresh = m.gripper_fresh;
    kind = IO_REC_INPUT;
  }
  tao_rec_input_t_decode_cleanup(&m);
  return kind;
}
#undef COPY_INPUT

/* A chunk record before the gripper (tao.rec_chunk_v0_t): the chunk without its column, which reads as 0. */
static io_rec_kind_t read_chunk_v0(const lcm_eventlog_event_t *ev, const rec_dst_t *d) {
  tao_rec_chunk_v0_t m;
  if (tao_rec_chunk_v0_t_decode(ev->data, 0, ev->datalen, &m) < 0) return IO_REC_ERROR;
  static const double kNoColumn[TAO_CHUNK_MAX_FRAMES]; /* zeros; io_chunk_from_lcm copies at most MAX_FRAMES */
  const tao_chunk_v0_t *c = &m.chunk;
  const tao_chunk_t today = {.utime = c->utime, .seq = c->seq, .obs_utime = c->obs_utime, .obs_cycle = c->obs_cycle,
                             .arm = c->arm, .frame_period_us = c->frame_period_us, .num_frames = c->num_frames,
                             .num_joints = c->num_joints, .q_target = c->q_target, .wrench_d = c->wrench_d,
                             .gripper = (double *)kNoColumn, .p_contact = c->p_contact, .model_id = c->model_id};
  *d->utime = m.utime;
  d->chunk->cycle = m.cycle;
  io_chunk_from_lcm(&today, &d->chunk->chunk);
  d->chunk->chunk.rx_utime = m.rx_utime;
  tao_rec_chunk_v0_t_decode_cleanup(&m);
  return IO_REC_CHUNK;
}

static io_rec_kind_t read_chunk(const lcm_eventlog_event_t *ev, const rec_dst_t *d) {
  tao_rec_chunk_t m;
  if (tao_rec_chunk_t_decode(ev->data, 0, ev->datalen, &m) < 0) return read_chunk_v0(ev, d);
  *d->utime = m.utime;
  d->chunk->cycle = m.cycle;
  io_chunk_from_lcm(&m.chunk, &d->chunk->chunk);
  d->chunk->chunk.rx_utime = m.rx_utime;
  tao_rec_chunk_t_decode_cleanup(&m);
  return IO_REC_CHUNK;
}

static io_rec_kind_t read_gains(const lcm_eventlog_event_t *ev, const rec_dst_t *d) {
  tao_rec_gains_t m;
  if (tao_rec_gains_t_decode(ev->data, 0, ev->datalen, &m) < 0) return IO_REC_ERROR;
  *d->utime = m.utime;
  d->gains->cycle = m.cycle;
  io_gains_fill(&m.gains, &d->gains->gains);
  tao_rec_gains_t_decode_cleanup(&m);
  return IO_REC_GAINS;
}

static io_rec_kind_t read_output(const lcm_eventlog_event_t *ev, const rec_dst_t *d) {
  tao_rec_output_t m;
  if (tao_rec_output_t_decode(ev->data, 0, ev->datalen, &m) < 0) return IO_REC_ERROR;
  io_rec_kind_t kind = IO_REC_ERROR;
  if (m.num_joints == TAO_KIN_NJ && m.raw_size >= 0 && m.raw_size <= IO_REC_RAW_MAX) {
    io_rec_output_t *out = d->out;
    *d->utime = m.utime;
    out->head = (io_arm_head_t){.cycle = m.cycle, .arm = m.arm, .gate = m.gate, .mode = m.mode, .faults = m.faults};
    memcpy(out->q_cmd, m.q_cmd, sizeof out->q_cmd);
    out->raw_size = m.raw_size;
    memcpy(out->raw, m.raw, (size_t)m.raw_size);
    kind = IO_REC_OUTPUT;
  }
  tao_rec_output_t_decode_cleanup(&m);
  return kind;
}

static const struct {
  const char *channel;
  io_rec_kind_t (*read)(const lcm_eventlog_event_t *ev, const rec_dst_t *d);
} kRecordChannels[] = {{"TAO_REC_INPUT", read_input}, {"TAO_REC_CHUNK", read_chunk}, {"TAO_REC_GAINS", read_gains},
                       {"TAO_REC_OUTPUT", read_output}};

io_rec_kind_t io_replay_next(io_replay_reader_t *r, int64_t *utime, io_rec_input_t *in, io_rec_chunk_t *chunk,
                             io_rec_gains_t *gains, io_rec_output_t *out) {
  const rec_dst_t dst = {utime, in, chunk, gains, out};
  for (;;) {
    lcm_eventlog_event_t *ev = lcm_eventlog_read_next_event(r->log);
    if (!ev) return IO_REC_END;
    io_rec_kind_t kind = IO_REC_NONE; /* other channels (published messages) are skipped */
    for (size_t i = 0; i < sizeof kRecordChannels / sizeof kRecordChannels[0]; ++i)
      if (!strcmp(ev->channel, kRecordChannels[i].channel)) kind = kRecordChannels[i].read(ev, &dst);
    lcm_eventlog_free_event(ev);
    if (kind != IO_REC_NONE) return kind;
  }
}

void io_replay_close(io_replay_reader_t *r, io_rec_meta_t *meta) {
  if (r) {
    lcm_eventlog_destroy(r->log);
    free(r);
  }
  if (meta) {
    free(meta->config_text);
    meta->config_text = NULL;
  }
}
