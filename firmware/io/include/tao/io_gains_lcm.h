/* tao/io_gains_lcm.h — a decoded LCM tao_gains_t as the fixed-size io_gains_t (the live receive path and replay
 * both read gain changes through it). */
#ifndef TAO_IO_GAINS_LCM_H
#define TAO_IO_GAINS_LCM_H

#include <stdio.h>
#include <string.h>

#include "tao/io_lcm.h"
#include "tao_gains_t.h"

static inline void io_gains_fill(const tao_gains_t *m, io_gains_t *out) {
  memset(out, 0, sizeof *out);
  out->utime = m->utime;
  out->seq = m->seq;
  out->arm = m->arm;
  memcpy(out->M, m->M, sizeof out->M);
  memcpy(out->D, m->D, sizeof out->D);
  memcpy(out->K, m->K, sizeof out->K);
  out->eta = m->eta;
  out->blend_time = m->blend_time;
  out->ramp_s = m->ramp_s;
  snprintf(out->source, sizeof out->source, "%s", m->source ? m->source : "");
}

#endif /* TAO_IO_GAINS_LCM_H */
