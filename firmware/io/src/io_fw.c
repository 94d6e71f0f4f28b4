/* The firmware's life cycle (see tao/io_loop.h): options, start-up and the safe shutdown. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "io_fw.h"
#include "tao/io_config.h"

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
  o->io_priority = 60; /* below the loop (80) and the emulator's robot clock (70) */
  o->cpu_latency_us = 0;
  o->rezero_at_start = 1;
}

int fw_init(fw_t *fw, const fw_options_t *o, char *msg, size_t msg_len) {
  memset(fw, 0, sizeof *fw);
  fw->opt = *o;
  fw->rt.pm_qos_fd = -1;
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
  lc.rx_priority = o->lockstep ? 0 : o->io_priority;
  fw->lcm = io_lcm_start(&lc, msg, msg_len);
  if (!fw->lcm) return -1;
  /* Idle CPUs that wake fast, in both modes: a lockstep cycle is a ping-pong of wake-ups between processes,
   * and on a VM a halted vCPU takes tens of us to wake (cpuidle haltpoll: with the request it polls). */
  fw->rt = io_rt_setup(o->lockstep ? 0 : o->rt_priority, o->cpu_latency_us);
  if (!o->lockstep) {
    char text[IO_TEXT_MAX];
    const int io_fifo = o->io_priority > 0 && io_lcm_rx_fifo_errno(fw->lcm) == 0;
    snprintf(text, sizeof text, "real time: SCHED_FIFO %s, mlockall %s, CPU latency request %s, LCM threads %s",
             fw->rt.sched_fifo ? "granted" : (o->rt_priority ? "NOT permitted, running SCHED_OTHER" : "not asked"),
             fw->rt.mlocked ? "ok" : "NOT permitted (page faults possible)",
             fw->rt.pm_qos_fd >= 0 ? "held" : "not held", io_fifo ? "SCHED_FIFO" : "SCHED_OTHER");
    fw_post_event(fw, 0, 0, -1, fw->rt.sched_fifo && fw->rt.mlocked ? TAO_EVENT_T_KIND_START : TAO_EVENT_T_KIND_WARN, 0, 0, 0, text);
  }
  char text[IO_TEXT_MAX];
  snprintf(text, sizeof text, "start: %s, %d arm(s), bus %s", o->lockstep ? "lockstep" : "real time", o->narms,
           fw->bus[0].describe);
  fw_post_event(fw, 0, 0, -1, TAO_EVENT_T_KIND_START, 0, 0, 0, text);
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
    uint64_t gaps = 0;
    for (int a = 0; a < fw->opt.narms; ++a) gaps += fw->link[a].gap_cycles;
    snprintf(text, sizeof text, "stop (%s) after %lld cycles; arms told to HOLD", why, (long long)fw->cycles_run);
    if (!fw->opt.lockstep) { /* the cycles whose command the robot could not take (TAO_ROBOT_SYNC_GAP) */
      const size_t n = strlen(text);
      snprintf(text + n, sizeof text - n, "; %llu cycle(s) without a new SYNC, their commands held",
               (unsigned long long)gaps);
    }
    fw_post_event(fw, t_us, fw->last_cycle, -1, TAO_EVENT_T_KIND_STOP, 0, 0, 0, text);
    if (io_lcm_out_dropped(fw->lcm) > 0) {
      snprintf(text, sizeof text, "%lld outbound messages dropped (ring full): the record log has gaps",
               (long long)io_lcm_out_dropped(fw->lcm));
      fw_post_event(fw, t_us, fw->last_cycle, -1, TAO_EVENT_T_KIND_WARN, 0, 0, 0, text);
    }
    fw_post_stats(fw, fw->last_cycle, t_us);
    io_lcm_stop(fw->lcm); /* drains the ring, flushes and closes the log */
    fw->lcm = NULL;
  }
  io_rt_release(&fw->rt);
  for (int a = 0; a < fw->opt.narms; ++a)
    if (fw->bus_open[a]) io_bus_close(&fw->bus[a]);
}
