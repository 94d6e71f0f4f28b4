/* tao/io_chunk.h — a received chunk on its way to the core: the core's chunk in the I/O's envelope.
 *
 * The io thread decodes the LCM tao_chunk_t (lcmtypes/tao_chunk_t.lcm) straight into an io_chunk_t slot of the
 * per-arm SPSC ring (io_chunk_from_lcm, tao/io_chunk_lcm.h), checks it here and commits the slot; the 1 kHz
 * loop hands the core a pointer to the slot's `chunk`. There is one chunk struct (tao_core_chunk_t) and one
 * check of its form with one set of bounds (tao_core_chunk_check, tao/refproc.h); what the envelope adds
 * (arm and channel, time order of arrivals) is checked here. io_chunk_check() returns why a chunk is refused
 * and the caller counts it; nothing refused reaches the core. No LCM in this header: the checker fuzzes alone. */
#ifndef TAO_IO_CHUNK_H
#define TAO_IO_CHUNK_H

#include <stdint.h>

#include "tao/refproc.h"

#ifdef __cplusplus
extern "C" {
#endif

#define IO_NARMS 2

typedef enum {
  IO_CHUNK_OK = 0,
  IO_CHUNK_REJ_DECODE,    /* not a tao_chunk_t: wrong size, truncated, wrong fingerprint */
  IO_CHUNK_REJ_SIZE,      /* num_frames outside 1..TAO_CHUNK_MAX_FRAMES or num_joints != 7 */
  IO_CHUNK_REJ_NONFINITE, /* NaN or Inf in targets, wrench or p_contact */
  IO_CHUNK_REJ_RANGE,     /* p_contact outside [0,1], frame period outside [1 ms, 1 s], unknown arm, wrong channel,
                           * negative obs_cycle */
  IO_CHUNK_REJ_TIME,      /* seq not increasing, utime or obs_utime going backwards */
  IO_CHUNK_REJ_OVERFLOW,  /* the ring to the 1 kHz loop was full */
  IO_CHUNK_REJ_REPEAT,    /* the chunk accepted last once more (same seq, utime and obs_utime): a lockstep policy
                           * answers a re-sent request again; harmless, not time going backwards */
  IO_CHUNK_NREASONS
} io_chunk_reason_t;

const char *io_chunk_reason_name(io_chunk_reason_t r);

/* Fixed size, no pointers: a ring slot, and the record's copy of what the core consumed. */
typedef struct {
  int64_t utime;          /* policy publish time [us] */
  int64_t rx_utime;       /* when the io thread got it [us] (monotonic; lockstep: the cycle that took it in) */
  int32_t arm;            /* tao.chunk_t.ARM_* */
  char model_id[32];      /* truncated, NUL-terminated */
  tao_core_chunk_t chunk; /* seq, t_obs_us (= tao.chunk_t.obs_utime), obs_cycle, frames, p_contact */
} io_chunk_t;

/* What the checker remembers per arm to reject time going backwards. */
typedef struct {
  int64_t last_seq;       /* -1: nothing accepted yet */
  int64_t last_utime;     /* [us] */
  int64_t last_obs_utime; /* [us] */
} io_chunk_history_t;

void io_chunk_history_init(io_chunk_history_t *h);

/* Check `c` (filled by io_chunk_from_lcm, which keeps the received counts) arriving on the channel of
 * `expected_arm`. IO_CHUNK_OK advances the history; a reject leaves it untouched. */
io_chunk_reason_t io_chunk_check(const io_chunk_t *c, int expected_arm, io_chunk_history_t *h);

#ifdef __cplusplus
}
#endif
#endif /* TAO_IO_CHUNK_H */
