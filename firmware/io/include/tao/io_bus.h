/* tao/io_bus.h — the firmware side of one arm's CAN FD bus (can_proto: transport, E2E, messages).
 *
 * The protocol (message sequence per period, timing, every error's reaction) is the contract in can_proto/README.md.
 * Lockstep (the robot is the clock): io_bus_wait_cycle() blocks until SYNC(k) and the feedback of cycle k are in
 * (SYNC, JOINT_STATE, WRENCH in any order), the firmware steps the core once and sends JOINT_CMD(k); the robot
 * advances only then. Real time: io_bus_poll() drains whatever arrived without blocking and keeps the newest fresh
 * feedback (fresh_cycle_byte in io_bus.c). The robot's reports (ESTOP_ROBOT, FAULT_ROBOT, HEARTBEAT_ROBOT) are
 * kept as levels (io_bus_robot_bits); the firmware's own (HEARTBEAT_FW, FAULT_FW, ESTOP_FW) go out by the
 * io_bus_send_* calls (when: io_reports.c, fw_send_reports).
 * A gripper adds GRIPPER_STATE (robot, every 10th cycle) and GRIPPER_CMD (firmware, every 10th cycle, before that
 * cycle's JOINT_CMD): 100 Hz.
 * Every frame goes through E2E classification; corrupted, repeated, skipped, out-of-order, wrong-length and
 * unknown frames are counted (tao_e2e_counts_t) and never reach the feedback; E2E-valid frames of another period
 * are counted in frames_stale and dropped. */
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

/* Real time: feedback older than this many cycles behind the newest SYNC is stale (< 128, half the cycle byte's
 * wrap; 20 = the core's feedback timeout, a frame older than that would have faulted it anyway). */
#define IO_FRESH_CYCLES 20

/* The robot's reports as the record keeps them: rec_input_t.joint_status bits 16.. (bits 0..13 are STATUS_J1..7,
 * 2 bits each). fw_input_from_rec (io_cycle.c) turns both into the core's tao_robot_t. */
#define IO_ROBOT_ESTOP (1u << 16)     /* ESTOP_ROBOT active */
#define IO_ROBOT_FAULT (1u << 17)     /* FAULT_ROBOT FAULT_ACTIVE != 0 */
#define IO_ROBOT_FT_FAULT (1u << 18)  /* newest WRENCH: FT_STATUS sensor fault, or not valid */
#define IO_ROBOT_LINK_LOST (1u << 19) /* heartbeat / real-time SYNC watchdog (io_reports.c) */
#define IO_ROBOT_SYNC_GAP (1u << 20)  /* real time: no new SYNC since the last cycle (io_reports.c) */
#define IO_ROBOT_ALL (IO_ROBOT_ESTOP | IO_ROBOT_FAULT | IO_ROBOT_FT_FAULT | IO_ROBOT_LINK_LOST | IO_ROBOT_SYNC_GAP)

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
  int have_js, have_wr, have_sync; /* 1 once one was accepted */
  /* The robot's reports (levels, until the robot reports otherwise) */
  int estop_robot;            /* ESTOP_ROBOT: 1 while active */
  uint8_t estop_reason;       /* its ESTOP_REASON */
  uint32_t robot_fault_active; /* FAULT_ROBOT: FAULT_ACTIVE mask */
  uint16_t robot_fault_code;  /* FAULT_ROBOT: FAULT_CODE of the newest report */
  uint8_t hb_state;           /* HEARTBEAT_ROBOT: NODE_STATE of the newest */
  uint64_t sync_count;        /* accepted SYNC frames (the watchdogs look for a change) */
  uint64_t hb_count;          /* accepted HEARTBEAT_ROBOT frames */
  uint64_t estop_frames, fault_frames; /* accepted ESTOP_ROBOT / FAULT_ROBOT frames */
  uint64_t frames_ok;         /* accepted frames */
  uint64_t frames_bad;        /* every E2E reject */
  uint64_t frames_stale;      /* E2E-valid but not of the awaited period (old/replayed SYNC, feedback with another
                               * cycle byte; real time: older than the newest): ignored */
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

/* The robot's reports now, as IO_ROBOT_* bits (without LINK_LOST, which the cycle's watchdogs add). */
uint32_t io_bus_robot_bits(const io_bus_t *b);

/* The firmware's own reports (g1_arm.dbc): HEARTBEAT_FW, FAULT_FW (code = fault bit + 1, active = mask), ESTOP_FW
 * (reason = ESTOP_REASON). 0 ok, else counted in tx_fail. */
int io_bus_send_heartbeat(io_bus_t *b, uint8_t node_state, uint32_t uptime_ms);
int io_bus_send_fault(io_bus_t *b, uint16_t code, uint32_t active);
int io_bus_send_estop(io_bus_t *b, int active, uint8_t reason);

/* Send GRIPPER_CMD for cycle `cycle`: mode (tao_can_grip_mode_t) and opening [m]. 0 ok, else counted in tx_fail. */
int io_bus_send_gripper(io_bus_t *b, uint32_t cycle, uint8_t mode, double opening_m);

#ifdef __cplusplus
}
#endif
#endif /* TAO_IO_BUS_H */
