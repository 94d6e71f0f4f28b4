/* libFuzzer target: the firmware's operator door, the bytes of a TAO_OPERATOR_<ARM> message as the LCM thread gets
 * them (io_operator_parse, firmware/io/include/tao/io_operator.h: exact-size pre-check, lcm-gen's decoder, checks).
 * What it promises: an accepted command has only REZERO / CLEAR_FAULT bits, a NUL-terminated `who`, and moved the
 * history to its seq; a refused one left the history untouched. On both arms' channels. */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "tao/core.h"
#include "tao/io_operator.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  for (int arm = 0; arm < 2; ++arm) {
    int64_t last = INT64_MIN;
    io_operator_cmd_t cmd;
    memset(&cmd, 0x55, sizeof cmd);
    const io_operator_reason_t r = io_operator_parse(data, size, arm, &last, &cmd);
    if (r == IO_OP_OK) {
      if (!cmd.command || (cmd.command & ~(uint32_t)(TAO_CMD_REZERO | TAO_CMD_CLEAR_FAULT))) abort();
      if (last != cmd.seq || memchr(cmd.who, 0, sizeof cmd.who) == NULL) abort();
      /* the same message again is a repeat */
      if (io_operator_parse(data, size, arm, &last, &cmd) != IO_OP_REJ_SEQ) abort();
    } else if (last != INT64_MIN) {
      abort();
    }
  }
  return 0;
}
