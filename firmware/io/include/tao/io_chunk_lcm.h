/* tao/io_chunk_lcm.h — the one mapping between the LCM tao_chunk_t and the firmware's io_chunk_t, both ways:
 * the receive path and replay decode through io_chunk_from_lcm(), the record encodes through io_chunk_to_lcm().
 * (tao/io_chunk.h itself stays free of LCM so the checker fuzzes alone.) */
#ifndef TAO_IO_CHUNK_LCM_H
#define TAO_IO_CHUNK_LCM_H

#include "tao/io_chunk.h"
#include "tao_chunk_t.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Copy a decoded message into `out` (rx_utime 0). The counts are kept as received, for io_chunk_check() to
 * judge; only the frames and joints that fit are copied (at most TAO_CHUNK_MAX_FRAMES x TAO_KIN_NJ), model_id
 * truncated. No checks. */
void io_chunk_from_lcm(const tao_chunk_t *m, io_chunk_t *out);

/* The message of a checked chunk, for encoding: its row pointers go into rows_q/rows_w (TAO_CHUNK_MAX_FRAMES
 * each) and point into `c`, which must outlive the message. */
tao_chunk_t io_chunk_to_lcm(const io_chunk_t *c, double *rows_q[], double *rows_w[]);

#ifdef __cplusplus
}
#endif
#endif /* TAO_IO_CHUNK_LCM_H */
