/* Parsing and validation of the version-1 weight file (layout: host_policy/weights.py). Only the loader uses it. */
#ifndef TAO_INFER_FORMAT_H
#define TAO_INFER_FORMAT_H

#include "tao/infer.h"

enum {
  WF_VERSION = 1,
  WF_N_CONFIG = 27,
  WF_HEADER_BYTES = 40,
  WF_ENTRY_BYTES = 96,
  WF_NAME_BYTES = 64,
  WF_ALIGN = 64,
  WF_DTYPE_F32 = 1,
  WF_MAX_TENSORS = 4096,
};

typedef struct {
  char name[WF_NAME_BYTES];
  uint32_t ndim;
  uint32_t dims[4];
  uint64_t offset; /* absolute, in the file */
  uint64_t count;  /* elements */
  int used;        /* bound by the engine (each exactly once) */
} wf_entry_t;

typedef struct {
  const uint8_t *buf;
  size_t len;
  tao_infer_config_t cfg;
  uint32_t n_tensors;
  wf_entry_t *entries;   /* in file order; malloc'd by wf_parse, released by wf_release */
  wf_entry_t **by_name;  /* the same entries sorted by name (strcmp), for wf_find */
} wf_file_t;

/* Header, checksum and tensor table; the configuration is read but not range-checked (engine.c does that). */
tao_infer_status_t wf_parse(const uint8_t *buf, size_t len, wf_file_t *wf, char *err, size_t err_len);
void wf_release(wf_file_t *wf);
/* The entry named `name` (NULL if none); *copies (if not NULL) = how many entries have that name, capped at 2. */
wf_entry_t *wf_find(const wf_file_t *wf, const char *name, int *copies);
uint32_t wf_u32(const uint8_t *p);
float wf_f32(const uint8_t *p);
void wf_error(char *err, size_t err_len, const char *fmt, ...);

#endif
