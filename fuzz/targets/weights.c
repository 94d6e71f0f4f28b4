/* libFuzzer target: any byte string given to the weight loader is rejected with a message or loads into an engine
 * that then computes a chunk; never a crash, a leak or undefined behaviour. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "tao/infer.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void load_and_run(const uint8_t *data, size_t size) {
  char err[256];
  tao_infer_status_t st;
  tao_infer_t *eng = tao_infer_load(data, size, NULL, &st, err, sizeof err);
  if (!eng) {
    if (st == TAO_INFER_OK || err[0] == 0) abort(); /* a rejection must say why */
    return;
  }
  const tao_infer_config_t *c = tao_infer_config(eng);
  const size_t n_img = (size_t)c->n_cams * c->img_c * c->img_h * c->img_w;
  const size_t n_hist = (size_t)c->hist_h * c->wrench_dim;
  const size_t na = (size_t)c->chunk_k * c->act_dim, nf = (size_t)c->chunk_k * c->wrench_dim;
  if (n_img + n_hist + na + nf < (1u << 22)) { /* run only what fits a fuzz iteration */
    float *img = calloc(n_img, sizeof(float)), *hist = calloc(n_hist, sizeof(float));
    float *w = calloc(c->wrench_dim, sizeof(float)), *s = calloc(c->state_dim, sizeof(float));
    int32_t *text = calloc(c->text_len, sizeof(int32_t));
    float *a = calloc(na, sizeof(float)), *f = calloc(nf, sizeof(float)), p = 0.0f;
    if (img && hist && w && s && text && a && f) {
      tao_infer_obs_t obs = {img, n_img, text, c->text_len, w, c->wrench_dim, hist, n_hist, s, c->state_dim};
      tao_infer_out_t out = {a, na, f, nf, &p};
      const tao_infer_status_t rs = tao_infer_run(eng, &obs, 1, &out);
      if (rs != TAO_INFER_OK && rs != TAO_INFER_E_NUMERIC) abort();
      if (rs == TAO_INFER_E_NUMERIC && (p != 0.0f || a[0] != 0.0f)) abort(); /* errors give the safe state */
    }
    free(img), free(hist), free(w), free(s), free(text), free(a), free(f);
  }
  tao_infer_free(eng);
}

/* Each input is tried as it is and, to reach the validators behind the checksum, with its size field and CRC-32
 * trailer made consistent (most mutations would otherwise stop at the checksum). */
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  load_and_run(data, size);
  if (size < 44) return 0;
  uint8_t *copy = malloc(size);
  if (!copy) return 0;
  memcpy(copy, data, size);
  for (int i = 0; i < 8; i++) copy[32 + i] = (uint8_t)((uint64_t)size >> (8 * i));
  const uint32_t crc = tao_infer_crc32(copy, size - 4);
  for (int i = 0; i < 4; i++) copy[size - 4 + (size_t)i] = (uint8_t)(crc >> (8 * i));
  /* Already consistent (a seed, or a mutant that kept both): the first load was this one. */
  if (memcmp(copy + 32, data + 32, 8) != 0 || memcmp(copy + size - 4, data + size - 4, 4) != 0) load_and_run(copy, size);
  free(copy);
  return 0;
}
