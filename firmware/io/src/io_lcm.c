/* The io thread: LCM receive + validation, LCM publish, record log (see tao/io_lcm.h). Not on the 1 kHz path:
 * allocation and blocking calls are allowed here, never in the functions marked "loop side". */
#define _GNU_SOURCE
#include "tao/io_lcm.h"
#include "tao/io_chunk_lcm.h"
#include "tao/io_gains_lcm.h"

#include <errno.h>
#include <lcm/eventlog.h>
#include <lcm/lcm.h>
#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "tao/io_operator.h"
#include "tao/io_rt.h"
#include "tao/io_spsc.h"
#include "tao_chunk_t.h"
#include "tao_event_t.h"
#include "tao_gains_t.h"
#include "tao_io_stats_t.h"
#include "tao_rec_chunk_t.h"
#include "tao_rec_gains_t.h"
#include "tao_rec_input_t.h"
#include "tao_rec_meta_t.h"
#include "tao_rec_output_t.h"
#include "tao_state_t.h"
#include "tao_telemetry_batch_t.h"
#include "tao_telemetry_t.h"

const char *const io_arm_name[IO_NARMS] = {"RIGHT", "LEFT"};

enum { kChunkRing = 8, kGainsRing = 4, kChunkRecRing = 32, kEncodeBuf = 1 << 16 };

typedef struct {
  io_lcm_t *io;
  int a; /* arm index, core order */
} rx_ctx_t;

struct io_lcm {
  lcm_t *lcm;
  lcm_eventlog_t *log;
  pthread_t thread;
  int thread_started;
  int rx_fifo_errno; /* cfg.rx_priority > 0: 0 = granted */
  _Atomic int stop;
  int narms;
  int arms[IO_NARMS];
  rx_ctx_t rx_ctx[IO_NARMS];
  lcm_subscription_t *subs[IO_NARMS], *subs_gains[IO_NARMS];
  /* operator commands in (TAO_OPERATOR_<ARM>): LCM thread ORs accepted bits in, the loop takes them */
  lcm_subscription_t *op_subs[IO_NARMS];
  int64_t op_last_seq[IO_NARMS];      /* LCM thread only */
  _Atomic uint32_t op_bits[IO_NARMS];
  _Atomic int64_t op_seq[IO_NARMS];   /* seq of the newest accepted */
  _Atomic int64_t op_ok, op_rej;
  /* chunks in: LCM thread -> loop */
  io_spsc_t chunk_q[IO_NARMS];
  io_chunk_t *chunk_store[IO_NARMS];
  io_chunk_history_t hist[IO_NARMS];
  io_chunk_t rx_scratch; /* where a chunk is decoded and checked when its ring is full */
  /* gain changes in: LCM thread -> loop */
  io_spsc_t gains_q[IO_NARMS];
  io_gains_t *gains_store[IO_NARMS];
  _Atomic int64_t gains_ok, gains_rej;
  /* everything out: loop -> LCM thread */
  io_spsc_t out_q;
  io_out_t *out_store;
  io_spsc_t chunk_rec_q; /* chunks delivered to the core, for the record (big slots, few of them) */
  io_rec_chunk_t *chunk_rec_store;
  int wait_when_full;
  _Atomic int64_t out_dropped;
  /* counters, written by the LCM thread only */
  _Atomic int64_t rx_ok;
  _Atomic int64_t rx_rej[IO_CHUNK_NREASONS];
  /* publish side */
  int64_t seq_state[IO_NARMS], seq_telem[IO_NARMS], seq_telem_batch[IO_NARMS], seq_event, seq_stats, seq_rec;
  int telem_batch;                                       /* samples per message */
  int telem_n[IO_NARMS];                                 /* samples waiting in the batch */
  io_telemetry_t telem_buf[IO_NARMS][IO_TELEMETRY_BATCH_MAX];
  int64_t telem_utime[IO_NARMS][IO_TELEMETRY_BATCH_MAX];
  unsigned char *buf;
  char chan_state[IO_NARMS][32], chan_telem[IO_NARMS][32];
};

/* ---------------------------------------------------------------------------------------------- raw pre-check */
static int64_t be_i32(const unsigned char *p) {
  return (int32_t)(((uint32_t)p[0] << 24) | ((uint32_t)p[1] << 16) | ((uint32_t)p[2] << 8) | (uint32_t)p[3]);
}

/* Layout of an encoded tao_chunk_t: fingerprint(8) utime seq obs_utime obs_cycle(4x8) arm(1)
 * frame_period_us num_frames num_joints(3x4) q_target(K*7*8) wrench_d(K*6*8) gripper(K*8) p_contact(8)
 * model_id(4+n+1). */
enum { kOffNumFrames = 8 + 32 + 1 + 4, kOffNumJoints = kOffNumFrames + 4, kHeader = kOffNumJoints + 4, kMaxModelId = 256 };

io_chunk_reason_t io_chunk_precheck(const void *buf, size_t len) {
  const unsigned char *p = (const unsigned char *)buf;
  if (!p || len < (size_t)kHeader) return IO_CHUNK_REJ_DECODE;
  int64_t k = be_i32(p + kOffNumFrames), nj = be_i32(p + kOffNumJoints);
  if (k < 1 || k > TAO_CHUNK_MAX_FRAMES || nj != TAO_KIN_NJ) return IO_CHUNK_REJ_SIZE;
  /* The string model_id ends the message: its length prefix (incl. NUL) must account for the rest exactly.
   * lcm's C decoder trusts it (a negative length memcpy()s gigabytes), so it is checked here first. */
  size_t off_str = (size_t)kHeader + (size_t)(k * (TAO_KIN_NJ + 6 + 1) * 8) + 8;
  if (len < off_str + 4 + 1) return IO_CHUNK_REJ_DECODE;
  int64_t slen = be_i32(p + off_str);
  if (slen < 1 || slen > kMaxModelId || len != off_str + 4 + (size_t)slen) return IO_CHUNK_REJ_DECODE;
  if (p[len - 1] != 0) return IO_CHUNK_REJ_DECODE; /* lcm copies the string as is: it must end in NUL */
  return IO_CHUNK_OK;
}

/* ---------------------------------------------------------------------------------------------- receive */
static void count_reject(io_lcm_t *io, io_chunk_reason_t r) { atomic_fetch_add(&io->rx_rej[r], 1); }

static void on_chunk(const lcm_recv_buf_t *rbuf, const char *channel, void *user) {
  (void)channel;
  rx_ctx_t *ctx = (rx_ctx_t *)user;
  io_lcm_t *io = ctx->io;
  io_chunk_reason_t r = io_chunk_precheck(rbuf->data, rbuf->data_size);
  if (r != IO_CHUNK_OK) {
    count_reject(io, r);
    return;
  }
  tao_chunk_t msg;
  if (tao_chunk_t_decode(rbuf->data, 0, (int)rbuf->data_size, &msg) < 0) {
    count_reject(io, IO_CHUNK_REJ_DECODE);
    return;
  }
  io_chunk_t *slot = (io_chunk_t *)io_spsc_push_begin(&io->chunk_q[ctx->a]);
  io_chunk_t *dst = slot ? slot : &io->rx_scratch; /* checked even when full: the reason counted is the real one */
  io_chunk_from_lcm(&msg, dst);
  tao_chunk_t_decode_cleanup(&msg);
  r = io_chunk_check(dst, io->arms[ctx->a], &io->hist[ctx->a]);
  if (r != IO_CHUNK_OK) {
    count_reject(io, r);
    return;
  }
  dst->rx_utime = io_now_ns() / 1000;
  if (!slot) {
    count_reject(io, IO_CHUNK_REJ_OVERFLOW);
    return;
  }
  io_spsc_push_commit(&io->chunk_q[ctx->a]);
  atomic_fetch_add(&io->rx_ok, 1);
}

/* Layout of an encoded tao_gains_t: fingerprint(8) utime seq(2x8) arm(1) M D K(3x6x8) eta blend_time ramp_s(3x8)
 * source(4+n+1): fixed but for the string, whose length prefix lcm's decoder trusts. */
enum { kGainsOffStr = 8 + 16 + 1 + 144 + 24, kGainsMaxSource = 256 };

int io_gains_precheck(const void *buf, size_t len) {
  const unsigned char *p = (const unsigned char *)buf;
  if (!p || len < (size_t)kGainsOffStr + 4 + 1) return -1;
  int64_t slen = be_i32(p + kGainsOffStr);
  if (slen < 1 || slen > kGainsMaxSource || len != (size_t)kGainsOffStr + 4 + (size_t)slen) return -1;
  return p[len - 1] == 0 ? 0 : -1;
}

static void on_gains(const lcm_recv_buf_t *rbuf, const char *channel, void *user) {
  (void)channel;
  rx_ctx_t *ctx = (rx_ctx_t *)user;
  io_lcm_t *io = ctx->io;
  tao_gains_t msg;
  if (io_gains_precheck(rbuf->data, rbuf->data_size) != 0 ||
      tao_gains_t_decode(rbuf->data, 0, (int)rbuf->data_size, &msg) < 0) {
    atomic_fetch_add(&io->gains_rej, 1);
    return;
  }
  io_gains_t *slot = (io_gains_t *)io_spsc_push_begin(&io->gains_q[ctx->a]);
  if (msg.arm != io->arms[ctx->a] || !slot) { /* another arm's change on this channel, or the loop fell behind */
    tao_gains_t_decode_cleanup(&msg);
    atomic_fetch_add(&io->gains_rej, 1);
    return;
  }
  io_gains_fill(&msg, slot);
  tao_gains_t_decode_cleanup(&msg);
  io_spsc_push_commit(&io->gains_q[ctx->a]);
  atomic_fetch_add(&io->gains_ok, 1);
}

static tao_gains_t gains_to_lcm(const io_gains_t *g) {
  tao_gains_t m;
  memset(&m, 0, sizeof m);
  m.utime = g->utime;
  m.seq = g->seq;
  m.arm = (int8_t)g->arm;
  memcpy(m.M, g->M, sizeof m.M);
  memcpy(m.D, g->D, sizeof m.D);
  memcpy(m.K, g->K, sizeof m.K);
  m.eta = g->eta;
  m.blend_time = g->blend_time;
  m.ramp_s = g->ramp_s;
  m.source = (char *)g->source;
  return m;
}

static void on_operator(const lcm_recv_buf_t *rbuf, const char *channel, void *user) {
  (void)channel;
  rx_ctx_t *ctx = (rx_ctx_t *)user;
  io_lcm_t *io = ctx->io;
  io_operator_cmd_t cmd;
  const io_operator_reason_t r = io_operator_parse(rbuf->data, rbuf->data_size, io->arms[ctx->a],
                                                   &io->op_last_seq[ctx->a], &cmd);
  if (r != IO_OP_OK) {
    atomic_fetch_add(&io->op_rej, 1);
    fprintf(stderr, "[tao_firmware] operator command on %s rejected: %s\n", channel, io_operator_reason_name(r));
    return;
  }
  atomic_fetch_add(&io->op_ok, 1);
  atomic_store(&io->op_seq[ctx->a], cmd.seq);
  atomic_fetch_or(&io->op_bits[ctx->a], cmd.command);
}

/* ---------------------------------------------------------------------------------------------- publish + log */
/* One event of the record log: an encoded message on `channel`, stamped with the firmware time [us]. */
static int log_event(lcm_eventlog_t *log, const char *channel, int64_t utime, void *data, int len) {
  lcm_eventlog_event_t ev;
  memset(&ev, 0, sizeof ev);
  ev.timestamp = utime;
  ev.channellen = (int32_t)strlen(channel);
  ev.channel = (char *)channel;
  ev.datalen = len;
  ev.data = data;
  return lcm_eventlog_write_event(log, &ev);
}

static void emit(io_lcm_t *io, const char *channel, int64_t utime, int publish, int log, int len) {
  if (len < 0) return;
  if (publish) lcm_publish(io->lcm, channel, io->buf, (unsigned)len);
  if (log && io->log) log_event(io->log, channel, utime, io->buf, len);
}

static void emit_telemetry(io_lcm_t *io, int a) {
  const int n = io->telem_n[a];
  if (n <= 0) return;
  tao_telemetry_t samples[IO_TELEMETRY_BATCH_MAX];
  for (int i = 0; i < n; ++i) {
    const io_telemetry_t *t = &io->telem_buf[a][i];
    tao_telemetry_t *m = &samples[i];
    *m = (tao_telemetry_t){.utime = io->telem_utime[a][i], .seq = io->seq_telem[a]++, .cycle = t->head.cycle,
                           .arm = t->head.arm, .num_joints = TAO_KIN_NJ, .q = (double *)t->q, .qd = (double *)t->qd,
                           .q_pos = (double *)t->q_pos, .q_cmd = (double *)t->q_cmd, .gate = t->head.gate,
                           .blend_s = t->blend_s, .mode = t->head.mode, .faults = t->head.faults,
                           .step_ns = t->step_ns, .wake_late_ns = t->wake_late_ns};
    memcpy(m->wrench_ext, t->wrench_ext, sizeof m->wrench_ext);
    memcpy(m->wrench_d, t->wrench_d, sizeof m->wrench_d);
    memcpy(m->wrench_raw, t->wrench_raw, sizeof m->wrench_raw);
  }
  const int64_t utime = io->telem_utime[a][n - 1];
  tao_telemetry_batch_t b = {.utime = utime, .seq = io->seq_telem_batch[a]++, .arm = samples[0].arm,
                             .num_samples = n, .samples = samples};
  emit(io, io->chan_telem[a], utime, 1, 1, tao_telemetry_batch_t_encode(io->buf, 0, kEncodeBuf, &b));
  io->telem_n[a] = 0;
}

static void handle_out(io_lcm_t *io, const io_out_t *o) {
  int len = -1;
  switch (o->kind) {
    case IO_OUT_STATE: {
      const io_state_t *s = &o->u.state;
      int a = s->head.arm >= 0 && s->head.arm < IO_NARMS ? s->head.arm : 0;
      /* The telemetry up to this state's cycle goes out before it (a short batch): a policy that answers the
       * state (lockstep: the firmware waits for it right after this) has the wrench history up to its cycle. */
      emit_telemetry(io, a);
      tao_state_t m = {.utime = o->utime, .seq = io->seq_state[a]++, .cycle = s->head.cycle, .arm = s->head.arm,
                       .num_joints = TAO_KIN_NJ, .q = (double *)s->q, .qd = (double *)s->qd,
                       .q_cmd = (double *)s->q_cmd, .gate = s->head.gate, .mode = s->head.mode,
                       .faults = s->head.faults, .chunk_seq = s->chunk_seq, .chunk_request = s->chunk_request,
                       .gripper_opening = s->gripper_opening, .gripper_force = s->gripper_force,
                       .gripper_cmd = s->gripper_cmd};
      memcpy(m.wrench_ext, s->wrench_ext, sizeof m.wrench_ext);
      memcpy(m.p_tool, s->p_tool, sizeof m.p_tool);
      memcpy(m.R_tool, s->R_tool, sizeof m.R_tool);
      len = tao_state_t_encode(io->buf, 0, kEncodeBuf, &m);
      emit(io, io->chan_state[a], o->utime, 1, 1, len);
      break;
    }
    case IO_OUT_TELEMETRY: {
      /* Collected here, off the control loop; a full batch goes out as one message (count-based and cut at each
       * state, so the batches, like everything in the log, depend on the cycles alone). */
      const io_telemetry_t *t = &o->u.telemetry;
      int a = t->head.arm >= 0 && t->head.arm < IO_NARMS ? t->head.arm : 0;
      io->telem_buf[a][io->telem_n[a]] = *t;
      io->telem_utime[a][io->telem_n[a]] = o->utime;
      if (++io->telem_n[a] >= io->telem_batch) emit_telemetry(io, a);
      break;
    }
    case IO_OUT_EVENT: {
      const io_event_t *e = &o->u.event;
      tao_event_t m = {.utime = o->utime, .seq = io->seq_event++, .cycle = e->cycle, .arm = e->arm,
                       .kind = e->kind, .mode_from = e->mode_from, .mode_to = e->mode_to, .faults = e->faults,
                       .text = (char *)e->text};
      len = tao_event_t_encode(io->buf, 0, kEncodeBuf, &m);
      emit(io, "TAO_EVENT", o->utime, 1, 1, len);
      break;
    }
    case IO_OUT_STATS: {
      const io_stats_t *s = &o->u.stats;
      tao_io_stats_t m = {.utime = o->utime, .seq = io->seq_stats++, .cycle = s->cycle, .rt_mode = s->rt_mode,
                          .sched_fifo = s->sched_fifo, .mlocked = s->mlocked,
                          .can_transport = (char *)s->can_transport, .overruns = s->overruns,
                          .missed_cycles = s->missed_cycles, .late_p50_ns = s->late_p50_ns,
                          .late_p99_ns = s->late_p99_ns, .late_max_ns = s->late_max_ns,
                          .chunks_ok = atomic_load(&io->rx_ok),
                          .rej_decode = atomic_load(&io->rx_rej[IO_CHUNK_REJ_DECODE]),
                          .rej_size = atomic_load(&io->rx_rej[IO_CHUNK_REJ_SIZE]),
                          .rej_nonfinite = atomic_load(&io->rx_rej[IO_CHUNK_REJ_NONFINITE]),
                          .rej_range = atomic_load(&io->rx_rej[IO_CHUNK_REJ_RANGE]),
                          .rej_time = atomic_load(&io->rx_rej[IO_CHUNK_REJ_TIME]),
                          .rej_repeat = atomic_load(&io->rx_rej[IO_CHUNK_REJ_REPEAT]),
                          .rej_overflow = atomic_load(&io->rx_rej[IO_CHUNK_REJ_OVERFLOW]),
                          .out_dropped = atomic_load(&io->out_dropped), .chunk_retries = s->chunk_retries,
                          .feedback_missed = s->feedback_missed,
                          .gains_ok = atomic_load(&io->gains_ok), .gains_rej = atomic_load(&io->gains_rej),
                          .can_rx_ok = s->can_rx_ok, .can_rx_bad = s->can_rx_bad, .can_tx_fail = s->can_tx_fail};
      len = tao_io_stats_t_encode(io->buf, 0, kEncodeBuf, &m);
      emit(io, "TAO_IO_STATS", o->utime, 1, 1, len);
      break;
    }
    case IO_OUT_REC_INPUT: {
      const io_rec_input_t *r = &o->u.rec_input;
      tao_rec_input_t m = {.utime = o->utime, .seq = io->seq_rec++, .cycle = r->cycle, .arm = r->arm,
                           .num_joints = TAO_KIN_NJ, .q = (double *)r->q, .qd = (double *)r->qd,
                           .tau = (double *)r->tau, .joint_status = r->joint_status,
                           .wrench_status = r->wrench_status, .feedback_fresh = r->feedback_fresh,
                           .commands = r->commands, .gripper_opening = r->gripper_opening,
                           .gripper_force = r->gripper_force, .gripper_status = r->gripper_status,
                           .gripper_fresh = r->gripper_fresh};
      memcpy(m.wrench_raw, r->wrench_raw, sizeof m.wrench_raw);
      len = tao_rec_input_t_encode(io->buf, 0, kEncodeBuf, &m);
      emit(io, "TAO_REC_INPUT", o->utime, 0, 1, len);
      break;
    }
    case IO_OUT_REC_CHUNK: {
      const io_rec_chunk_t *r = (const io_rec_chunk_t *)io_spsc_peek(&io->chunk_rec_q);
      if (!r) break; /* cannot happen: the marker is posted after its chunk */
      double *rq[TAO_CHUNK_MAX_FRAMES], *rw[TAO_CHUNK_MAX_FRAMES];
      tao_rec_chunk_t m = {.utime = o->utime, .seq = io->seq_rec++, .cycle = r->cycle,
                           .rx_utime = r->chunk.rx_utime, .chunk = io_chunk_to_lcm(&r->chunk, rq, rw)};
      len = tao_rec_chunk_t_encode(io->buf, 0, kEncodeBuf, &m);
      emit(io, "TAO_REC_CHUNK", o->utime, 0, 1, len);
      io_spsc_pop_commit(&io->chunk_rec_q);
      break;
    }
    case IO_OUT_REC_OUTPUT: {
      const io_rec_output_t *r = &o->u.rec_output;
      tao_rec_output_t m = {.utime = o->utime, .seq = io->seq_rec++, .cycle = r->head.cycle, .arm = r->head.arm,
                            .num_joints = TAO_KIN_NJ, .q_cmd = (double *)r->q_cmd, .mode = r->head.mode,
                            .faults = r->head.faults, .gate = r->head.gate, .raw_size = r->raw_size,
                            .raw = (uint8_t *)r->raw};
      len = tao_rec_output_t_encode(io->buf, 0, kEncodeBuf, &m);
      emit(io, "TAO_REC_OUTPUT", o->utime, 0, 1, len);
      break;
    }
    case IO_OUT_REC_GAINS: {
      const io_rec_gains_t *r = &o->u.rec_gains;
      tao_rec_gains_t m = {.utime = o->utime, .seq = io->seq_rec++, .cycle = r->cycle, .gains = gains_to_lcm(&r->gains)};
      len = tao_rec_gains_t_encode(io->buf, 0, kEncodeBuf, &m);
      emit(io, "TAO_REC_GAINS", o->utime, 0, 1, len);
      break;
    }
    case IO_OUT_FLUSH:
      if (io->log) fflush(io->log->f);
      break;
    default: break;
  }
}

static void drain_out(io_lcm_t *io) {
  const io_out_t *o;
  while ((o = (const io_out_t *)io_spsc_peek(&io->out_q)) != NULL) {
    handle_out(io, o);
    io_spsc_pop_commit(&io->out_q);
  }
}

static void *io_thread(void *arg) {
  io_lcm_t *io = (io_lcm_t *)arg;
  while (!atomic_load(&io->stop)) {
    /* Every datagram queued, not one per pass: the socket also carries our own 1 kHz telemetry and the
     * emulator's truth (multicast loops back), and a chunk behind them must not wait for the next pass. */
    if (lcm_handle_timeout(io->lcm, 1) > 0) /* [ms]: bounds the outbound latency when all is quiet */
      while (lcm_handle_timeout(io->lcm, 0) > 0) {
      }
    drain_out(io);
  }
  drain_out(io);
  for (int a = 0; a < IO_NARMS; ++a) emit_telemetry(io, a); /* the run's last, short batch */
  return NULL;
}

static int write_meta(io_lcm_t *io, const io_lcm_config_t *cfg) {
  int8_t arms[IO_NARMS];
  for (int a = 0; a < cfg->narms; ++a) arms[a] = (int8_t)cfg->arms[a];
  tao_rec_meta_t m = {.utime = 0, .seq = io->seq_rec++,
                      .firmware_version = (char *)(cfg->firmware_version ? cfg->firmware_version : ""),
                      .config_path = (char *)(cfg->config_path ? cfg->config_path : ""),
                      .config_text = (char *)(cfg->config_text ? cfg->config_text : ""),
                      .num_arms = (int8_t)cfg->narms, .arms = arms, .period_us = cfg->period_us,
                      .rt_mode = cfg->rt_mode, .input_size = cfg->input_size, .output_size = cfg->output_size};
  int size = tao_rec_meta_t_encoded_size(&m);
  unsigned char *b = (unsigned char *)malloc((size_t)size);
  if (!b) return -1;
  int len = tao_rec_meta_t_encode(b, 0, size, &m);
  int rc = len < 0 ? -1 : log_event(io->log, "TAO_REC_META", 0, b, len);
  free(b);
  return rc;
}

/* The lcm_t, the subscriptions and the io thread; 0, or -1 with the message in err. */
static int start_rx(io_lcm_t *io, const io_lcm_config_t *cfg, char *err, size_t errlen) {
  io->lcm = lcm_create(cfg->url);
  if (!io->lcm) {
    snprintf(err, errlen, "io_lcm: lcm_create(\"%s\") failed (multicast route? run inside scripts/netns.sh)",
             cfg->url ? cfg->url : "(default)");
    return -1;
  }
  for (int a = 0; a < cfg->narms; ++a) {
    char chan[32];
    snprintf(chan, sizeof chan, "TAO_CHUNK_%s", io_arm_name[io->arms[a]]);
    io->rx_ctx[a].io = io;
    io->rx_ctx[a].a = a;
    io->subs[a] = lcm_subscribe(io->lcm, chan, on_chunk, &io->rx_ctx[a]);
    snprintf(chan, sizeof chan, "TAO_GAINS_%s", io_arm_name[io->arms[a]]);
    io->subs_gains[a] = lcm_subscribe(io->lcm, chan, on_gains, &io->rx_ctx[a]);
    snprintf(chan, sizeof chan, "TAO_OPERATOR_%s", io_arm_name[io->arms[a]]);
    io->op_last_seq[a] = INT64_MIN;
    io->op_subs[a] = lcm_subscribe(io->lcm, chan, on_operator, &io->rx_ctx[a]);
  }
  if (pthread_create(&io->thread, NULL, io_thread, io) != 0) {
    snprintf(err, errlen, "io_lcm: cannot start the io thread");
    return -1;
  }
  io->thread_started = 1;
  return 0;
}

/* ---------------------------------------------------------------------------------------------- life cycle */
io_lcm_t *io_lcm_start(const io_lcm_config_t *cfg, char *err, size_t errlen) {
  if (cfg->narms < 1 || cfg->narms > IO_NARMS) {
    snprintf(err, errlen, "io_lcm: narms %d outside 1..%d", cfg->narms, IO_NARMS);
    return NULL;
  }
  if (cfg->telemetry_batch < 0 || cfg->telemetry_batch > IO_TELEMETRY_BATCH_MAX) {
    snprintf(err, errlen, "io_lcm: telemetry batch %d outside 1..%d", cfg->telemetry_batch, IO_TELEMETRY_BATCH_MAX);
    return NULL;
  }
  io_lcm_t *io = (io_lcm_t *)calloc(1, sizeof *io);
  if (!io) {
    snprintf(err, errlen, "io_lcm: out of memory");
    return NULL;
  }
  io->narms = cfg->narms;
  io->telem_batch = cfg->telemetry_batch > 0 ? cfg->telemetry_batch : 10;
  size_t cap = cfg->out_capacity > 0 ? (size_t)cfg->out_capacity : 16384;
  io->wait_when_full = cfg->wait_when_full;
  io->out_store = (io_out_t *)calloc(cap, sizeof(io_out_t));
  io->chunk_rec_store = (io_rec_chunk_t *)calloc(kChunkRecRing, sizeof(io_rec_chunk_t));
  io->buf = (unsigned char *)malloc(kEncodeBuf);
  if (!io->out_store || !io->chunk_rec_store || !io->buf ||
      io_spsc_init(&io->out_q, io->out_store, sizeof(io_out_t), cap) != 0 ||
      io_spsc_init(&io->chunk_rec_q, io->chunk_rec_store, sizeof(io_rec_chunk_t), kChunkRecRing) != 0) {
    snprintf(err, errlen, "io_lcm: cannot allocate a %zu-slot outbound ring (power of two?)", cap);
    io_lcm_stop(io);
    return NULL;
  }
  for (int a = 0; a < cfg->narms; ++a) {
    int arm = cfg->arms[a];
    if (arm < 0 || arm >= IO_NARMS) {
      snprintf(err, errlen, "io_lcm: arm %d unknown", arm);
      io_lcm_stop(io);
      return NULL;
    }
    io->arms[a] = arm;
    io->chunk_store[a] = (io_chunk_t *)calloc(kChunkRing, sizeof(io_chunk_t));
    io->gains_store[a] = (io_gains_t *)calloc(kGainsRing, sizeof(io_gains_t));
    if (!io->chunk_store[a] || !io->gains_store[a]) {
      snprintf(err, errlen, "io_lcm: out of memory");
      io_lcm_stop(io);
      return NULL;
    }
    io_spsc_init(&io->chunk_q[a], io->chunk_store[a], sizeof(io_chunk_t), kChunkRing);
    io_spsc_init(&io->gains_q[a], io->gains_store[a], sizeof(io_gains_t), kGainsRing);
    io_chunk_history_init(&io->hist[a]);
    snprintf(io->chan_state[arm], sizeof io->chan_state[arm], "TAO_STATE_%s", io_arm_name[arm]);
    snprintf(io->chan_telem[arm], sizeof io->chan_telem[arm], "TAO_TELEMETRY_%s", io_arm_name[arm]);
  }
  if (cfg->log_path) {
    io->log = lcm_eventlog_create(cfg->log_path, "w");
    if (!io->log) {
      snprintf(err, errlen, "io_lcm: cannot create log %s: %s", cfg->log_path, strerror(errno));
      io_lcm_stop(io);
      return NULL;
    }
    if (write_meta(io, cfg) != 0) {
      snprintf(err, errlen, "io_lcm: cannot write the meta record to %s", cfg->log_path);
      io_lcm_stop(io);
      return NULL;
    }
  }
  /* Real time: the threads created from here on (LCM's receive thread in lcm_create/lcm_subscribe, which reads
   * the socket and wakes ours through a pipe, and the io thread) inherit SCHED_FIFO; the caller's own
   * scheduling is restored afterwards. */
  int policy = SCHED_OTHER;
  struct sched_param sp;
  memset(&sp, 0, sizeof sp);
  if (cfg->rx_priority > 0) {
    pthread_getschedparam(pthread_self(), &policy, &sp);
    io->rx_fifo_errno = io_rt_thread_fifo(cfg->rx_priority);
  }
  const int rc = start_rx(io, cfg, err, errlen);
  if (cfg->rx_priority > 0) pthread_setschedparam(pthread_self(), policy, &sp);
  if (rc != 0) {
    io_lcm_stop(io);
    return NULL;
  }
  return io;
}

int io_lcm_rx_fifo_errno(const io_lcm_t *io) { return io->rx_fifo_errno; }

void io_lcm_stop(io_lcm_t *io) {
  if (!io) return;
  if (io->thread_started) {
    atomic_store(&io->stop, 1);
    pthread_join(io->thread, NULL);
  }
  if (io->log) lcm_eventlog_destroy(io->log);
  if (io->lcm) {
    for (int a = 0; a < io->narms; ++a) {
      if (io->subs[a]) lcm_unsubscribe(io->lcm, io->subs[a]);
      if (io->subs_gains[a]) lcm_unsubscribe(io->lcm, io->subs_gains[a]);
      if (io->op_subs[a]) lcm_unsubscribe(io->lcm, io->op_subs[a]);
    }
    lcm_destroy(io->lcm);
  }
  for (int a = 0; a < IO_NARMS; ++a) {
    free(io->chunk_store[a]);
    free(io->gains_store[a]);
  }
  free(io->out_store);
  free(io->chunk_rec_store);
  free(io->buf);
  free(io);
}

/* ---------------------------------------------------------------------------------------------- loop side */
const io_chunk_t *io_lcm_chunk_peek(io_lcm_t *io, int a) {
  return (const io_chunk_t *)io_spsc_peek(&io->chunk_q[a]);
}
void io_lcm_chunk_pop(io_lcm_t *io, int a) { io_spsc_pop_commit(&io->chunk_q[a]); }

const io_gains_t *io_lcm_gains_peek(io_lcm_t *io, int a) { return (const io_gains_t *)io_spsc_peek(&io->gains_q[a]); }
void io_lcm_gains_pop(io_lcm_t *io, int a) { io_spsc_pop_commit(&io->gains_q[a]); }

void io_lcm_gains_counts(io_lcm_t *io, int64_t *ok, int64_t *rejected) {
  *ok = atomic_load(&io->gains_ok);
  *rejected = atomic_load(&io->gains_rej);
}

uint32_t io_lcm_operator_take(io_lcm_t *io, int a, int64_t *seq) {
  if (atomic_load_explicit(&io->op_bits[a], memory_order_relaxed) == 0) return 0;
  *seq = atomic_load(&io->op_seq[a]);
  return atomic_exchange(&io->op_bits[a], 0u);
}

/* Lockstep only (wait_when_full): the loop may wait for the io thread, simulated time stands still. */
static int wait_for_room(io_lcm_t *io, io_spsc_t *q) {
  const struct timespec nap = {0, 50000}; /* 50 us */
  while (io_spsc_size(q) > q->mask) {
    if (!io->wait_when_full || atomic_load(&io->stop)) return -1;
    nanosleep(&nap, NULL);
  }
  return 0;
}

int io_lcm_post(io_lcm_t *io, const io_out_t *m) {
  if (wait_for_room(io, &io->out_q) != 0 || io_spsc_push(&io->out_q, m) != 0) {
    atomic_fetch_add(&io->out_dropped, 1);
    return -1;
  }
  return 0;
}

int io_lcm_post_chunk_record(io_lcm_t *io, int64_t utime, int64_t cycle, const io_chunk_t *c) {
  io_rec_chunk_t *slot = NULL;
  if (wait_for_room(io, &io->chunk_rec_q) == 0) slot = (io_rec_chunk_t *)io_spsc_push_begin(&io->chunk_rec_q);
  if (!slot) {
    atomic_fetch_add(&io->out_dropped, 1);
    return -1;
  }
  slot->cycle = cycle;
  slot->chunk = *c;
  io_spsc_push_commit(&io->chunk_rec_q);
  io_out_t marker;
  marker.kind = IO_OUT_REC_CHUNK;
  marker.utime = utime;
  marker.u.rec_chunk_cycle = cycle;
  return io_lcm_post(io, &marker);
}

int64_t io_lcm_out_dropped(io_lcm_t *io) { return atomic_load(&io->out_dropped); }

void io_lcm_rx_counts(io_lcm_t *io, io_rx_counts_t *out) {
  out->ok = atomic_load(&io->rx_ok);
  for (int r = 0; r < IO_CHUNK_NREASONS; ++r) out->rejected[r] = atomic_load(&io->rx_rej[r]);
}

int io_lcm_chunk_wait(io_lcm_t *io, int a, int64_t timeout_ns) {
  int64_t until = io_now_ns() + timeout_ns;
  const struct timespec nap = {0, 20000}; /* 20 us */
  while (!io_lcm_chunk_peek(io, a)) {
    if (io_now_ns() >= until) return 0;
    nanosleep(&nap, NULL);
  }
  return 1;
}
