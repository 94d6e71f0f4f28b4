#define _POSIX_C_SOURCE 200809L
/* Line-oriented front end of the C codec for the Python cross-checks (tests/can_proto/test_cantools_equal.py).
 * stdin, one request per line (values as %.17g so they parse back exactly):
 *   enc sync <cycle> <mode>
 *   enc joint_cmd <cycle> <mode> <q1..q7>
 *   enc joint_state <cycle> <status1..7> <q1..7> <qd1..7> <tau1..7>
 *   enc wrench <cycle> <status> <fx fy fz> <tx ty tz>
 *   enc gripper_cmd <cycle> <mode> <opening>
 *   enc gripper_state <cycle> <status> <opening> <force>
 *   enc estop <fw|robot> <active> <reason>
 *   enc fault <fw|robot> <code> <joint> <active>
 *   enc heartbeat <fw|robot> <state> <uptime_ms>
 *   dec <id hex> <data hex>                    (an FD frame; prints the receiver's classification)
 * stdout, one line per request: "<rc> <id hex> <len> <data hex>" for enc, "<status name>" for dec.
 * One tx and one rx state for the whole run: counters advance like on a bus. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tao/can_msg.h"

static int node_of(const char *s, tao_can_node_t *n) {
  if (strcmp(s, "fw") == 0) { *n = TAO_CAN_NODE_FW; return 1; }
  if (strcmp(s, "robot") == 0) { *n = TAO_CAN_NODE_ROBOT; return 1; }
  return 0;
}

/* Next whitespace-separated token as double / unsigned. */
static double d(char **save) { const char *t = strtok_r(NULL, " \t\n", save); return t ? strtod(t, NULL) : 0.0; }
static unsigned long u(char **save) { const char *t = strtok_r(NULL, " \t\n", save); return t ? strtoul(t, NULL, 0) : 0ul; }

int main(void) {
  tao_e2e_tx_t tx;
  tao_e2e_rx_t rx;
  tao_e2e_tx_init(&tx);
  tao_e2e_rx_init(&rx);
  char line[4096];
  while (fgets(line, sizeof(line), stdin)) {
    char *save = NULL;
    const char *op = strtok_r(line, " \t\n", &save);
    if (!op) continue;
    if (strcmp(op, "dec") == 0) {
      struct canfd_frame f;
      memset(&f, 0, sizeof(f));
      f.can_id = (canid_t)u(&save);
      f.flags = CANFD_FDF | CANFD_BRS;
      const char *hex = strtok_r(NULL, " \t\n", &save);
      for (size_t i = 0; hex && hex[2 * i] && hex[2 * i + 1] && i < CANFD_MAX_DLEN; ++i) {
        char b[3] = {hex[2 * i], hex[2 * i + 1], 0};
        f.data[i] = (uint8_t)strtoul(b, NULL, 16);
        f.len = (uint8_t)(i + 1);
      }
      tao_can_msg_t m;
      printf("%s\n", tao_e2e_status_str(tao_can_decode(&rx, &f, &m)));
      fflush(stdout);
      continue;
    }
    const char *msg = strtok_r(NULL, " \t\n", &save);
    struct canfd_frame f;
    memset(&f, 0, sizeof(f));
    int rc = TAO_CAN_MSG_EINVAL;
    tao_can_node_t node = TAO_CAN_NODE_FW;
    if (!msg) {
    } else if (strcmp(msg, "sync") == 0) {
      tao_can_sync_t m = {(uint32_t)u(&save), 0};
      m.mode = (uint8_t)u(&save);
      rc = tao_can_encode_sync(&tx, &m, &f);
    } else if (strcmp(msg, "joint_cmd") == 0) {
      tao_can_joint_cmd_t m;
      m.cycle = (uint8_t)u(&save);
      m.mode = (uint8_t)u(&save);
      for (int j = 0; j < TAO_CAN_NJ; ++j) m.q_cmd_rad[j] = d(&save);
      rc = tao_can_encode_joint_cmd(&tx, &m, &f);
    } else if (strcmp(msg, "joint_state") == 0) {
      tao_can_joint_state_t m;
      m.cycle = (uint8_t)u(&save);
      for (int j = 0; j < TAO_CAN_NJ; ++j) m.status[j] = (uint8_t)u(&save);
      for (int j = 0; j < TAO_CAN_NJ; ++j) m.q_rad[j] = d(&save);
      for (int j = 0; j < TAO_CAN_NJ; ++j) m.qd_rad_s[j] = d(&save);
      for (int j = 0; j < TAO_CAN_NJ; ++j) m.tau_Nm[j] = d(&save);
      rc = tao_can_encode_joint_state(&tx, &m, &f);
    } else if (strcmp(msg, "wrench") == 0) {
      tao_can_wrench_t m;
      m.cycle = (uint8_t)u(&save);
      m.status = (uint8_t)u(&save);
      for (int i = 0; i < 3; ++i) m.force_sensor_N[i] = d(&save);
      for (int i = 0; i < 3; ++i) m.torque_sensor_Nm[i] = d(&save);
      rc = tao_can_encode_wrench(&tx, &m, &f);
    } else if (strcmp(msg, "gripper_cmd") == 0) {
      tao_can_gripper_cmd_t m;
      m.cycle = (uint8_t)u(&save);
      m.mode = (uint8_t)u(&save);
      m.opening_m = d(&save);
      rc = tao_can_encode_gripper_cmd(&tx, &m, &f);
    } else if (strcmp(msg, "gripper_state") == 0) {
      tao_can_gripper_state_t m;
      m.cycle = (uint8_t)u(&save);
      m.status = (uint8_t)u(&save);
      m.opening_m = d(&save);
      m.force_N = d(&save);
      rc = tao_can_encode_gripper_state(&tx, &m, &f);
    } else {
      const char *who = strtok_r(NULL, " \t\n", &save);
      if (!who || !node_of(who, &node)) {
        rc = TAO_CAN_MSG_EINVAL;
      } else if (strcmp(msg, "estop") == 0) {
        tao_can_estop_t m;
        m.active = (uint8_t)u(&save);
        m.reason = (uint8_t)u(&save);
        rc = tao_can_encode_estop(&tx, node, &m, &f);
      } else if (strcmp(msg, "fault") == 0) {
        tao_can_fault_t m;
        m.code = (uint16_t)u(&save);
        m.joint = (uint8_t)u(&save);
        m.active = (uint32_t)u(&save);
        rc = tao_can_encode_fault(&tx, node, &m, &f);
      } else if (strcmp(msg, "heartbeat") == 0) {
        tao_can_heartbeat_t m;
        m.state = (uint8_t)u(&save);
        m.uptime_ms = (uint32_t)u(&save);
        rc = tao_can_encode_heartbeat(&tx, node, &m, &f);
      }
    }
    printf("%d %03X %u ", rc, f.can_id, f.len);
    for (unsigned i = 0; i < f.len; ++i) printf("%02X", f.data[i]);
    printf("\n");
    fflush(stdout);
  }
  return 0;
}
