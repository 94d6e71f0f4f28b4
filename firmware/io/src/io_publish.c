/* What the 1 kHz loop posts to the io thread (see io_fw.h): the record, telemetry, the 30 Hz state, events and
 * the io stats. Each message is built in fw->msg (the loop thread's one scratch message: 7 kB, kept off the
 * stack) and copied into the outbound ring by io_lcm_post(). */
#include <stdio.h>
#include <string.h>

#include "io_fw.h"

_Static_assert(sizeof(tao_core_output_t) <= IO_REC_RAW_MAX, "the record cannot carry the core's output: raise IO_REC_RAW_MAX");
_Static_assert(TAO_MODE_INIT == TAO_EVENT_T_MODE_INIT && TAO_MODE_HOLD == TAO_EVENT_T_MODE_HOLD &&
                   TAO_MODE_RUN == TAO_EVENT_T_MODE_RUN && TAO_MODE_FAULT == TAO_EVENT_T_MODE_FAULT,
               "the core's modes are tao.event_t.MODE_*");

static io_out_t *begin_msg(fw_t *fw, io_out_kind_t kind, int64_t utime) {
  fw->msg.kind = (int32_t)kind;
  fw->msg.utime = utime;
  return &fw->msg;
}

/* The head of every per-cycle message of arm a: cycle, arm, gate, mode, the faults raised this cycle. */
static io_arm_head_t arm_head(const fw_t *fw, int a, int64_t cycle, const tao_core_output_t *out) {
  return (io_arm_head_t){.cycle = cycle, .arm = (int8_t)fw->opt.arms[a], .gate = (int8_t)out->gate,
                         .mode = (int8_t)out->mode, .faults = (int32_t)out->faults};
}

void fw_post_event(fw_t *fw, int64_t utime, int64_t cycle, int arm, int kind, int from, int to, uint32_t faults,
                   const char *text) {
  io_out_t *o = begin_msg(fw, IO_OUT_EVENT, utime);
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

void fw_post_mode_events(fw_t *fw, int a, int64_t cycle, int64_t t_us) {
  const tao_core_output_t *out = &fw->out[a];
  int arm = fw->opt.arms[a];
  char names[IO_TEXT_MAX - 40], text[IO_TEXT_MAX];
  if (out->faults_latched != fw->last_latched[a]) {
    uint32_t raised = out->faults_latched & ~fw->last_latched[a];
    if (raised) {
      tao_fault_string(raised, names, sizeof names);
      snprintf(text, sizeof text, "%s arm fault: %s", io_arm_name[arm], names);
      fw_post_event(fw, t_us, cycle, arm, TAO_EVENT_T_KIND_FAULT, out->mode, out->mode, raised, text);
    } else {
      snprintf(text, sizeof text, "%s arm faults cleared", io_arm_name[arm]);
      fw_post_event(fw, t_us, cycle, arm, TAO_EVENT_T_KIND_FAULT_CLEAR, out->mode, out->mode, 0, text);
    }
    fw->last_latched[a] = out->faults_latched;
  }
  if (out->mode != fw->last_mode[a]) {
    snprintf(text, sizeof text, "%s arm mode %s -> %s", io_arm_name[arm], tao_mode_name(fw->last_mode[a]),
             tao_mode_name(out->mode));
    fw_post_event(fw, t_us, cycle, arm, TAO_EVENT_T_KIND_MODE, fw->last_mode[a], out->mode, out->faults, text);
    fw->last_mode[a] = out->mode;
  }
}

void fw_post_gains_event(fw_t *fw, int a, const io_gains_t *g, int64_t cycle, int64_t t_us) {
  const tao_core_output_t *out = &fw->out[a];
  const int arm = fw->opt.arms[a];
  char text[IO_TEXT_MAX], why[IO_TEXT_MAX - 48];
  if (out->tel.gains_result == TAO_GAINS_ACCEPTED) {
    snprintf(text, sizeof text, "%s arm gains seq %lld accepted: ramp %.3g s (%.40s)", io_arm_name[arm],
             (long long)g->seq, g->ramp_s, g->source);
  } else {
    /* The core left its state as it was for a refused change: the same check words the same reason. */
    if (out->tel.gains_result == TAO_GAINS_REJECT_TIME)
      snprintf(why, sizeof why, "the cycle's time did not advance (TIME fault): not looked at");
    else
      tao_core_gains_check(&fw->core[a], &fw->gains_in[a], why, sizeof why);
    snprintf(text, sizeof text, "%s arm gains seq %lld refused: %s", io_arm_name[arm], (long long)g->seq, why);
  }
  fw_post_event(fw, t_us, cycle, arm, TAO_EVENT_T_KIND_GAINS, out->mode, out->mode,
                out->faults & TAO_FAULT_GAINS_REJECTED, text);
}

void fw_post_cycle(fw_t *fw, int a, const io_rec_input_t *rin, const tao_core_output_t *out, int64_t t_us,
                   int32_t step_ns, int32_t late_ns, const io_chunk_t *delivered, const io_gains_t *gains) {
  io_lcm_t *io = fw->lcm;
  if (!io) return;
  if (fw->opt.log_path) {
    io_out_t *o = begin_msg(fw, IO_OUT_REC_INPUT, t_us);
    o->u.rec_input = *rin;
    io_lcm_post(io, o);
    if (delivered) io_lcm_post_chunk_record(io, t_us, rin->cycle, delivered);
    if (gains) {
      o = begin_msg(fw, IO_OUT_REC_GAINS, t_us);
      o->u.rec_gains.cycle = rin->cycle;
      o->u.rec_gains.gains = *gains;
      io_lcm_post(io, o);
    }
    o = begin_msg(fw, IO_OUT_REC_OUTPUT, t_us);
    io_rec_output_t *ro = &o->u.rec_output;
    ro->head = arm_head(fw, a, out->cycle, out);
    memcpy(ro->q_cmd, out->q_cmd, sizeof ro->q_cmd);
    ro->raw_size = (int32_t)sizeof *out;
    memcpy(ro->raw, out, sizeof *out);
    io_lcm_post(io, o);
  }
  if (fw->opt.telemetry_decimation > 0 && rin->cycle % fw->opt.telemetry_decimation == 0) {
    io_out_t *o = begin_msg(fw, IO_OUT_TELEMETRY, t_us);
    io_telemetry_t *t = &o->u.telemetry;
    t->head = arm_head(fw, a, rin->cycle, out);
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
    io_lcm_post(io, o);
  }
}

int fw_post_state(fw_t *fw, int a, const io_rec_input_t *rin, const tao_core_output_t *out, int64_t t_us,
                  int request) {
  if (!fw->lcm) return 0;
  io_out_t *o = begin_msg(fw, IO_OUT_STATE, t_us);
  io_state_t *s = &o->u.state;
  memset(s, 0, sizeof *s);
  s->head = arm_head(fw, a, rin->cycle, out);
  s->head.faults = (int32_t)(out->faults | out->faults_latched);
  s->chunk_seq = out->tel.chunk_seq;
  s->chunk_request = (int8_t)request;
  memcpy(s->q, rin->q, sizeof s->q);
  memcpy(s->qd, rin->qd, sizeof s->qd);
  memcpy(s->q_cmd, out->q_cmd, sizeof s->q_cmd);
  memcpy(s->wrench_ext, out->wrench_ext, sizeof s->wrench_ext);
  memcpy(s->p_tool, out->tel.T_tool.p, sizeof s->p_tool); /* the core's tool pose at the measured q */
  memcpy(s->R_tool, out->tel.T_tool.R, sizeof s->R_tool);
  s->gripper_opening = rin->gripper_opening;
  s->gripper_force = rin->gripper_force;
  s->gripper_cmd = out->gripper_cmd;
  io_lcm_post(fw->lcm, o);
  if (request) fw->last_request[a] = *o;
  return request;
}

void fw_post_stats(fw_t *fw, int64_t cycle, int64_t t_us) {
  if (!fw->lcm) return;
  io_out_t *o = begin_msg(fw, IO_OUT_STATS, t_us);
  io_stats_t *s = &o->u.stats;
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
    /* every frame not taken: E2E rejects, stale ones, and datagrams/reads that are no frame at all */
    s->can_rx_bad += (int64_t)(fw->bus[a].frames_bad + fw->bus[a].frames_stale + fw->bus[a].bus.stats.rx_malformed);
    s->can_tx_fail += (int64_t)fw->bus[a].tx_fail;
  }
  s->chunk_retries = fw->chunk_retries;
  s->feedback_missed = fw->feedback_missed_cycles;
  snprintf(s->can_transport, sizeof s->can_transport, "%.63s", fw->bus[0].describe);
  io_lcm_post(fw->lcm, o);
}
