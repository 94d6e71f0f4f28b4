/* The field table of tao_core_output_t for divergence reports (see tao/io_replay_fields.h). A test checks the
 * table still covers the whole struct (except padding), so a field added to the core cannot go unnamed. */
#include "tao/io_replay_fields.h"

#include <inttypes.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "tao/core.h"

typedef enum { F64, I32, U32, I64 } ftype_t;
typedef struct {
  const char *name;
  size_t off;
  ftype_t type;
  size_t count;
} field_t;

#define FLD(f, t, n) {#f, offsetof(tao_core_output_t, f), t, n}
static const field_t kFields[] = {
    FLD(cycle, I64, 1), FLD(t_us, I64, 1), FLD(q_cmd, F64, TAO_CORE_NJ), FLD(qd_cmd, F64, TAO_CORE_NJ),
    FLD(mode, I32, 1), FLD(faults, U32, 1), FLD(faults_latched, U32, 1), FLD(limits, U32, 1),
    FLD(wrench_ext, F64, 6), FLD(gate, I32, 1), FLD(blending, I32, 1), FLD(blend_s, F64, 1),
    FLD(fault_count, U32, TAO_FAULT_COUNT_CORE), FLD(tel.q_pos, F64, TAO_CORE_NJ), FLD(tel.qd_pos, F64, TAO_CORE_NJ),
    FLD(tel.wrench_d, F64, 6), FLD(tel.adm_e, F64, 6), FLD(tel.adm_e_dot, F64, 6), FLD(tel.x_cmd, F64, 6),
    FLD(tel.ik_sigma_min, F64, 1), FLD(tel.ik_lambda, F64, 1), FLD(tel.p_contact, F64, 1),
    FLD(tel.chunk_age_s, F64, 1), FLD(tel.chunk_seq, I64, 1), FLD(tel.frames_skipped, I32, 1),
    FLD(tel.chunk_result, I32, 1), FLD(tel.adm_saturated, U32, 1), FLD(tel.rezero_count, U32, 1),
    FLD(tel.rezero_active, I32, 1), FLD(tel.T_tool.R, F64, 9), FLD(tel.T_tool.p, F64, 3),
    FLD(tel.gains_result, I32, 1), FLD(tel.gains_seq, I64, 1), FLD(tel.gains_ramp_s, F64, 1),
    FLD(fault_count_ext, U32, TAO_FAULT_COUNT_EXT), FLD(robot, U32, 1), FLD(robot_stopped, I32, 1),
    FLD(gripper_cmd, F64, 1), FLD(gripper_ref, F64, 1), FLD(gripper_mode, I32, 1), FLD(gripper_limited, I32, 1),
};
#undef FLD

static size_t type_size(ftype_t t) { return t == F64 || t == I64 ? 8 : 4; }

static void print_value(const unsigned char *p, ftype_t t, char *buf, size_t n) {
  switch (t) {
    case F64: { double v; memcpy(&v, p, 8); uint64_t u; memcpy(&u, p, 8);
      snprintf(buf, n, "%.17g (0x%016" PRIx64 ")", v, u); break; }
    case I64: { int64_t v; memcpy(&v, p, 8); snprintf(buf, n, "%" PRId64, v); break; }
    case I32: { int32_t v; memcpy(&v, p, 4); snprintf(buf, n, "%" PRId32, v); break; }
    default: { uint32_t v; memcpy(&v, p, 4); snprintf(buf, n, "0x%" PRIx32, v); break; }
  }
}

void io_replay_describe_diff(const unsigned char *a, const unsigned char *b, size_t n, char *field, size_t fn,
                             char *va, char *vb, size_t vn) {
  size_t i = 0;
  while (i < n && a[i] == b[i]) ++i;
  for (size_t f = 0; f < sizeof kFields / sizeof kFields[0]; ++f) {
    const field_t *d = &kFields[f];
    size_t sz = type_size(d->type);
    if (i >= d->off && i < d->off + sz * d->count) {
      size_t e = (i - d->off) / sz;
      if (d->count > 1) snprintf(field, fn, "%s[%zu]", d->name, e);
      else snprintf(field, fn, "%s", d->name);
      print_value(a + d->off + e * sz, d->type, va, vn);
      print_value(b + d->off + e * sz, d->type, vb, vn);
      return;
    }
  }
  snprintf(field, fn, "+%zu (padding or a field the table lacks)", i);
  snprintf(va, vn, "0x%02x", i < n ? a[i] : 0);
  snprintf(vb, vn, "0x%02x", i < n ? b[i] : 0);
}

size_t io_replay_uncovered_bytes(void) {
  unsigned char cover[sizeof(tao_core_output_t)];
  memset(cover, 0, sizeof cover);
  for (size_t f = 0; f < sizeof kFields / sizeof kFields[0]; ++f)
    memset(cover + kFields[f].off, 1, type_size(kFields[f].type) * kFields[f].count);
  size_t n = 0;
  for (size_t i = 0; i < sizeof cover; ++i) n += cover[i] == 0;
  return n;
}
