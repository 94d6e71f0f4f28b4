/* libFuzzer target: the firmware's online-gains door, the bytes of a TAO_GAINS_<ARM> message as the LCM thread gets
 * them: the raw pre-check (io_gains_precheck, firmware/io/include/tao/io_lcm.h) and, where it passes, lcm-gen's
 * decoder (tao_gains_t_decode) and the copy into the ring's fixed-size slot (io_gains_fill). What it promises: a message the pre-check passes and the decoder accepts was used
 * to its last byte (the string's length prefix cannot run past the message), and the slot's `source` is
 * NUL-terminated within its 48 bytes. The values themselves are the core's to judge (tao_core_gains_check: its
 * tests). */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "tao/io_gains_lcm.h"
#include "tao/io_lcm.h"
#include "tao_gains_t.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (io_gains_precheck(data, size) != 0) return 0;
  tao_gains_t msg;
  const int used = tao_gains_t_decode(data, 0, (int)size, &msg);
  if (used < 0) return 0;
  if (used != (int)size || !msg.source) abort();
  io_gains_t slot;
  io_gains_fill(&msg, &slot);
  tao_gains_t_decode_cleanup(&msg);
  if (memchr(slot.source, 0, sizeof slot.source) == NULL) abort();
  if (slot.seq != msg.seq) abort();
  return 0;
}
