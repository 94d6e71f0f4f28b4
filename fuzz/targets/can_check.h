/* What the CAN targets check on every frame that reaches tao_can_decode (shared by can_frames.c and can_udp.c):
 *   - every frame is counted exactly once in the receiver's totals;
 *   - an accepted message is one the encoder takes back as it is (no refusal, no clamping: the decoder only
 *     returns finite values inside the DBC ranges), and decoding that frame again gives the same message.
 * A violation aborts, which libFuzzer reports as a crash with the input saved. */
#ifndef TAO_FUZZ_CAN_CHECK_H
#define TAO_FUZZ_CAN_CHECK_H

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "tao/can_msg.h"

static int can_reencode(const tao_can_msg_t *m, struct canfd_frame *f) {
  tao_e2e_tx_t tx;
  tao_e2e_tx_init(&tx);
  switch (m->index) {
    case TAO_CAN_IDX_SYNC: return tao_can_encode_sync(&tx, &m->u.sync, f);
    case TAO_CAN_IDX_JOINT_CMD: return tao_can_encode_joint_cmd(&tx, &m->u.joint_cmd, f);
    case TAO_CAN_IDX_JOINT_STATE: return tao_can_encode_joint_state(&tx, &m->u.joint_state, f);
    case TAO_CAN_IDX_WRENCH: return tao_can_encode_wrench(&tx, &m->u.wrench, f);
    case TAO_CAN_IDX_GRIPPER_CMD: return tao_can_encode_gripper_cmd(&tx, &m->u.gripper_cmd, f);
    case TAO_CAN_IDX_GRIPPER_STATE: return tao_can_encode_gripper_state(&tx, &m->u.gripper_state, f);
    case TAO_CAN_IDX_ESTOP_FW:
    case TAO_CAN_IDX_ESTOP_ROBOT: return tao_can_encode_estop(&tx, m->node, &m->u.estop, f);
    case TAO_CAN_IDX_FAULT_FW:
    case TAO_CAN_IDX_FAULT_ROBOT: return tao_can_encode_fault(&tx, m->node, &m->u.fault, f);
    case TAO_CAN_IDX_HEARTBEAT_FW:
    case TAO_CAN_IDX_HEARTBEAT_ROBOT: return tao_can_encode_heartbeat(&tx, m->node, &m->u.heartbeat, f);
    default: return TAO_CAN_MSG_EINVAL;
  }
}

static uint64_t can_counted(const tao_e2e_rx_t *rx) {
  uint64_t n = 0;
  for (int s = 0; s < TAO_E2E_NSTATUS; s++) n += rx->total.count[s];
  return n;
}

/* One frame through the receiver state rx; *n_frames counts the frames given so far. */
static void can_decode_checked(tao_e2e_rx_t *rx, const struct canfd_frame *f, uint64_t *n_frames) {
  tao_can_msg_t m;
  memset(&m, 0, sizeof m);
  const tao_e2e_status_t s = tao_can_decode(rx, f, &m);
  if (++*n_frames != can_counted(rx)) abort();
  if (!tao_e2e_accepted(s)) return;
  struct canfd_frame again;
  memset(&again, 0, sizeof again);
  if (can_reencode(&m, &again) != TAO_CAN_MSG_OK) abort();
  tao_e2e_rx_t fresh;
  tao_e2e_rx_init(&fresh);
  tao_can_msg_t m2;
  memset(&m2, 0, sizeof m2);
  if (tao_can_decode(&fresh, &again, &m2) != TAO_E2E_OK || memcmp(&m, &m2, sizeof m) != 0) abort();
}

#endif
