/* Validation of a received chunk (see tao/io_chunk.h). Pure: no I/O, no allocation. */
#include "tao/io_chunk.h"

#include <stddef.h>

const char *io_chunk_reason_name(io_chunk_reason_t r) {
  switch (r) {
    case IO_CHUNK_OK: return "ok";
    case IO_CHUNK_REJ_DECODE: return "decode";
    case IO_CHUNK_REJ_SIZE: return "size";
    case IO_CHUNK_REJ_NONFINITE: return "nonfinite";
    case IO_CHUNK_REJ_RANGE: return "range";
    case IO_CHUNK_REJ_TIME: return "time";
    case IO_CHUNK_REJ_OVERFLOW: return "overflow";
    case IO_CHUNK_REJ_REPEAT: return "repeat";
    default: return "unknown";
  }
}

void io_chunk_history_init(io_chunk_history_t *h) {
  h->last_seq = -1;
  h->last_utime = INT64_MIN;
  h->last_obs_utime = INT64_MIN;
}

io_chunk_reason_t io_chunk_check(const io_chunk_t *c, int expected_arm, io_chunk_history_t *h) {
  if (!c || !h) return IO_CHUNK_REJ_DECODE;
  switch (tao_core_chunk_check(&c->chunk)) { /* the chunk's form: the core's own bounds */
    case TAO_CORE_CHUNK_OK: break;
    case TAO_CORE_CHUNK_BAD_SIZE: return IO_CHUNK_REJ_SIZE;
    case TAO_CORE_CHUNK_BAD_NONFINITE: return IO_CHUNK_REJ_NONFINITE;
    default: return IO_CHUNK_REJ_RANGE;
  }
  if (c->arm != expected_arm || c->arm < 0 || c->arm >= IO_NARMS) return IO_CHUNK_REJ_RANGE;
  if (c->chunk.obs_cycle < 0) return IO_CHUNK_REJ_RANGE;
  const int64_t seq = c->chunk.seq, obs_utime = c->chunk.t_obs_us;
  if (seq == h->last_seq && c->utime == h->last_utime && obs_utime == h->last_obs_utime) return IO_CHUNK_REJ_REPEAT;
  if (seq <= h->last_seq || c->utime < h->last_utime || obs_utime < h->last_obs_utime) return IO_CHUNK_REJ_TIME;
  h->last_seq = seq;
  h->last_utime = c->utime;
  h->last_obs_utime = obs_utime;
  return IO_CHUNK_OK;
}
