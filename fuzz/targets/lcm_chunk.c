/* libFuzzer target: the firmware's LCM chunk door, the bytes of a TAO_CHUNK_<ARM> message as the LCM thread gets
 * them: the raw pre-check (io_chunk_precheck, firmware/io/include/tao/io_lcm.h) and, where it passes, lcm-gen's
 * decoder (tao_chunk_t_decode). The pre-check promises what the decoder relies on: a message it passes and the
 * decoder accepts has 1..MAX_FRAMES frames of 7 joints, and the decoder used every byte of it (nothing trails).
 * Then the rest of the door: io_chunk_from_lcm into the ring slot and io_chunk_check (one check of the form with
 * one set of bounds, tao_core_chunk_check, plus the envelope's arm/time rules) on both arms' channels. */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

#include "tao/io_chunk.h"
#include "tao/io_chunk_lcm.h"
#include "tao/io_lcm.h"
#include "tao_chunk_t.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (io_chunk_precheck(data, size) != IO_CHUNK_OK) return 0;
  tao_chunk_t msg;
  const int used = tao_chunk_t_decode(data, 0, (int)size, &msg);
  if (used < 0) return 0;
  if (used != (int)size || msg.num_frames < 1 || msg.num_frames > TAO_CHUNK_T_MAX_FRAMES || msg.num_joints != 7) abort();
  static io_chunk_t slot; /* static: the fuzzer's one thread; a slot is ~30 kB */
  io_chunk_from_lcm(&msg, &slot);
  for (int arm = 0; arm < IO_NARMS; ++arm) {
    io_chunk_history_t h;
    io_chunk_history_init(&h);
    const io_chunk_reason_t r = io_chunk_check(&slot, arm, &h);
    if (r == IO_CHUNK_OK && (h.last_seq != slot.chunk.seq)) abort(); /* accepted: the history advanced */
    if (r != IO_CHUNK_OK && h.last_seq != -1) abort();               /* refused: the history untouched */
  }
  tao_chunk_t_decode_cleanup(&msg);
  return 0;
}
