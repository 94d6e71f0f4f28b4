/* Firmware side of one arm's bus (see tao/io_bus.h). */
#include "tao/io_bus.h"

#include <string.h>

#include "tao/io_rt.h"

int io_bus_open(io_bus_t *b, const char *spec) {
  memset(b, 0, sizeof *b);
  tao_e2e_rx_init(&b->rx);
  tao_e2e_tx_init(&b->tx);
  int rc = tao_can_open(&b->bus, spec, NULL);
  if (rc != TAO_CAN_OK) return rc;
  tao_can_describe(&b->bus, b->describe, sizeof b->describe);
  return 0;
}

void io_bus_close(io_bus_t *b) { tao_can_close(&b->bus); }

/* The robot's reports about itself (levels: each holds until the robot reports otherwise). 1 if m was one. */
static int take_report(io_bus_t *b, const tao_can_msg_t *m) {
  if (m->index == TAO_CAN_IDX_ESTOP_ROBOT) {
    b->estop_robot = m->u.estop.active != 0;
    b->estop_reason = m->u.estop.reason;
    b->estop_frames++;
  } else if (m->index == TAO_CAN_IDX_FAULT_ROBOT) {
    b->robot_fault_active = m->u.fault.active;
    b->robot_fault_code = m->u.fault.code;
    b->fault_frames++;
  } else if (m->index == TAO_CAN_IDX_HEARTBEAT_ROBOT) {
    b->hb_state = m->u.heartbeat.state;
    b->hb_count++;
  } else {
    return 0;
  }
  return 1;
}

/* Real time: freshness beyond E2E's 8-bit counter (which passes a frame 129..255 frames old as "skipped"). A
 * feedback frame's cycle byte must lie within IO_FRESH_CYCLES behind the newest SYNC's 32-bit cycle (or one ahead:
 * its SYNC may follow it) and be newer than the newest accepted frame of its kind. Returns 1 if it is fresh. */
static int fresh_cycle_byte(const io_bus_t *b, int have, uint8_t newest, uint8_t c) {
  if (!b->have_sync) return 0;                                      /* no period to answer yet */
  const uint8_t behind = (uint8_t)((uint8_t)b->sync.cycle + 1u - c); /* 0 = one ahead of the newest SYNC */
  if (behind > IO_FRESH_CYCLES + 1) return 0;
  const uint8_t ahead = (uint8_t)(c - newest);                      /* of the newest accepted, mod 256 */
  return !have || (ahead != 0 && ahead < 128);
}

static void take_frame(io_bus_t *b, const struct canfd_frame *f, uint64_t t_ns) {
  tao_can_msg_t m;
  tao_e2e_status_t s = tao_can_decode(&b->rx, f, &m);
  if (!tao_e2e_accepted(s)) {
    b->frames_bad++;
    return;
  }
  if (m.index == TAO_CAN_IDX_JOINT_STATE) {
    if (!fresh_cycle_byte(b, b->have_js, b->js.cycle, m.u.joint_state.cycle)) {
      b->frames_stale++;
      return;
    }
    b->js = m.u.joint_state;
    b->js_new = b->have_js = 1;
  } else if (m.index == TAO_CAN_IDX_WRENCH) {
    if (!fresh_cycle_byte(b, b->have_wr, b->wr.cycle, m.u.wrench.cycle)) {
      b->frames_stale++;
      return;
    }
    b->wr = m.u.wrench;
    b->wr_new = b->have_wr = 1;
  } else if (m.index == TAO_CAN_IDX_SYNC) {
    if (b->have_sync && m.u.sync.cycle <= b->sync.cycle) {
      b->frames_stale++;
      return;
    }
    b->sync = m.u.sync;
    b->sync_new = b->have_sync = 1;
    b->sync_count++;
    b->sync_rx_ns = (int64_t)t_ns;
  } else if (m.index == TAO_CAN_IDX_GRIPPER_STATE) {
    b->gs = m.u.gripper_state;
    b->gs_new = 1;
  } else {
    (void)take_report(b, &m);
  }
  b->frames_ok++;
}

int io_bus_poll(io_bus_t *b) {
  struct canfd_frame f;
  int n = 0;
  uint64_t t_ns = 0;
  while (tao_can_recv(&b->bus, &f, &t_ns, 0) == TAO_CAN_OK) {
    take_frame(b, &f, t_ns);
    ++n;
  }
  return n;
}

static int have_sync(const io_bus_t *b, uint8_t k) {
  (void)k;
  return b->sync_new;
}
static int have_feedback(const io_bus_t *b, uint8_t k) {
  return b->js_new && b->wr_new && b->js.cycle == k && b->wr.cycle == k;
}

/* Receive one frame into the bus state, but during a lockstep wait only what belongs to the awaited period:
 * SYNC must move forward (a replayed or stale SYNC is counted as bad and ignored), joint state and wrench must
 * carry the cycle byte of the SYNC they follow. E2E alone cannot tell a replayed *sequence* from a restarted
 * sender (it resynchronises after a few in-order frames); the cycle index can. */
static void take_lockstep(io_bus_t *b, const struct canfd_frame *f, int want_sync, uint8_t k) {
  tao_can_msg_t m;
  tao_e2e_status_t s = tao_can_decode(&b->rx, f, &m);
  if (!tao_e2e_accepted(s)) {
    b->frames_bad++;
    return;
  }
  if (m.index == TAO_CAN_IDX_SYNC) {
    if (!want_sync || (b->have_cycle && m.u.sync.cycle <= b->last_sync_cycle)) {
      b->frames_stale++;
      return;
    }
    b->sync = m.u.sync;
    b->sync_new = 1;
    b->sync_count++;
  } else if (m.index == TAO_CAN_IDX_JOINT_STATE) {
    /* Before the SYNC of the period (the contract allows SYNC, JOINT_STATE, WRENCH in any order): kept, and used
     * once the SYNC names its cycle (have_feedback compares the byte). After it: only the period's own. */
    if (!want_sync && m.u.joint_state.cycle != k) {
      b->frames_stale++;
      return;
    }
    b->js = m.u.joint_state;
    b->js_new = b->have_js = 1;
  } else if (m.index == TAO_CAN_IDX_WRENCH) {
    if (!want_sync && m.u.wrench.cycle != k) {
      b->frames_stale++;
      return;
    }
    b->wr = m.u.wrench;
    b->wr_new = b->have_wr = 1;
  } else if (m.index == TAO_CAN_IDX_GRIPPER_STATE) {
    if (!want_sync && m.u.gripper_state.cycle != k) { /* like the joint state: before the SYNC, or the period's */
      b->frames_stale++;
      return;
    }
    b->gs = m.u.gripper_state;
    b->gs_new = 1;
  } else {
    (void)take_report(b, &m);
  }
  b->frames_ok++;
}

static int recv_lockstep(io_bus_t *b, int64_t deadline_ns, int want_sync, uint8_t k) {
  struct canfd_frame f;
  while (!(want_sync ? have_sync(b, k) : have_feedback(b, k))) {
    int64_t left_us = (deadline_ns - io_now_ns()) / 1000;
    if (left_us <= 0) {
      /* Past the deadline, what is already queued still counts: on a loaded machine this thread can be
       * descheduled longer than the timeout while the frames sat in the socket. */
      while (!(want_sync ? have_sync(b, k) : have_feedback(b, k)) &&
             tao_can_recv(&b->bus, &f, NULL, 0) == TAO_CAN_OK)
        take_lockstep(b, &f, want_sync, k);
      return want_sync ? have_sync(b, k) : have_feedback(b, k);
    }
    if (tao_can_recv(&b->bus, &f, NULL, left_us) == TAO_CAN_OK) take_lockstep(b, &f, want_sync, k);
  }
  return 1;
}

int io_bus_wait_cycle(io_bus_t *b, int64_t timeout_us, int64_t feedback_timeout_us, uint32_t *cycle, int *fresh) {
  b->sync_new = 0;
  b->js_new = b->wr_new = 0;
  if (!recv_lockstep(b, io_now_ns() + timeout_us * 1000, 1, 0)) return 0;
  *cycle = b->sync.cycle;
  b->last_sync_cycle = b->sync.cycle;
  b->have_cycle = b->have_sync = 1;
  uint8_t k = (uint8_t)(b->sync.cycle & 0xffu);
  /* Feedback that came before the SYNC counts only if it is of this period; else it is stale and dropped. */
  if (b->js_new && b->js.cycle != k) {
    b->js_new = 0;
    b->frames_stale++;
  }
  if (b->wr_new && b->wr.cycle != k) {
    b->wr_new = 0;
    b->frames_stale++;
  }
  *fresh = recv_lockstep(b, io_now_ns() + feedback_timeout_us * 1000, 0, k);
  return 1;
}

uint32_t io_bus_robot_bits(const io_bus_t *b) {
  uint32_t r = 0;
  if (b->estop_robot) r |= IO_ROBOT_ESTOP;
  if (b->robot_fault_active) r |= IO_ROBOT_FAULT;
  if (b->have_wr && ((b->wr.status & TAO_CAN_FT_FAULT) || !(b->wr.status & TAO_CAN_FT_VALID))) r |= IO_ROBOT_FT_FAULT;
  return r;
}

/* An encoded frame (rc of its encoder) onto the bus; a refused or unsent frame is counted. */
static int send_frame(io_bus_t *b, int rc, const struct canfd_frame *f) {
  if (rc < 0 || tao_can_send(&b->bus, f) != TAO_CAN_OK) {
    b->tx_fail++;
    return -1;
  }
  return 0;
}

int io_bus_send_heartbeat(io_bus_t *b, uint8_t node_state, uint32_t uptime_ms) {
  const tao_can_heartbeat_t hb = {.state = node_state, .uptime_ms = uptime_ms};
  struct canfd_frame f;
  return send_frame(b, tao_can_encode_heartbeat(&b->tx, TAO_CAN_NODE_FW, &hb, &f), &f);
}

int io_bus_send_fault(io_bus_t *b, uint16_t code, uint32_t active) {
  const tao_can_fault_t fl = {.code = code, .joint = 0, .active = active};
  struct canfd_frame f;
  return send_frame(b, tao_can_encode_fault(&b->tx, TAO_CAN_NODE_FW, &fl, &f), &f);
}

int io_bus_send_estop(io_bus_t *b, int active, uint8_t reason) {
  const tao_can_estop_t e = {.active = (uint8_t)(active != 0), .reason = reason};
  struct canfd_frame f;
  return send_frame(b, tao_can_encode_estop(&b->tx, TAO_CAN_NODE_FW, &e, &f), &f);
}

int io_bus_send_cmd(io_bus_t *b, uint32_t cycle, uint8_t mode, const double q_cmd_rad[TAO_CAN_NJ]) {
  tao_can_joint_cmd_t c;
  c.cycle = (uint8_t)(cycle & 0xffu);
  c.mode = mode;
  memcpy(c.q_cmd_rad, q_cmd_rad, sizeof c.q_cmd_rad);
  struct canfd_frame f;
  return send_frame(b, tao_can_encode_joint_cmd(&b->tx, &c, &f), &f);
}

int io_bus_send_gripper(io_bus_t *b, uint32_t cycle, uint8_t mode, double opening_m) {
  const tao_can_gripper_cmd_t c = {(uint8_t)(cycle & 0xffu), mode, opening_m};
  struct canfd_frame f;
  return send_frame(b, tao_can_encode_gripper_cmd(&b->tx, &c, &f), &f);
}
