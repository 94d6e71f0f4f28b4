/* E2E protection: CRC-16/CCITT-FALSE with the CAN ID as data ID, rolling counter classification.
 * The rules are in tao/can_e2e.h; this file only implements them. */
#include "tao/can_e2e.h"

#include <string.h>

#include "tao_can_crc_table.h" /* generated: gen_crc_table.py */

/* CRC-16/CCITT-FALSE by slicing-by-16 (tables generated at build time: gen_crc_table.py). The covered message
 * is [id lo, id hi, data[2..len)]: as long as the frame, the data ID in the CRC field's place, so a 48-byte
 * JOINT_STATE is exactly 3 steps. One step folds n message bytes (n = 16, 8 or 4): the register is XORed into
 * the step's first two bytes (`head`, big-endian), then the new register is the XOR of T[n-1-i][byte i].
 * Checked against the catalogue value and a bit-by-bit reference in test_e2e.cpp. */
static inline uint32_t crc_step(uint32_t crc, uint32_t head, const uint8_t *rest, unsigned n) {
  uint32_t a = 0, b = 0; /* the payload's share first (it does not wait for the register), in two chains */
#pragma GCC unroll 8
  for (unsigned i = 2; i < n; i += 2) {
    a ^= tao_e2e_crc_table[n - 1u - i][rest[i - 2u]];
    b ^= tao_e2e_crc_table[n - 2u - i][rest[i - 1u]];
  }
  const uint32_t r = crc ^ head;
  return (a ^ b) ^ tao_e2e_crc_table[n - 1u][r >> 8] ^ tao_e2e_crc_table[n - 2u][r & 0xFFu];
}

uint16_t tao_e2e_crc(uint32_t can_id, const uint8_t *data, unsigned len) {
  const uint8_t id[2] = {(uint8_t)(can_id & 0xFFu), (uint8_t)((can_id >> 8) & 0xFFu)};
  const unsigned n = len < 2u ? 2u : len; /* message length: the ID always, payload from byte 2 */
  uint32_t crc = TAO_E2E_CRC_INIT;
  unsigned i = 0;
#define HEAD(i) ((i) == 0u ? ((uint32_t)id[0] << 8 | id[1]) : ((uint32_t)data[(i)] << 8 | data[(i) + 1u]))
  for (; i + 16u <= n; i += 16u) crc = crc_step(crc, HEAD(i), data + i + 2u, 16u);
  if (i + 8u <= n) {
    crc = crc_step(crc, HEAD(i), data + i + 2u, 8u);
    i += 8u;
  }
  if (i + 4u <= n) {
    crc = crc_step(crc, HEAD(i), data + i + 2u, 4u);
    i += 4u;
  }
#undef HEAD
  for (; i < n; ++i) crc = ((crc << 8) & 0xFFFFu) ^ tao_e2e_crc_table[0][(crc >> 8) ^ (i < 2u ? id[i] : data[i])];
  return (uint16_t)crc;
}

void tao_e2e_rx_init(tao_e2e_rx_t *rx) { memset(rx, 0, sizeof(*rx)); }
void tao_e2e_tx_init(tao_e2e_tx_t *tx) { memset(tx, 0, sizeof(*tx)); }

static int frame_index(const struct canfd_frame *f) {
  if (f->can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) return -1;
  return tao_can_msg_index(f->can_id & CAN_SFF_MASK);
}

int tao_e2e_protect(tao_e2e_tx_t *tx, struct canfd_frame *frame) {
  const int idx = frame_index(frame);
  if (idx < 0 || frame->len != tao_can_msgs[idx].length) return -1;
  frame->data[2] = tx->next[idx];
  tx->next[idx] = (uint8_t)(tx->next[idx] + 1u);
  const uint16_t crc = tao_e2e_crc(frame->can_id & CAN_SFF_MASK, frame->data, frame->len);
  frame->data[0] = (uint8_t)(crc & 0xFFu); /* little endian, as E2E_CRC in the DBC */
  frame->data[1] = (uint8_t)(crc >> 8);
  return 0;
}

static tao_e2e_status_t classify(tao_e2e_chan_t *ch, tao_e2e_counts_t *c, uint8_t counter) {
  if (!ch->have_last) {
    ch->have_last = 1;
    ch->last = counter;
    ch->ooo_streak = 0;
    return TAO_E2E_OK;
  }
  const unsigned delta = (uint8_t)(counter - ch->last);
  if (delta == 1u || (delta >= 2u && delta <= TAO_E2E_MAX_DELTA)) {
    ch->last = counter;
    ch->ooo_streak = 0;
    if (delta == 1u) return TAO_E2E_OK;
    c->lost += delta - 1u;
    return TAO_E2E_SKIPPED;
  }
  if (delta == 0u) return TAO_E2E_REPEATED;
  /* Older than the last accepted frame; a restarted sender shows up as a run of these. */
  ch->ooo_streak = (ch->ooo_streak > 0 && counter == (uint8_t)(ch->ooo_last + 1u)) ? (uint8_t)(ch->ooo_streak + 1u) : 1u;
  ch->ooo_last = counter;
  if (ch->ooo_streak >= TAO_E2E_RESYNC) {
    ch->last = counter;
    ch->ooo_streak = 0;
    c->resyncs++;
    return TAO_E2E_OK;
  }
  return TAO_E2E_OUT_OF_ORDER;
}

static void count(tao_e2e_rx_t *rx, int idx, tao_e2e_status_t s) {
  rx->total.count[s]++;
  if (idx >= 0) rx->per_msg[idx].count[s]++;
}

tao_e2e_status_t tao_e2e_check(tao_e2e_rx_t *rx, const struct canfd_frame *frame, int *msg_index) {
  const int idx = frame_index(frame);
  if (msg_index) *msg_index = idx;
  tao_e2e_status_t s;
  if (idx < 0) {
    s = TAO_E2E_UNKNOWN_ID;
  } else if (frame->len != tao_can_msgs[idx].length || !(frame->flags & CANFD_FDF)) {
    /* every message of the DBC is CAN FD: a classical frame under its ID is malformed */
    s = TAO_E2E_WRONG_LENGTH;
  } else {
    const uint16_t crc = (uint16_t)(frame->data[0] | (uint16_t)(frame->data[1] << 8));
    if (crc != tao_e2e_crc(frame->can_id & CAN_SFF_MASK, frame->data, frame->len)) {
      s = TAO_E2E_CORRUPTED;
    } else {
      const uint64_t lost_before = rx->per_msg[idx].lost, resync_before = rx->per_msg[idx].resyncs;
      s = classify(&rx->chan[idx], &rx->per_msg[idx], frame->data[2]);
      rx->total.lost += rx->per_msg[idx].lost - lost_before;
      rx->total.resyncs += rx->per_msg[idx].resyncs - resync_before;
    }
  }
  count(rx, idx, s);
  return s;
}

void tao_e2e_reclassify(tao_e2e_rx_t *rx, int msg_index, tao_e2e_status_t from, tao_e2e_status_t to) {
  if (rx->total.count[from] > 0) rx->total.count[from]--;
  rx->total.count[to]++;
  if (msg_index >= 0 && msg_index < TAO_CAN_NMSG) {
    if (rx->per_msg[msg_index].count[from] > 0) rx->per_msg[msg_index].count[from]--;
    rx->per_msg[msg_index].count[to]++;
  }
}

const char *tao_e2e_status_str(tao_e2e_status_t s) {
  static const char *const names[TAO_E2E_NSTATUS] = {"ok", "skipped", "repeated", "out_of_order",
                                                     "corrupted", "wrong_length", "unknown_id", "out_of_range"};
  return ((unsigned)s < TAO_E2E_NSTATUS) ? names[s] : "invalid";
}
