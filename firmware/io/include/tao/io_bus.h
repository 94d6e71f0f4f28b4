/* tao/io_bus.h — the firmware side of one arm's CAN FD bus (can_proto: transport, E2E, messages).
 *
 * Per control cycle the robot (the emulator, or a real arm) puts on the bus: JOINT_STATE and WRENCH stamped
 * with the low byte of the cycle index, and SYNC carrying the full cycle index; the firmware answers with one
 * JOINT_CMD stamped with the same low byte. A gripper adds GRIPPER_STATE (robot, every 10th cycle, between SYNC and
 * JOINT_STATE) and GRIPPER_CMD (firmware, every 10th cycle, before that cycle's JOINT_CMD): 100 Hz. Lockstep (the robot is the clock): io_bus_wait_cycle() blocks until
 * SYNC(k) and the feedback of cycle k are in (in either order), the firmware steps the core once and sends
 * JOINT_CMD(k); the robot advances only then. Real time: io_bus_poll() drains whatever arrived without blocking
 * and keeps the newest feedback.
 * Every frame goes through E2E classification; corrupted, repeated, skipped, out-of-order, wrong-length and
 * unknown frames are counted (tao_e2e_counts_t) and never reach the feedback. */
#ifndef TAO_IO_BUS_H
#define TAO_IO_BUS_H

#include <stddef.h>
#include <stdint.h>

#include "tao/can_e2e.h"
#include "tao/can_msg.h"
#include "tao/can_transport.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  tao_can_bus_t bus;
  tao_e2e_rx_t rx;
  tao_e2e_tx_t tx;
  char describe[96];          /* "udp:vcan0@239.255.67.1:42001", "socketcan:vcan0" */
  /* newest accepted frames */
  tao_can_joint_state_t js;
  tao_can_wrench_t wr;
  tao_can_sync_t sync;
  tao_can_gripper_state_t gs;   /* the newest GRIPPER_STATE (status 0 until one arrived) */
  int js_new, wr_new, sync_new; /* set on arrival, cleared by io_bus_take_feedback() */
  int gs_new;                   /* set on arrival, cleared by the cycle that records it */
  int64_t sync_rx_ns;         /* CLOCK_MONOTONIC arrival of the newest SYNC [ns] (the real-time phase lock) */
  int estop_robot;            /* 1 once the robot sent ESTOP active */
  uint64_t frames_ok;         /* accepted frames */
  uint64_t frames_bad;        /* every E2E reject */
  uint64_t frames_stale;      /* lockstep: E2E-valid but not of the awaited period (old/replayed SYNC, feedback
                               * with another cycle byte): ignored */
  uint32_t last_sync_cycle;   /* lockstep: the last SYNC taken */
  int have_cycle;
  uint64_t tx_fail;           /* send errors + tx-queue-full drops */
} io_bus_t;

/* Open `spec` (tao/can_transport.h grammar: "udp:vcan0", "socketcan:vcan0", "auto:vcan0"). 0 or a TAO_CAN_* error. */
int io_bus_open(io_bus_t *b, const char *spec);
void io_bus_close(io_bus_t *b);

/* Real time: receive everything queued (no blocking). Returns the number of frames read. */
int io_bus_poll(io_bus_t *b);

/* Lockstep: wait up to timeout_us for SYNC and, after it, up to feedback_timeout_us for joint state + wrench
 * of the same cycle. 1 = SYNC arrived (*cycle set; *fresh = 1 if both feedback frames of that cycle arrived),
 * 0 = timeout (bus silence). */
int io_bus_wait_cycle(io_bus_t *b, int64_t timeout_us, int64_t feedback_timeout_us, uint32_t *cycle, int *fresh);

/* Send JOINT_CMD for cycle `cycle` (low byte on the wire). 0 ok, else counted in tx_fail. NaN never goes out:
 * the encoder refuses it (then nothing is sent and the robot's command watchdog holds the arm). */
int io_bus_send_cmd(io_bus_t *b, uint32_t cycle, uint8_t mode, const double q_cmd_rad[TAO_CAN_NJ]);

/* Send GRIPPER_CMD for cycle `cycle`: mode (tao_can_grip_mode_t) and opening [m]. 0 ok, else counted in tx_fail. */
int io_bus_send_gripper(io_bus_t *b, uint32_t cycle, uint8_t mode, double opening_m);

#ifdef __cplusplus
}
#endif
#endif /* TAO_IO_BUS_H */
