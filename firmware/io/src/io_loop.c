/* The firmware's cycle and its lockstep / real-time drivers (see tao/io_loop.h). */
#define _GNU_SOURCE
#include "tao/io_loop.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tao/io_config.h"

_Static_assert(sizeof(tao_core_output_t) <= IO_REC_RAW_MAX, "the record cannot carry the core's output: raise IO_REC_RAW_MAX");

/* event_t.KIND_* (lcmtypes/tao_event_t.lcm; the LCM headers stay out of this file: the core owns tao_chunk_t). */
enum { EV_START = 0, EV_STOP = 1, EV_MODE = 2, EV_FAULT = 3, EV_FAULT_CLEAR = 4, EV_WARN = 5, EV_GAINS = 6 };

void fw_options_default(fw_options_t *o) {
  memset(o, 0, sizeof *o);
  o->lockstep = 1;
  o->narms = 1;
  o->arms[0] = TAO_ARM_RIGHT;
  o->can[0] = "auto:vcan0";
  o->can[1] = "auto:vcan1";
  o->lcm_url = "udpm://239.255.76.67:7667?ttl=0";
  o->telemetry_decimation = 1;
  o->telemetry_batch = 10;
  o->state_every = 33;          /* 1000 / 33 = 30.3 Hz */
  o->chunk_every_states = 6;    /* 6 x 33 ms = 198 ms: 5.05 Hz inference */
  o->sync_policy = 1;
  o->policy_latency_cycles = 50; /* simulated inference time [ms] */
  o->chunk_wait_us = 500000;
  o->sync_timeout_us = 250000; /* > the scheduling stalls of a loaded 2-core CI machine */
  o->feedback_timeout_us = 100000;
  o->rt_priority = 80;
  o->rezero_at_start = 1;
}

uint8_t fw_can_mode(int32_t core_mode) {
  switch (core_mode) {
    case TAO_MODE_RUN: return TAO_CAN_MODE_POSITION;
    case TAO_MODE_HOLD: return TAO_CAN_MODE_POSITION; /* q_cmd holds; the arm tracks it */
    case TAO_MODE_FAULT: return TAO_CAN_MODE_HOLD;    /* the robot holds where it is told */
    default: return TAO_CAN_MODE_DISABLED;            /* INIT: q_cmd not valid yet */
  }
}

void fw_chunk_to_core(const io_chunk_t *c, tao_chunk_t *out) {
  memset(out, 0, sizeof *out);
  out->seq = c->seq;
  out->t_obs_us = c->obs_utime;
  out->obs_cycle = c->obs_cycle;
  out->frame_period_us = c->frame_period_us;
  out->num_frames = c->num_frames;
  out->num_joints = TAO_KIN_NJ;
  for (int k = 0; k < c->num_frames && k < TAO_CHUNK_MAX_FRAMES; ++k) {
    memcpy(out->q_target[k], c->q_target[k], sizeof out->q_target[k]);
    memcpy(out->wrench_d[k], c->wrench_d[k], sizeof out->wrench_d[k]);
  }
  out->p_contact = c->p_contact;
}

void fw_gains_to_core(const io_gains_t *g, tao_core_gains_t *out) {
  memset(out, 0, sizeof *out);
  out->seq = g->seq;
  memcpy(out->set.M, g->M, sizeof out->set.M);
  memcpy(out->set.D, g->D, sizeof out->set.D);
  memcpy(out->set.K, g->K, sizeof out->set.K);
  out->set.eta = g->eta;
  out->set.blend_time = g->blend_time;
  out->ramp_time = g->ramp_s;
}

void fw_input_from_rec(const io_rec_input_t *r, int64_t t_us, const tao_chunk_t *chunk, const tao_core_gains_t *gains,
                       tao_core_input_t *in) {
  memset(in, 0, sizeof *in);
  in->cycle = r->cycle;
  in->t_us = t_us;
  in->joints.num_joints = TAO_CORE_NJ;
  memcpy(in->joints.q, r->q, sizeof in->joints.q);
  memcpy(in->joints.qd, r->qd, sizeof in->joints.qd);
  memcpy(in->joints.tau, r->tau, sizeof in->joints.tau);
  memcpy(in->wrench_raw, r->wrench_raw, sizeof in->wrench_raw);
  in->feedback_fresh = r->feedback_fresh;
  in->commands = (uint32_t)r->commands;
  in->chunk = chunk;
  in->gains = gains;
}

/* ---------------------------------------------------------------------------------------------- outputs */
static void post_event(fw_t *fw, int64_t utime, int64_t cycle, int arm, int kind, int from, int to, uint32_t faults,
                       const char *text) {
  io_out_t *o = NULL;
  static io_out_t scratch; /* only the loop thread posts; a static keeps 7 kB off the stack */
  o = &scratch;
  o->kind = IO_OUT_EVENT;
  o->utime = utime;
  io_event_t *e = &o->u.event;
  memset(e, 0, sizeof *e);
  e->cycle = cycle;
  e->arm = (int8_t)arm;
  e->kind = (int8_t)kind;
  e->mode_from = (int8_t)from;
  e->mode_to = (int8_t)to;
  e->faults = (int32_t)faults;
  snprintf(e->text, sizeof e->text, "%s", text);
  if (fw->lcm) io_lcm_post(fw->lcm, o);
  if (!fw->opt.quiet) fprintf(stderr, "[tao_firmware] cycle %lld: %s\n", (long long)cycle, text);
}

static void fault_names(uint32_t bits, char *buf, size_t n) { tao_fault_string(bits, buf, (uint32_t)n); }

static void post_outputs(fw_t *fw, int a, const io_rec_input_t *rin, const tao_core_output_t *out, int64_t t_us,
                         int32_t step_ns, int32_t late_ns, const io_chunk_t *delivered, const io_gains_t *gains) {
  static io_out_t o; /* loop thread only */
  int arm = fw->opt.arms[a];
  io_lcm_t *io = fw->lcm;
  if (!io) return;
  if (fw->opt.log_path) {
    o.kind = IO_OUT_REC_INPUT;
    o.utime = t_us;
    o.u.rec_input = *rin;
    io_lcm_post(io, &o);
    if (delivered) io_lcm_post_chunk_record(io, t_us, rin->cycle, delivered);
    if (gains) {
      o.kind = IO_OUT_REC_GAINS;
      o.u.rec_gains.cycle = rin->cycle;
      o.u.rec_gains.gains = *gains;
      io_lcm_post(io, &o);
    }
    o.kind = IO_OUT_REC_OUTPUT;
    io_rec_output_t *ro = &o.u.rec_output;
    ro->cycle = out->cycle;
    ro->arm = (int8_t)arm;
    ro->mode = (int8_t)out->mode;
    ro->gate = (int8_t)out->gate;
    ro->faults = (int32_t)out->faults;
    memcpy(ro->q_cmd, out->q_cmd, sizeof ro->q_cmd);
    ro->raw_size = (int32_t)sizeof *out;
    memcpy(ro->raw, out, sizeof *out);
    io_lcm_post(io, &o);
  }
  if (fw->opt.telemetry_decimation > 0 && rin->cycle % fw->opt.telemetry_decimation == 0) {
    o.kind = IO_OUT_TELEMETRY;
    o.utime = t_us;
    io_telemetry_t *t = &o.u.telemetry;
    t->cycle = rin->cycle;
    t->arm = (int8_t)arm;
    t->gate = (int8_t)out->gate;
    t->mode = (int8_t)out->mode;
    t->faults = (int32_t)out->faults;
    t->step_ns = step_ns;
    t->wake_late_ns = late_ns;
    memcpy(t->q, rin->q, sizeof t->q);
    memcpy(t->qd, rin->qd, sizeof t->qd);
    memcpy(t->q_pos, out->tel.q_pos, sizeof t->q_pos);
    memcpy(t->q_cmd, out->q_cmd, sizeof t->q_cmd);
    memcpy(t->wrench_ext, out->wrench_ext, sizeof t->wrench_ext);
    memcpy(t->wrench_d, out->tel.wrench_d, sizeof t->wrench_d);
    memcpy(t->wrench_raw, rin->wrench_raw, sizeof t->wrench_raw);
    t->blend_s = out->blend_s;
    io_lcm_post(io, &o);
  }
}

/* The 30 Hz observation; returns 1 when it requests a synchronous chunk. */
static int post_state(fw_t *fw, int a, const io_rec_input_t *rin, const tao_core_output_t *out, int64_t t_us,
                      int request) {
  static io_out_t o;
  if (!fw->lcm) return 0;
  o.kind = IO_OUT_STATE;
  o.utime = t_us;
  io_state_t *s = &o.u.state;
  memset(s, 0, sizeof *s);
  s->cycle = rin->cycle;
  s->arm = (int8_t)fw->opt.arms[a];
  s->gate = (int8_t)out->gate;
  s->mode = (int8_t)out->mode;
  s->faults = (int32_t)(out->faults | out->faults_latched);
  s->chunk_seq = out->tel.chunk_seq;
  s->chunk_request = (int8_t)request;
  memcpy(s->q, rin->q, sizeof s->q);
  memcpy(s->qd, rin->qd, sizeof s->qd);
  memcpy(s->q_cmd, out->q_cmd, sizeof s->q_cmd);
  memcpy(s->wrench_ext, out->wrench_ext, sizeof s->wrench_ext);
  tao_pose_t T;
  if (tao_kin_fk(&fw->core[a].chain, rin->q, TAO_FRAME_TOOL, &T) == TAO_KIN_OK) {
    memcpy(s->p_tool, T.p, sizeof s->p_tool);
    memcpy(s->R_tool, T.R, sizeof s->R_tool);
  }
  io_lcm_post(fw->lcm, &o);
  if (request) fw->last_request[a] = o;
  return request;
}

static void post_stats(fw_t *fw, int64_t cycle, int64_t t_us) {
  static io_out_t o;
  if (!fw->lcm) return;
  o.kind = IO_OUT_STATS;
  o.utime = t_us;
  io_stats_t *s = &o.u.stats;
  memset(s, 0, sizeof *s);
  s->cycle = cycle;
  s->rt_mode = (int8_t)!fw->opt.lockstep;
  s->sched_fifo = (int8_t)fw->rt.sched_fifo;
  s->mlocked = (int8_t)fw->rt.mlocked;
  s->overruns = fw->clock.overruns;
  s->missed_cycles = fw->clock.missed_cycles;
  s->late_p50_ns = (int32_t)io_late_hist_quantile(&fw->late, 0.5);
  s->late_p99_ns = (int32_t)io_late_hist_quantile(&fw->late, 0.99);
  s->late_max_ns = (int32_t)fw->late.max_ns;
  for (int a = 0; a < fw->opt.narms; ++a) {
    s->can_rx_ok += (int64_t)fw->bus[a].frames_ok;
    s->can_rx_bad += (int64_t)(fw->bus[a].frames_bad + fw->bus[a].frames_stale);
    s->can_tx_fail += (int64_t)fw->bus[a].tx_fail;
  }
  s->chunk_retries = fw->chunk_retries;
  snprintf(s->can_transport, sizeof s->can_transport, "%.63s", fw->bus[0].describe);
  io_lcm_post(fw->lcm, &o);
}

/* ---------------------------------------------------------------------------------------------- one cycle */
static void rec_from_bus(const io_bus_t *b, int64_t cycle, int arm, int fresh, io_rec_input_t *r) {
  memset(r, 0, sizeof *r);
  r->cycle = cycle;
  r->arm = (int8_t)arm;
  r->feedback_fresh = (int8_t)fresh;
  for (int j = 0; j < IO_NJ; ++j) {
    r->q[j] = b->js.q_rad[j];
    r->qd[j] = b->js.qd_rad_s[j];
    r->tau[j] = b->js.tau_Nm[j];
    r->joint_status |= (int32_t)((b->js.status[j] & 3u) << (2 * j));
  }
  for (int j = 0; j < 3; ++j) {
    r->wrench_raw[j] = b->wr.force_sensor_N[j];
    r->wrench_raw[3 + j] = b->wr.torque_sensor_Nm[j];
  }
  r->wrench_status = b->wr.status;
}

static void track_mode(fw_t *fw, int a, int64_t cycle, int64_t t_us) {
  const tao_core_output_t *out = &fw->out[a];
  int arm = fw->opt.arms[a];
  char names[IO_TEXT_MAX - 40], text[IO_TEXT_MAX];
  if (out->faults_latched != fw->last_latched[a]) {
    uint32_t raised = out->faults_latched & ~fw->last_latched[a];
    if (raised) {
      fault_names(raised, names, sizeof names);
      snprintf(text, sizeof text, "%s arm fault: %s", io_arm_name[arm], names);
      post_event(fw, t_us, cycle, arm, EV_FAULT, out->mode, out->mode, raised, text);
    } else {
      snprintf(text, sizeof text, "%s arm faults cleared", io_arm_name[arm]);
      post_event(fw, t_us, cycle, arm, EV_FAULT_CLEAR, out->mode, out->mode, 0, text);
    }
    fw->last_latched[a] = out->faults_latched;
  }
  if (out->mode != fw->last_mode[a]) {
    snprintf(text, sizeof text, "%s arm mode %s -> %s", io_arm_name[arm], tao_mode_name(fw->last_mode[a]),
             tao_mode_name(out->mode));
    post_event(fw, t_us, cycle, arm, EV_MODE, fw->last_mode[a], out->mode, out->faults, text);
    fw->last_mode[a] = out->mode;
  }
}

/* Chunks of arm a that are due at `cycle`: real time delivers the newest on arrival; lockstep sync holds each
 * until obs_cycle + latency. Returns the delivered chunk (also copied into the core's format) or NULL. */
static const io_chunk_t *due_chunk(fw_t *fw, int a, int64_t cycle, int64_t t_us) {
  fw_pending_chunk_t *p = &fw->pend[a];
  if (!p->pending) {
    const io_chunk_t *c = io_lcm_chunk_peek(fw->lcm, a);
    if (c) {
      p->c = *c;
      io_lcm_chunk_pop(fw->lcm, a);
      /* Lockstep: "received" is the simulated time the loop took it in (the wall clock would make two runs'
       * logs differ); real time keeps the io thread's CLOCK_MONOTONIC stamp for the latency figures. */
      if (fw->opt.lockstep) p->c.rx_utime = t_us;
      p->pending = 1;
      p->deliver_cycle = fw->opt.lockstep && fw->opt.sync_policy ? c->obs_cycle + fw->opt.policy_latency_cycles
                                                                  : cycle;
    }
  }
  if (p->pending && cycle >= p->deliver_cycle) {
    p->pending = 0;
    fw_chunk_to_core(&p->c, &fw->chunk_in[a]);
    return &p->c;
  }
  return NULL;
}

/* The core's verdict on a gain change it was offered this cycle, on TAO_EVENT (a refusal with the reason). */
static void gains_event(fw_t *fw, int a, const io_gains_t *g, int64_t cycle, int64_t t_us) {
  const tao_core_output_t *out = &fw->out[a];
  const int arm = fw->opt.arms[a];
  char text[IO_TEXT_MAX], why[IO_TEXT_MAX - 48];
  if (out->tel.gains_result == TAO_GAINS_ACCEPTED) {
    snprintf(text, sizeof text, "%s arm gains seq %lld accepted: ramp %.3g s (%.40s)", io_arm_name[arm],
             (long long)g->seq, g->ramp_s, g->source);
  } else {
    /* The core left its state as it was for a refused change: the same check words the same reason. */
    tao_core_gains_check(&fw->core[a], &fw->gains_in[a], why, sizeof why);
    snprintf(text, sizeof text, "%s arm gains seq %lld refused: %s", io_arm_name[arm], (long long)g->seq, why);
  }
  post_event(fw, t_us, cycle, arm, EV_GAINS, out->mode, out->mode, out->faults & TAO_FAULT_GAINS_REJECTED, text);
}

static void fw_cycle(fw_t *fw, int64_t cycle, int64_t t_us, const int fresh[IO_NARMS], int32_t late_ns) {
  int want_chunk = 0;
  for (int a = 0; a < fw->opt.narms; ++a) {
    io_rec_input_t rin;
    rec_from_bus(&fw->bus[a], cycle, fw->opt.arms[a], fresh[a], &rin);
    rin.commands = TAO_CMD_ENABLE;
    if (fw->opt.rezero_at_start && !fw->rezero_done[a] && fresh[a]) {
      rin.commands |= TAO_CMD_REZERO;
      fw->rezero_done[a] = 1;
    }
    const io_chunk_t *delivered = due_chunk(fw, a, cycle, t_us);
    io_gains_t gains; /* a gain change goes to the core on the first cycle after it arrived */
    const io_gains_t *queued = io_lcm_gains_peek(fw->lcm, a);
    const int have_gains = queued != NULL;
    if (have_gains) {
      gains = *queued;
      io_lcm_gains_pop(fw->lcm, a);
      fw_gains_to_core(&gains, &fw->gains_in[a]);
    }
    tao_core_input_t in;
    fw_input_from_rec(&rin, t_us, delivered ? &fw->chunk_in[a] : NULL, have_gains ? &fw->gains_in[a] : NULL, &in);
    int64_t t0 = io_now_ns();
    tao_core_step(&fw->core[a], &in, &fw->out[a]);
    int32_t step_ns = fw->opt.lockstep ? 0 : (int32_t)(io_now_ns() - t0); /* lockstep logs stay deterministic */
    const tao_core_output_t *out = &fw->out[a];
    const double *q_send = out->mode == TAO_MODE_INIT ? rin.q : out->q_cmd;
    /* The command answers the robot's period: in lockstep that is this cycle; in real time the two clocks are
     * independent and the command carries the cycle of the newest SYNC seen (the state it was computed from). */
    uint32_t cmd_cycle = fw->opt.lockstep ? (uint32_t)cycle : fw->bus[a].sync.cycle;
    io_bus_send_cmd(&fw->bus[a], cmd_cycle, fw_can_mode(out->mode), q_send);
    post_outputs(fw, a, &rin, out, t_us, step_ns, late_ns, delivered, have_gains ? &gains : NULL);
    if (have_gains) gains_event(fw, a, &gains, cycle, t_us);
    track_mode(fw, a, cycle, t_us);
    if (fresh[a]) fw->have_feedback[a] = 1;
    /* No observation before the robot has been heard from: q would be zeros, and a policy planning from it
     * would plan from a pose the arm is not in. */
    if (cycle % fw->opt.state_every == 0 && fw->have_feedback[a]) {
      int request = fw->opt.lockstep && fw->opt.sync_policy && fw->state_count % fw->opt.chunk_every_states == 0;
      want_chunk |= post_state(fw, a, &rin, out, t_us, request);
    }
  }
  if (cycle % fw->opt.state_every == 0) fw->state_count++;
  if (cycle % 1000 == 0) post_stats(fw, cycle, t_us);
  fw->cycles_run++;
  if (!fw->policy_alive) {
    for (int a = 0; a < fw->opt.narms; ++a)
      if (io_lcm_chunk_peek(fw->lcm, a)) fw->policy_alive = 1;
  }
  /* Lockstep synchronous inference: simulated time waits for the chunk of this observation. LCM is UDP: a
   * request (or its answer) can be lost under load, so the state is re-sent every kRetryUs until the chunk is
   * in (the policy answers a repeated observation with the identical chunk; a duplicate is rejected by seq). */
  if (want_chunk && fw->policy_alive) {
    enum { kRetryUs = 20000 };
    for (int a = 0; a < fw->opt.narms; ++a) {
      if (fw->pend[a].pending) continue;
      int64_t waited = 0;
      while (!io_lcm_chunk_wait(fw->lcm, a, (int64_t)kRetryUs * 1000)) {
        waited += kRetryUs;
        if (waited >= fw->opt.chunk_wait_us) {
          fw->policy_alive = 0;
          post_event(fw, t_us, cycle, fw->opt.arms[a], EV_WARN, fw->out[a].mode, fw->out[a].mode, 0,
                     "no chunk from the policy within --chunk-wait-ms: running on without waiting (watchdog)");
          break;
        }
        fw->chunk_retries++;
        io_lcm_post(fw->lcm, &fw->last_request[a]);
      }
      if (!fw->policy_alive) break;
    }
  }
}

/* ---------------------------------------------------------------------------------------------- drivers */
/* One bus per arm, each robot (emulator) its own clock source: a cycle runs when every bus has given SYNC of
 * that cycle. A bus whose SYNC came while another was still silent keeps it pending (its robot is waiting for
 * the command of that cycle), so arms that start at different moments line up on the same cycle. */
static int run_lockstep(fw_t *fw, volatile int *stop) {
  int64_t period_us = (int64_t)llround(fw->params[0].dt * 1e6);
  int pending[IO_NARMS] = {0, 0}, pend_fresh[IO_NARMS] = {0, 0};
  uint32_t pend_cycle[IO_NARMS] = {0, 0};
  while (!*stop && (fw->opt.max_cycles == 0 || fw->cycles_run < fw->opt.max_cycles)) {
    int n_pending = 0;
    for (int a = 0; a < fw->opt.narms; ++a) {
      if (!pending[a]) {
        /* After one SYNC timeout the wait shrinks to one period: the fallback clock then runs at about 1 kHz. */
        int64_t timeout_us = fw->bus_silent ? period_us : fw->opt.sync_timeout_us;
        uint32_t k = 0;
        int fr = 0;
        if (io_bus_wait_cycle(&fw->bus[a], timeout_us, fw->opt.feedback_timeout_us, &k, &fr)) {
          pending[a] = 1;
          pend_cycle[a] = k;
          pend_fresh[a] = fr;
        }
      }
      n_pending += pending[a];
    }
    if (!fw->have_cycle && n_pending < fw->opt.narms) continue; /* not every robot is up yet */
    /* The cycle to run: the lowest pending one (all equal in a healthy lockstep). */
    int64_t cycle = -1;
    for (int a = 0; a < fw->opt.narms; ++a)
      if (pending[a] && (cycle < 0 || (int64_t)pend_cycle[a] < cycle)) cycle = (int64_t)pend_cycle[a];
    int fresh[IO_NARMS] = {0, 0};
    if (cycle >= 0) {
      if (fw->bus_silent) {
        post_event(fw, cycle * period_us, cycle, -1, EV_WARN, 0, 0, 0, "SYNC is back: lockstep resumes");
        fw->bus_silent = 0;
      }
      for (int a = 0; a < fw->opt.narms; ++a)
        if (pending[a] && (int64_t)pend_cycle[a] == cycle) {
          fresh[a] = pend_fresh[a];
          pending[a] = 0;
        }
      /* SYNC carries 32 bits (49 days of cycles). A SYNC that goes back is a robot restart: the core's TIME
       * fault handles it (cycle and t_us must increase). */
    } else {
      /* Bus silence: keep the core running on the fallback clock (last cycle + 1) without fresh feedback,
       * so its FEEDBACK_LOST watchdog fires after feedback_timeout_s and the mode machine goes to FAULT. */
      cycle = fw->last_cycle + 1;
      fw->bus_silence_cycles++;
      if (!fw->bus_silent) {
        char text[IO_TEXT_MAX];
        snprintf(text, sizeof text, "bus silence: no SYNC for %lld ms after cycle %lld; running on the fallback "
                 "clock without fresh feedback", (long long)(fw->opt.sync_timeout_us / 1000), (long long)fw->last_cycle);
        post_event(fw, cycle * period_us, cycle, -1, EV_WARN, 0, 0, 0, text);
        fw->bus_silent = 1;
      }
    }
    fw->last_cycle = cycle;
    fw->have_cycle = 1;
    fw_cycle(fw, cycle, cycle * period_us, fresh, 0);
  }
  return 0;
}

static int run_realtime(fw_t *fw, volatile int *stop) {
  int64_t period_ns = (int64_t)llround(fw->params[0].dt * 1e9);
  io_late_hist_reset(&fw->late);
  io_rt_clock_start(&fw->clock, period_ns);
  int64_t t_start_ns = fw->clock.next_ns - period_ns;
  int64_t phase_rx_ns = 0; /* the SYNC arrival the phase lock last used */
  while (!*stop && (fw->opt.max_cycles == 0 || fw->cycles_run < fw->opt.max_cycles)) {
    int64_t late = io_rt_clock_wait(&fw->clock);
    int64_t deadline_ns = fw->clock.next_ns - period_ns; /* the deadline we just woke for */
    io_late_hist_add(&fw->late, late);
    int fresh[IO_NARMS] = {0, 0};
    for (int a = 0; a < fw->opt.narms; ++a) {
      io_bus_poll(&fw->bus[a]);
      fresh[a] = fw->bus[a].js_new && fw->bus[a].wr_new;
      fw->bus[a].js_new = fw->bus[a].wr_new = 0;
    }
    /* Cycle index and core time from the absolute clock: a missed deadline shows as a cycle jump. */
    int64_t cycle = (deadline_ns - t_start_ns) / period_ns;
    fw_cycle(fw, cycle, deadline_ns / 1000, fresh, (int32_t)(late > INT32_MAX ? INT32_MAX : late));
    fw->last_cycle = cycle;
    /* Phase lock to the robot's clock (the first arm's bus; io_rt_phase_shift): later deadlines, and the
     * origin the cycle index counts from, move together, so the index still advances by one per period. */
    const int64_t rx_ns = fw->bus[0].sync_rx_ns;
    if (rx_ns != 0 && rx_ns != phase_rx_ns) {
      const int64_t shift = io_rt_phase_shift(deadline_ns, rx_ns, period_ns, phase_rx_ns == 0);
      phase_rx_ns = rx_ns;
      io_rt_clock_shift(&fw->clock, shift);
      t_start_ns += shift;
    }
    io_rt_clock_done(&fw->clock);
  }
  return 0;
}

int fw_run(fw_t *fw, volatile int *stop) { return fw->opt.lockstep ? run_lockstep(fw, stop) : run_realtime(fw, stop); }

int fw_init(fw_t *fw, const fw_options_t *o, char *msg, size_t msg_len) {
  memset(fw, 0, sizeof *fw);
  fw->opt = *o;
  fw->policy_alive = 1;
  if (o->narms < 1 || o->narms > IO_NARMS) {
    snprintf(msg, msg_len, "--arms: 1 or 2 arms");
    return -1;
  }
  for (int a = 0; a < o->narms; ++a) {
    if (io_config_load_arm(o->config_path, o->arms[a], &fw->params[a], msg, msg_len) != 0) return -1;
    if (tao_core_init(&fw->core[a], &fw->params[a], msg, msg_len) != 0) return -1;
    fw->last_mode[a] = TAO_MODE_INIT;
    int rc = io_bus_open(&fw->bus[a], o->can[a]);
    if (rc != 0) {
      snprintf(msg, msg_len, "--can %s: %s", o->can[a], tao_can_strerror(rc));
      return -1;
    }
    fw->bus_open[a] = 1;
  }
  io_lcm_config_t lc;
  memset(&lc, 0, sizeof lc);
  lc.url = o->lcm_url;
  lc.narms = o->narms;
  for (int a = 0; a < o->narms; ++a) lc.arms[a] = o->arms[a];
  lc.log_path = o->log_path;
  lc.firmware_version = TAO_FIRMWARE_VERSION;
  lc.config_path = o->config_path;
  lc.config_text = o->config_text;
  lc.period_us = (int32_t)llround(fw->params[0].dt * 1e6);
  lc.input_size = (int32_t)sizeof(tao_core_input_t);
  lc.output_size = (int32_t)sizeof(tao_core_output_t);
  lc.rt_mode = (int8_t)!o->lockstep;
  lc.wait_when_full = o->lockstep;
  lc.telemetry_batch = o->telemetry_batch;
  fw->lcm = io_lcm_start(&lc, msg, msg_len);
  if (!fw->lcm) return -1;
  if (!o->lockstep) {
    fw->rt = io_rt_setup(o->rt_priority);
    char text[IO_TEXT_MAX];
    snprintf(text, sizeof text, "real time: SCHED_FIFO %s, mlockall %s",
             fw->rt.sched_fifo ? "granted" : (o->rt_priority ? "NOT permitted, running SCHED_OTHER" : "not asked"),
             fw->rt.mlocked ? "ok" : "NOT permitted (page faults possible)");
    post_event(fw, 0, 0, -1, fw->rt.sched_fifo && fw->rt.mlocked ? EV_START : EV_WARN, 0, 0, 0, text);
  }
  char text[IO_TEXT_MAX];
  snprintf(text, sizeof text, "start: %s, %d arm(s), bus %s", o->lockstep ? "lockstep" : "real time", o->narms,
           fw->bus[0].describe);
  post_event(fw, 0, 0, -1, EV_START, 0, 0, 0, text);
  return 0;
}

void fw_shutdown(fw_t *fw, const char *why) {
  /* Safe hold: tell every arm to hold at the last command (or where it is, before the first valid one). */
  for (int a = 0; a < fw->opt.narms; ++a) {
    if (!fw->bus_open[a]) continue;
    const double *q = fw->out[a].mode == TAO_MODE_INIT ? fw->bus[a].js.q_rad : fw->out[a].q_cmd;
    /* Lockstep: the period after the last one stepped; real time: the robot's newest period (as fw_cycle). */
    const uint32_t cmd_cycle = fw->opt.lockstep ? (uint32_t)(fw->last_cycle + 1) : fw->bus[a].sync.cycle;
    io_bus_send_cmd(&fw->bus[a], cmd_cycle, TAO_CAN_MODE_HOLD, q);
  }
  if (fw->lcm) {
    int64_t t_us = fw->opt.lockstep ? (fw->last_cycle + 1) * (int64_t)llround(fw->params[0].dt * 1e6) : io_now_ns() / 1000;
    char text[IO_TEXT_MAX];
    snprintf(text, sizeof text, "stop (%s) after %lld cycles; arms told to HOLD", why, (long long)fw->cycles_run);
    post_event(fw, t_us, fw->last_cycle, -1, EV_STOP, 0, 0, 0, text);
    if (io_lcm_out_dropped(fw->lcm) > 0) {
      snprintf(text, sizeof text, "%lld outbound messages dropped (ring full): the record log has gaps",
               (long long)io_lcm_out_dropped(fw->lcm));
      post_event(fw, t_us, fw->last_cycle, -1, EV_WARN, 0, 0, 0, text);
    }
    post_stats(fw, fw->last_cycle, t_us);
    io_lcm_stop(fw->lcm); /* drains the ring, flushes and closes the log */
    fw->lcm = NULL;
  }
  for (int a = 0; a < fw->opt.narms; ++a)
    if (fw->bus_open[a]) io_bus_close(&fw->bus[a]);
}
