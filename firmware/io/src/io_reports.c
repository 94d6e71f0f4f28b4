/* The bus as a safety contract (can_proto/README.md, "Safety contract"): the robot's reports into the record
 * input, its watchdogs (counted in cycles, so a loaded machine's stalls do not trip them in lockstep), the
 * firmware's own reports out (HEARTBEAT_FW, FAULT_FW, ESTOP_FW) and the CMD_MODE that says what q_cmd does. */
#include <string.h>

#include "io_fw.h"

uint8_t fw_can_mode(const tao_core_output_t *out) {
  if (out->mode == TAO_MODE_INIT) return TAO_CAN_MODE_DISABLED; /* q_cmd not valid yet: the measured q goes out */
  if (out->mode == TAO_MODE_RUN) return TAO_CAN_MODE_POSITION;
  /* HOLD and FAULT: POSITION while q_cmd still decelerates (the numbers move), HOLD once it stands (at rest, or
   * following an arm the robot has stopped): the robot's fault reset wants a HOLD or DISABLED command. */
  for (int j = 0; j < TAO_CORE_NJ; ++j)
    if (out->qd_cmd[j] != 0.0) return TAO_CAN_MODE_POSITION;
  return TAO_CAN_MODE_HOLD;
}

uint32_t fw_robot_from_rec(int32_t joint_status) {
  const uint32_t s = (uint32_t)joint_status;
  uint32_t r = 0;
  for (int j = 0; j < TAO_CORE_NJ; ++j) {
    const uint32_t st = (s >> (2 * j)) & 3u;
    if (st == TAO_CAN_JOINT_FAULT) r |= TAO_ROBOT_FAULT;
    if (st == TAO_CAN_JOINT_DISABLED) r |= TAO_ROBOT_DISABLED;
  }
  if (s & IO_ROBOT_ESTOP) r |= TAO_ROBOT_ESTOP;
  if (s & IO_ROBOT_FAULT) r |= TAO_ROBOT_FAULT;
  if (s & IO_ROBOT_FT_FAULT) r |= TAO_ROBOT_FT_FAULT;
  if (s & IO_ROBOT_LINK_LOST) r |= TAO_ROBOT_LINK_LOST;
  if (s & IO_ROBOT_SYNC_GAP) r |= TAO_ROBOT_SYNC_GAP;
  if (s & ~(IO_ROBOT_ALL | 0x3fffu)) r |= TAO_ROBOT_FAULT; /* an unknown bit: not to be ignored */
  return r;
}

uint32_t fw_robot_watch(fw_t *fw, int a, int64_t cycle) {
  fw_link_watch_t *w = &fw->link[a];
  const io_bus_t *b = &fw->bus[a];
  if (!b->have_sync && !b->have_cycle) return io_bus_robot_bits(b); /* nothing heard yet: nothing to watch */
  if (!w->started) {
    w->started = 1;
    w->hb_cycle = w->sync_cycle = cycle;
    w->hb_seen = b->hb_count;
    w->sync_seen = b->sync_count;
  }
  if (b->hb_count != w->hb_seen) {
    w->hb_seen = b->hb_count;
    w->hb_cycle = cycle;
  }
  if (b->sync_count != w->sync_seen) {
    w->sync_seen = b->sync_count;
    w->sync_cycle = cycle;
  }
  int lost = cycle - w->hb_cycle > IO_HB_TIMEOUT_CYCLES;
  /* Lockstep: SYNC is the clock (its silence is the loop's bus-silence path); real time: a watchdog of its own,
   * and a cycle without a new SYNC is one whose command the robot drops (it carries the newest SYNC's cycle, which
   * the robot's period has left): the core holds the command then (TAO_ROBOT_SYNC_GAP). */
  const int gap = !fw->opt.lockstep && w->sync_cycle != cycle;
  if (!fw->opt.lockstep && cycle - w->sync_cycle > IO_SYNC_TIMEOUT_CYCLES) lost = 1;
  if (lost) w->lost_cycles++;
  if (gap) w->gap_cycles++;
  return io_bus_robot_bits(b) | (lost ? IO_ROBOT_LINK_LOST : 0u) | (gap ? IO_ROBOT_SYNC_GAP : 0u);
}

/* ESTOP_REASON of the firmware's e-stop: the robot's own reason echoed, WATCHDOG for a lost link. */
static uint8_t estop_reason(const io_bus_t *b, uint32_t robot) {
  if (robot & IO_ROBOT_ESTOP) return b->estop_reason ? b->estop_reason : 1u /* OPERATOR */;
  return 2u; /* WATCHDOG */
}

/* NODE_STATE of HEARTBEAT_FW. */
static uint8_t node_state(const tao_core_output_t *out, int estop) {
  switch (out->mode) {
    case TAO_MODE_INIT: return TAO_CAN_NODE_PREOP;
    case TAO_MODE_FAULT: return estop ? TAO_CAN_NODE_SAFE_STOP : TAO_CAN_NODE_FAULT;
    default: return TAO_CAN_NODE_OPERATIONAL;
  }
}

void fw_send_reports(fw_t *fw, int a, int64_t cycle, const io_rec_input_t *rin, const tao_core_output_t *out) {
  fw_link_watch_t *w = &fw->link[a];
  io_bus_t *b = &fw->bus[a];
  const uint32_t robot = (uint32_t)rin->joint_status;
  /* FAULT_FW: on every change of the latched mask; code = the lowest newly latched fault bit + 1, 0 = cleared */
  if (out->faults_latched != w->fault_sent) {
    const uint32_t raised = out->faults_latched & ~w->fault_sent;
    const uint16_t code = raised ? (uint16_t)(__builtin_ctz(raised) + 1) : 0;
    if (io_bus_send_fault(b, code, out->faults_latched) == 0) w->fault_sent = out->faults_latched;
  }
  /* ESTOP_FW: the firmware joins the robot's e-stop, and stops a robot it cannot hear; on every change and every
   * IO_ESTOP_REPEAT_CYCLES while active */
  const int estop = (robot & (IO_ROBOT_ESTOP | IO_ROBOT_LINK_LOST)) != 0;
  if (estop != w->estop_sent || (estop && cycle - w->estop_cycle >= IO_ESTOP_REPEAT_CYCLES)) {
    if (io_bus_send_estop(b, estop, estop ? estop_reason(b, robot) : 0u) == 0) {
      w->estop_sent = estop;
      w->estop_cycle = cycle;
    }
  }
  /* HEARTBEAT_FW every IO_HB_PERIOD_CYCLES; uptime in firmware cycles (lockstep: simulated, deterministic) */
  if (cycle % IO_HB_PERIOD_CYCLES == 0) {
    const double ms = (double)fw->cycles_run * fw->params[a].dt * 1e3;
    io_bus_send_heartbeat(b, node_state(out, estop), (uint32_t)ms);
  }
}
