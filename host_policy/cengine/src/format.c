#include "format.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const uint8_t kMagic[8] = {'T', 'A', 'O', 'F', 'P', 'O', 'L', 'W'};

void wf_error(char *err, size_t err_len, const char *fmt, ...) {
  if (!err || err_len == 0) return;
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(err, err_len, fmt, ap);
  va_end(ap);
}

/* Byte-wise little-endian reads: correct on any host and at any alignment. */
uint32_t wf_u32(const uint8_t *p) {
  return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static uint64_t wf_u64(const uint8_t *p) { return (uint64_t)wf_u32(p) | (uint64_t)wf_u32(p + 4) << 32; }
float wf_f32(const uint8_t *p) {
  const uint32_t u = wf_u32(p);
  float f;
  memcpy(&f, &u, sizeof f);
  return f;
}

/* CRC-32/ISO-HDLC (zlib's crc32): reflected polynomial 0xEDB88320, init and final xor 0xFFFFFFFF, eight bytes per
 * step ("slicing by 8"): t[k][x] is the CRC of byte x followed by k zero bytes, so the eight bytes of a step are
 * eight independent lookups instead of a chain of eight. Byte by byte the chain's latency made the CRC half of a
 * load (and of a fuzz run). The tables are built on the stack per call (2k steps, cheap next to any file) so the
 * library holds no global state. */
uint32_t tao_infer_crc32(const uint8_t *buf, size_t len) {
  uint32_t t[8][256];
  for (uint32_t i = 0; i < 256; i++) {
    uint32_t c = i;
    for (int b = 0; b < 8; b++) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    t[0][i] = c;
  }
  for (uint32_t i = 0; i < 256; i++)
    for (int k = 1; k < 8; k++) t[k][i] = (t[k - 1][i] >> 8) ^ t[0][t[k - 1][i] & 0xFFu];
  uint32_t c = 0xFFFFFFFFu;
  size_t i = 0;
  for (; len - i >= 8; i += 8) {
    const uint32_t lo = c ^ wf_u32(buf + i), hi = wf_u32(buf + i + 4);
    c = t[7][lo & 0xFFu] ^ t[6][(lo >> 8) & 0xFFu] ^ t[5][(lo >> 16) & 0xFFu] ^ t[4][lo >> 24] ^
        t[3][hi & 0xFFu] ^ t[2][(hi >> 8) & 0xFFu] ^ t[1][(hi >> 16) & 0xFFu] ^ t[0][hi >> 24];
  }
  for (; i < len; i++) c = t[0][(c ^ buf[i]) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

static int by_name(const void *a, const void *b) {
  return strcmp((*(wf_entry_t *const *)a)->name, (*(wf_entry_t *const *)b)->name);
}

static uint64_t align_up(uint64_t n) { return (n + WF_ALIGN - 1) / WF_ALIGN * WF_ALIGN; }

static tao_infer_status_t parse_entry(const uint8_t *p, uint32_t idx, const wf_file_t *wf, uint64_t data_offset,
                                      uint64_t data_end, uint64_t *prev_end, wf_entry_t *e, char *err,
                                      size_t err_len) {
  size_t n = 0;
  while (n < WF_NAME_BYTES && p[n] != 0) n++;
  if (n == 0 || n == WF_NAME_BYTES) {
    wf_error(err, err_len, "tensor #%u: name is %s", idx, n ? "not NUL-terminated" : "empty");
    return TAO_INFER_E_FORMAT;
  }
  for (size_t i = 0; i < n; i++)
    if (p[i] < 0x21 || p[i] > 0x7E) {
      wf_error(err, err_len, "tensor #%u: name has a non-printable byte 0x%02x", idx, p[i]);
      return TAO_INFER_E_FORMAT;
    }
  for (size_t i = n; i < WF_NAME_BYTES; i++)
    if (p[i] != 0) {
      wf_error(err, err_len, "tensor #%u: name padding is not NUL", idx);
      return TAO_INFER_E_FORMAT;
    }
  memcpy(e->name, p, n + 1);
  const uint32_t dtype = wf_u32(p + 64);
  e->ndim = wf_u32(p + 68);
  if (dtype != WF_DTYPE_F32) {
    wf_error(err, err_len, "tensor '%s': dtype %u, only float32 (1) is supported", e->name, dtype);
    return TAO_INFER_E_FORMAT;
  }
  if (e->ndim < 1 || e->ndim > 4) {
    wf_error(err, err_len, "tensor '%s': ndim %u not in 1..4", e->name, e->ndim);
    return TAO_INFER_E_FORMAT;
  }
  e->count = 1;
  for (uint32_t i = 0; i < 4; i++) {
    e->dims[i] = wf_u32(p + 72 + 4 * i);
    if (i < e->ndim && (e->dims[i] == 0 || e->dims[i] > (1u << 24))) {
      wf_error(err, err_len, "tensor '%s': dim %u is %u", e->name, i, e->dims[i]);
      return TAO_INFER_E_FORMAT;
    }
    if (i >= e->ndim && e->dims[i] != 0) {
      wf_error(err, err_len, "tensor '%s': unused dim %u is %u, must be 0", e->name, i, e->dims[i]);
      return TAO_INFER_E_FORMAT;
    }
    if (i < e->ndim) {
      e->count *= e->dims[i];
      if (e->count > ((uint64_t)1 << 30)) {
        wf_error(err, err_len, "tensor '%s': more than 2^30 elements", e->name);
        return TAO_INFER_E_FORMAT;
      }
    }
  }
  const uint64_t rel = wf_u64(p + 88);
  if (rel % WF_ALIGN != 0 || rel < *prev_end) {
    wf_error(err, err_len, "tensor '%s': offset %llu not 64-aligned or overlaps the previous tensor", e->name,
             (unsigned long long)rel);
    return TAO_INFER_E_FORMAT;
  }
  if (rel > data_end - data_offset || e->count * 4 > data_end - data_offset - rel) {
    wf_error(err, err_len, "tensor '%s': data [%llu, +%llu) runs past the end of the data", e->name,
             (unsigned long long)rel, (unsigned long long)(e->count * 4));
    return TAO_INFER_E_FORMAT;
  }
  *prev_end = rel + e->count * 4;
  e->offset = data_offset + rel;
  e->used = 0;
  (void)wf;
  return TAO_INFER_OK;
}

tao_infer_status_t wf_parse(const uint8_t *buf, size_t len, wf_file_t *wf, char *err, size_t err_len) {
  memset(wf, 0, sizeof *wf);
  if (len < WF_HEADER_BYTES + 4) {
    wf_error(err, err_len, "weight file truncated: %zu bytes, the header alone is %d", len, WF_HEADER_BYTES + 4);
    return TAO_INFER_E_FORMAT;
  }
  if (memcmp(buf, kMagic, sizeof kMagic) != 0) {
    wf_error(err, err_len, "not a TAO-Force weight file (bad magic)");
    return TAO_INFER_E_FORMAT;
  }
  const uint32_t version = wf_u32(buf + 8);
  if (version != WF_VERSION) {
    wf_error(err, err_len, "weight file version %u, this engine reads version %d", version, WF_VERSION);
    return TAO_INFER_E_VERSION;
  }
  const uint64_t file_bytes = wf_u64(buf + 32);
  if (file_bytes != len) {
    wf_error(err, err_len, "weight file truncated or padded: header says %llu bytes, got %zu",
             (unsigned long long)file_bytes, len);
    return TAO_INFER_E_FORMAT;
  }
  const uint32_t crc_file = wf_u32(buf + len - 4), crc = tao_infer_crc32(buf, len - 4);
  if (crc != crc_file) {
    wf_error(err, err_len, "weight file corrupted: CRC-32 0x%08x, stored 0x%08x", crc, crc_file);
    return TAO_INFER_E_CHECKSUM;
  }
  const uint32_t n_config = wf_u32(buf + 12), n_tensors = wf_u32(buf + 16), reserved = wf_u32(buf + 20);
  const uint64_t data_offset = wf_u64(buf + 24);
  if (n_config != WF_N_CONFIG || reserved != 0) {
    wf_error(err, err_len, "configuration block has %u words (version 1 has %d), reserved word %u", n_config,
             WF_N_CONFIG, reserved);
    return TAO_INFER_E_FORMAT;
  }
  if (n_tensors == 0 || n_tensors > WF_MAX_TENSORS) {
    wf_error(err, err_len, "tensor count %u not in 1..%d", n_tensors, WF_MAX_TENSORS);
    return TAO_INFER_E_FORMAT;
  }
  const uint64_t table = WF_HEADER_BYTES + 4u * WF_N_CONFIG;
  const uint64_t table_end = table + (uint64_t)WF_ENTRY_BYTES * n_tensors;
  if (data_offset != align_up(table_end) || data_offset > len - 4) {
    wf_error(err, err_len, "data offset %llu, expected %llu within %zu bytes", (unsigned long long)data_offset,
             (unsigned long long)align_up(table_end), len);
    return TAO_INFER_E_FORMAT;
  }
  uint32_t words[WF_N_CONFIG];
  for (int i = 0; i < WF_N_CONFIG; i++) words[i] = wf_u32(buf + WF_HEADER_BYTES + 4 * i);
  _Static_assert(sizeof(tao_infer_config_t) == sizeof words, "config struct is the file's block");
  memcpy(&wf->cfg, words, sizeof words);

  wf->entries = calloc(n_tensors, sizeof *wf->entries);
  wf->by_name = calloc(n_tensors, sizeof *wf->by_name);
  if (!wf->entries || !wf->by_name) {
    wf_release(wf);
    wf_error(err, err_len, "out of memory for %u tensor entries", n_tensors);
    return TAO_INFER_E_NOMEM;
  }
  wf->buf = buf;
  wf->len = len;
  wf->n_tensors = n_tensors;
  uint64_t prev_end = 0;
  for (uint32_t i = 0; i < n_tensors; i++) {
    const tao_infer_status_t st = parse_entry(buf + table + (uint64_t)WF_ENTRY_BYTES * i, i, wf, data_offset,
                                              len - 4, &prev_end, &wf->entries[i], err, err_len);
    if (st != TAO_INFER_OK) {
      wf_release(wf);
      return st;
    }
    wf->by_name[i] = &wf->entries[i];
  }
  qsort(wf->by_name, n_tensors, sizeof *wf->by_name, by_name);
  return TAO_INFER_OK;
}

void wf_release(wf_file_t *wf) {
  free(wf->entries);
  free(wf->by_name);
  wf->entries = NULL;
  wf->by_name = NULL;
  wf->n_tensors = 0;
}

/* Binary search: the engine binds every tensor by name, so lookups are N log N, not N^2 string compares. */
wf_entry_t *wf_find(const wf_file_t *wf, const char *name, int *copies) {
  size_t lo = 0, hi = wf->n_tensors; /* the first entry not below name is in [lo, hi] */
  while (lo < hi) {
    const size_t mid = lo + (hi - lo) / 2;
    if (strcmp(wf->by_name[mid]->name, name) < 0)
      lo = mid + 1;
    else
      hi = mid;
  }
  const int found = lo < wf->n_tensors && strcmp(wf->by_name[lo]->name, name) == 0;
  if (copies) *copies = !found ? 0 : (lo + 1 < wf->n_tensors && strcmp(wf->by_name[lo + 1]->name, name) == 0) ? 2 : 1;
  return found ? wf->by_name[lo] : NULL;
}
