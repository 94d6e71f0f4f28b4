#define _GNU_SOURCE
/* Reading a record log back (see tao/io_replay.h). LCM side only: the core's headers stay out of this file. */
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

io_rec_kind_t io_replay_next(io_replay_reader_t *r, int64_t *utime, io_rec_input_t *in, io_rec_chunk_t *chunk,
                             io_rec_gains_t *gains, io_rec_output_t *out) {
  for (;;) {
    lcm_eventlog_event_t *ev = lcm_eventlog_read_next_event(r->log);
    if (!ev) return IO_REC_END;
    io_rec_kind_t kind = IO_REC_NONE;
    if (!strcmp(ev->channel, "TAO_REC_INPUT")) {
      tao_rec_input_t m;
      if (tao_rec_input_t_decode(ev->data, 0, ev->datalen, &m) < 0) {
        kind = IO_REC_ERROR;
      } else if (m.num_joints != IO_NJ) {
        tao_rec_input_t_decode_cleanup(&m);
        kind = IO_REC_ERROR;
      } else {
        memset(in, 0, sizeof *in);
        *utime = m.utime;
        in->cycle = m.cycle;
        in->arm = m.arm;
        in->feedback_fresh = m.feedback_fresh;
        in->joint_status = m.joint_status;
        in->wrench_status = m.wrench_status;
        in->commands = m.commands;
        memcpy(in->q, m.q, sizeof in->q);
        memcpy(in->qd, m.qd, sizeof in->qd);
        memcpy(in->tau, m.tau, sizeof in->tau);
        memcpy(in->wrench_raw, m.wrench_raw, sizeof in->wrench_raw);
        tao_rec_input_t_decode_cleanup(&m);
        kind = IO_REC_INPUT;
      }
    } else if (!strcmp(ev->channel, "TAO_REC_CHUNK")) {
      tao_rec_chunk_t m;
      if (tao_rec_chunk_t_decode(ev->data, 0, ev->datalen, &m) < 0) {
        kind = IO_REC_ERROR;
      } else {
        *utime = m.utime;
        chunk->cycle = m.cycle;
        const io_chunk_view_t v = io_chunk_view_of(&m.chunk);
        io_chunk_fill(&v, &chunk->chunk);
        chunk->chunk.rx_utime = m.rx_utime;
        tao_rec_chunk_t_decode_cleanup(&m);
        kind = IO_REC_CHUNK;
      }
    } else if (!strcmp(ev->channel, "TAO_REC_GAINS")) {
      tao_rec_gains_t m;
      if (tao_rec_gains_t_decode(ev->data, 0, ev->datalen, &m) < 0) {
        kind = IO_REC_ERROR;
      } else {
        *utime = m.utime;
        gains->cycle = m.cycle;
        io_gains_fill(&m.gains, &gains->gains);
        tao_rec_gains_t_decode_cleanup(&m);
        kind = IO_REC_GAINS;
      }
    } else if (!strcmp(ev->channel, "TAO_REC_OUTPUT")) {
      tao_rec_output_t m;
      if (tao_rec_output_t_decode(ev->data, 0, ev->datalen, &m) < 0) {
        kind = IO_REC_ERROR;
      } else if (m.num_joints != IO_NJ || m.raw_size < 0 || m.raw_size > IO_REC_RAW_MAX) {
        tao_rec_output_t_decode_cleanup(&m);
        kind = IO_REC_ERROR;
      } else {
        *utime = m.utime;
        out->cycle = m.cycle;
        out->arm = m.arm;
        out->mode = m.mode;
        out->gate = m.gate;
        out->faults = m.faults;
        memcpy(out->q_cmd, m.q_cmd, sizeof out->q_cmd);
        out->raw_size = m.raw_size;
        memcpy(out->raw, m.raw, (size_t)m.raw_size);
        tao_rec_output_t_decode_cleanup(&m);
        kind = IO_REC_OUTPUT;
      }
    }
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
