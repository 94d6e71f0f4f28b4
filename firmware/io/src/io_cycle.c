/* One cycle of the firmware, for every arm in core order (see tao/io_loop.h and io_fw.h). */
#include <stdio.h>
#include <string.h>

#include "io_fw.h"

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

/* The gripper's CMD mode on the bus for the core's gripper stream: a command once there is one, else hold. */
static uint8_t fw_gripper_mode(int32_t gripper_mode) {
  return gripper_mode == TAO_GRIPPER_NONE ? TAO_CAN_GRIP_HOLD : TAO_CAN_GRIP_POSITION;
}

void fw_input_from_rec(const io_rec_input_t *r, int64_t t_us, const tao_core_chunk_t *chunk,
                       const tao_core_gains_t *gains, tao_core_input_t *in) {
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
  in->robot = fw_robot_from_rec(r->joint_status);
  in->chunk = chunk;
  in->gains = gains;
  in->gripper_opening = r->gripper_opening;
  in->gripper_fresh = r->gripper_fresh;
}

/* The bus's newest feedback as the record keeps it: what enters the core this cycle. */
static void rec_from_bus(const io_bus_t *b, int64_t cycle, int arm, int fresh, uint32_t robot, io_rec_input_t *r) {
  memset(r, 0, sizeof *r);
  r->joint_status = (int32_t)robot;
  r->cycle = cycle;
  r->arm = (int8_t)arm;
  r->feedback_fresh = (int8_t)fresh;
  for (int j = 0; j < TAO_KIN_NJ; ++j) {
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
  r->gripper_opening = b->gs.opening_m;
  r->gripper_force = b->gs.force_N;
  r->gripper_status = b->gs.status;
  r->gripper_fresh = (int8_t)(b->gs_new && (b->gs.status & TAO_CAN_GRIP_VALID) != 0);
}

/* Chunks of arm a that are due at `cycle`: real time delivers the newest on arrival; lockstep sync holds each
 * until obs_cycle + latency. Returns the delivered chunk (the core reads its `chunk`) or NULL. */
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
      p->deliver_cycle = fw->opt.lockstep && fw->opt.sync_policy ? c->chunk.obs_cycle + fw->opt.policy_latency_cycles
                                                                  : cycle;
    }
  }
  if (p->pending && cycle >= p->deliver_cycle) {
    p->pending = 0;
    return &p->c;
  }
  return NULL;
}

void fw_cycle(fw_t *fw, int64_t cycle, int64_t t_us, const int fresh[IO_NARMS], int32_t late_ns) {
  int want_chunk = 0;
  for (int a = 0; a < fw->opt.narms; ++a) {
    io_rec_input_t rin;
    rec_from_bus(&fw->bus[a], cycle, fw->opt.arms[a], fresh[a], fw_robot_watch(fw, a, cycle), &rin);
    fw->bus[a].gs_new = 0;
    rin.commands = TAO_CMD_ENABLE;
    int64_t op_seq = 0;
    const uint32_t op = io_lcm_operator_take(fw->lcm, a, &op_seq);
    if (op) { /* an operator's command (validated by the io thread): delivered once, logged */
      char text[IO_TEXT_MAX];
      snprintf(text, sizeof text, "operator command%s%s (seq %lld)", op & TAO_CMD_CLEAR_FAULT ? " CLEAR_FAULT" : "",
               op & TAO_CMD_REZERO ? " REZERO" : "", (long long)op_seq);
      fw_post_event(fw, t_us, cycle, fw->opt.arms[a], TAO_EVENT_T_KIND_WARN, fw->out[a].mode, fw->out[a].mode, 0, text);
      /* The operator's clear is also the operator's restart: ENABLE is withheld on the clearing cycle, so the
       * next cycle's ENABLE is given anew (a reset by itself never restarts motion: safety.h, await_enable_edge). */
      rin.commands = (int32_t)(op & TAO_CMD_CLEAR_FAULT ? op : (op | (uint32_t)rin.commands));
    }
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
    fw_input_from_rec(&rin, t_us, delivered ? &delivered->chunk : NULL, have_gains ? &fw->gains_in[a] : NULL, &in);
    int64_t t0 = io_now_ns();
    tao_core_step(&fw->core[a], &in, &fw->out[a]);
    int32_t step_ns = fw->opt.lockstep ? 0 : (int32_t)(io_now_ns() - t0); /* lockstep logs stay deterministic */
    const tao_core_output_t *out = &fw->out[a];
    const double *q_send = out->mode == TAO_MODE_INIT ? rin.q : out->q_cmd;
    /* The command answers the robot's period: in lockstep that is this cycle; in real time the two clocks are
     * independent and the command carries the cycle of the newest SYNC seen (the state it was computed from). */
    uint32_t cmd_cycle = fw->opt.lockstep ? (uint32_t)cycle : fw->bus[a].sync.cycle;
    fw_send_reports(fw, a, cycle, &rin, out); /* before the command: the robot knows the state it applies it in */
    /* The gripper at 100 Hz, before the JOINT_CMD that lets the robot step (lockstep: it is in by then). */
    if (cycle % 10 == 0 && fw->core[a].chain.gripper.opening_max > 0.0)
      io_bus_send_gripper(&fw->bus[a], cmd_cycle, fw_gripper_mode(out->gripper_mode), out->gripper_cmd);
    io_bus_send_cmd(&fw->bus[a], cmd_cycle, fw_can_mode(out), q_send);
    fw_post_cycle(fw, a, &rin, out, t_us, step_ns, late_ns, delivered, have_gains ? &gains : NULL);
    if (have_gains) fw_post_gains_event(fw, a, &gains, cycle, t_us);
    fw_post_mode_events(fw, a, cycle, t_us);
    if (fresh[a]) fw->have_feedback[a] = 1;
    /* No observation before the robot has been heard from: q would be zeros, and a policy planning from it
     * would plan from a pose the arm is not in. */
    if (cycle % fw->opt.state_every == 0 && fw->have_feedback[a]) {
      int request = fw->opt.lockstep && fw->opt.sync_policy && fw->state_count % fw->opt.chunk_every_states == 0;
      want_chunk |= fw_post_state(fw, a, &rin, out, t_us, request);
    }
  }
  if (cycle % fw->opt.state_every == 0) fw->state_count++;
  if (cycle % 1000 == 0) fw_post_stats(fw, cycle, t_us);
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
          fw_post_event(fw, t_us, cycle, fw->opt.arms[a], TAO_EVENT_T_KIND_WARN, fw->out[a].mode, fw->out[a].mode, 0,
                     IO_LOCKSTEP_CHUNK_TEXT ": running on without waiting (watchdog)");
          break;
        }
        fw->chunk_retries++;
        io_lcm_post(fw->lcm, &fw->last_request[a]);
      }
      if (!fw->policy_alive) break;
    }
  }
}

