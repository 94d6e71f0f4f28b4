/* libFuzzer target: CAN decode + E2E over a sequence of frames. Each frame of the input is
 *   [ctl] [can_id, 4 bytes LE] [flags] [len] [len bytes]   (len taken mod 65, cut at the end of the input)
 * ctl bit 0 stamps a valid E2E CRC over the frame first, so mutations reach the counter logic and the signal
 * decoders behind the checksum (a random CRC-16 matches once in 65536). The receiver state carries across the
 * frames of one input: counter sequences (repeats, jumps, resyncs) are explored too. Checks: can_check.h. */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "can_check.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  tao_e2e_rx_t rx;
  tao_e2e_rx_init(&rx);
  uint64_t n_frames = 0;
  size_t pos = 0;
  while (pos + 7 <= size) {
    const uint8_t ctl = data[pos];
    struct canfd_frame f;
    memset(&f, 0, sizeof(f));
    f.can_id = (canid_t)data[pos + 1] | ((canid_t)data[pos + 2] << 8) | ((canid_t)data[pos + 3] << 16) |
               ((canid_t)data[pos + 4] << 24);
    f.flags = data[pos + 5];
    f.len = (uint8_t)(data[pos + 6] % 65u);
    pos += 7;
    const size_t n = (size - pos < f.len) ? size - pos : f.len;
    memcpy(f.data, data + pos, n);
    pos += n;
    if ((ctl & 1u) && f.len >= 3) {
      const uint16_t crc = tao_e2e_crc(f.can_id & CAN_SFF_MASK, f.data, f.len);
      f.data[0] = (uint8_t)(crc & 0xFFu);
      f.data[1] = (uint8_t)(crc >> 8);
    }
    can_decode_checked(&rx, &f, &n_frames);
  }
  return 0;
}
