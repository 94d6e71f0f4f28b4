/* tao/io_replay.h — reading a firmware record log (LCM event log) back as plain records, and replaying it
 * through the core: every recorded output compared bit for bit, the first divergence reported. */
#ifndef TAO_IO_REPLAY_H
#define TAO_IO_REPLAY_H

#include <stddef.h>
#include <stdint.h>

#include "tao/io_lcm.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  char firmware_version[64];
  char config_path[256];
  char *config_text;   /* malloc'd, NUL-terminated; freed by io_replay_close */
  int narms;
  int arms[IO_NARMS];
  int32_t period_us, input_size, output_size;
  int8_t rt_mode;
} io_rec_meta_t;

typedef enum {
  IO_REC_NONE = 0, IO_REC_INPUT, IO_REC_CHUNK, IO_REC_OUTPUT, IO_REC_GAINS, IO_REC_END, IO_REC_ERROR
} io_rec_kind_t;

typedef struct io_replay_reader io_replay_reader_t;

/* Open a log; reads the meta record (must be the first TAO_REC_META event). NULL + err on failure. */
io_replay_reader_t *io_replay_open(const char *path, io_rec_meta_t *meta, char *err, size_t errlen);
/* Next record entry (other channels are skipped). *utime = the message's utime (core time [us]). */
io_rec_kind_t io_replay_next(io_replay_reader_t *r, int64_t *utime, io_rec_input_t *in, io_rec_chunk_t *chunk,
                             io_rec_gains_t *gains, io_rec_output_t *out);
void io_replay_close(io_replay_reader_t *r, io_rec_meta_t *meta);

#ifdef __cplusplus
}
#endif
#endif
