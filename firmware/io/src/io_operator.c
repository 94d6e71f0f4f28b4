/* An operator's command: pre-check, decode, checks (see tao/io_operator.h). */
#include "tao/io_operator.h"

#include <string.h>

#include "tao/core.h"
#include "tao_operator_t.h"

/* Encoded tao_operator_t: fingerprint(8) utime seq (2x8) arm(1) command(4), then who: length(4, incl. NUL) + bytes. */
enum { kOffWho = 8 + 16 + 1 + 4, kWhoMax = 64 };

static int64_t be_i32(const unsigned char *p) {
  return (int32_t)(((uint32_t)p[0] << 24) | ((uint32_t)p[1] << 16) | ((uint32_t)p[2] << 8) | (uint32_t)p[3]);
}

io_operator_reason_t io_operator_parse(const void *buf, size_t len, int expected_arm, int64_t *last_seq,
                                       io_operator_cmd_t *cmd) {
  const unsigned char *p = (const unsigned char *)buf;
  if (!p || len < (size_t)kOffWho + 4 + 2) return IO_OP_REJ_DECODE;
  const int64_t slen = be_i32(p + kOffWho);
  if (slen < 2 || slen > kWhoMax || len != (size_t)kOffWho + 4 + (size_t)slen || p[len - 1] != 0)
    return IO_OP_REJ_DECODE;
  tao_operator_t m;
  if (tao_operator_t_decode(buf, 0, (int)len, &m) < 0) return IO_OP_REJ_DECODE;
  io_operator_reason_t r = IO_OP_OK;
  const uint32_t allowed = TAO_CMD_REZERO | TAO_CMD_CLEAR_FAULT;
  if (m.arm != expected_arm)
    r = IO_OP_REJ_ARM;
  else if (m.command <= 0 || ((uint32_t)m.command & ~allowed))
    r = IO_OP_REJ_BITS;
  else if (m.seq <= *last_seq)
    r = IO_OP_REJ_SEQ;
  if (r == IO_OP_OK) {
    *last_seq = m.seq;
    cmd->seq = m.seq;
    cmd->command = (uint32_t)m.command;
    size_t n = 0;
    while (n + 1 < sizeof cmd->who && m.who[n]) ++n; /* the pre-check bounded it; copy at most 63 */
    memcpy(cmd->who, m.who, n);
    cmd->who[n] = '\0';
  }
  tao_operator_t_decode_cleanup(&m);
  return r;
}

const char *io_operator_reason_name(io_operator_reason_t r) {
  switch (r) {
    case IO_OP_OK: return "ok";
    case IO_OP_REJ_DECODE: return "decode";
    case IO_OP_REJ_ARM: return "arm";
    case IO_OP_REJ_BITS: return "bits";
    case IO_OP_REJ_SEQ: return "seq";
    default: return "unknown";
  }
}
