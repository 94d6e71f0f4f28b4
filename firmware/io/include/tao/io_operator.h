/* tao/io_operator.h — an operator's command from LCM (tao.operator_t, channel TAO_OPERATOR_<ARM>): the exact-size
 * pre-check before lcm-gen's decoder (which trusts the string length it reads), the decode and the checks. Pure:
 * no I/O; the io thread (io_lcm.c) calls it, the fuzz target fuzz/targets/lcm_operator.c too. */
#ifndef TAO_IO_OPERATOR_H
#define TAO_IO_OPERATOR_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
  IO_OP_OK = 0,
  IO_OP_REJ_DECODE, /* not an encoded tao.operator_t of exactly this size (fingerprint, string length, NUL) */
  IO_OP_REJ_ARM,    /* arm is not the channel's */
  IO_OP_REJ_BITS,   /* no command, or a bit other than REZERO / CLEAR_FAULT */
  IO_OP_REJ_SEQ,    /* seq not above the last accepted one */
} io_operator_reason_t;

typedef struct {
  int64_t seq;
  uint32_t command; /* TAO_CMD_REZERO | TAO_CMD_CLEAR_FAULT bits */
  char who[64];
} io_operator_cmd_t;

/* Check and decode one received message for arm `expected_arm`; *last_seq is the last accepted seq (INT64_MIN
 * before the first) and moves on acceptance. IO_OP_OK fills *cmd. */
io_operator_reason_t io_operator_parse(const void *buf, size_t len, int expected_arm, int64_t *last_seq,
                                       io_operator_cmd_t *cmd);
const char *io_operator_reason_name(io_operator_reason_t r);

#ifdef __cplusplus
}
#endif
#endif /* TAO_IO_OPERATOR_H */
