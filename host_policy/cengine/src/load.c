/* Loading and validation of the TAO-Force policy (twin of host_policy/{backbone,encoders,fusion,dit,policy}.py):
 * validate the configuration, bind every tensor the configuration implies (by the torch state_dict name, shape
 * checked, linear weights transposed to [in][out]), size one activation arena. The forward passes: forward.c. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "engine.h"
#include "format.h"

enum { NAME_MAX_LEN = 96 };

/* ---- configuration ---------------------------------------------------------------------------------------- */

static const struct { const char *name; uint32_t lo, hi; } kLimits[WF_N_CONFIG] = {
    {"variant", 0, 3},       {"n_cams", 1, 16},       {"img_c", 1, 16},          {"img_h", 1, 4096},
    {"img_w", 1, 4096},      {"conv1_ch", 1, 4096},   {"conv1_k", 1, 64},        {"conv2_ch", 1, 4096},
    {"conv2_k", 1, 64},      {"conv3_k", 1, 64},      {"vocab", 1, 1u << 20},    {"text_len", 1, 4096},
    {"d_model", 2, 4096},    {"n_heads", 1, 256},     {"d_ff", 1, 16384},        {"backbone_layers", 0, MAX_LAYERS},
    {"dit_layers", 1, MAX_LAYERS}, {"chunk_k", 1, 1024}, {"act_dim", 1, 256},    {"wrench_dim", 1, 256},
    {"state_dim", 1, 4096},  {"hist_h", 1, 1u << 16}, {"hist_ch", 1, 4096},      {"hist_k", 1, 256},
    {"flow_steps", 1, 1024}, {"n_experts", 1, MAX_EXPERTS}, {"top_k", 1, MAX_EXPERTS},
};

static tao_infer_status_t check_config(const tao_infer_config_t *c, char *err, size_t n) {
  const uint32_t *w = (const uint32_t *)c;
  for (int i = 0; i < WF_N_CONFIG; i++)
    if (w[i] < kLimits[i].lo || w[i] > kLimits[i].hi) {
      wf_error(err, n, "config %s = %u not in %u..%u", kLimits[i].name, w[i], kLimits[i].lo, kLimits[i].hi);
      return TAO_INFER_E_CONFIG;
    }
  const uint32_t k = c->conv1_k * c->conv2_k * c->conv3_k;
  if (c->img_h % k || c->img_w % k) {
    wf_error(err, n, "config image %ux%u not divisible by the conv stride %u", c->img_h, c->img_w, k);
    return TAO_INFER_E_CONFIG;
  }
  const uint64_t tokens = (uint64_t)c->n_cams * (c->img_h / k) * (c->img_w / k) + c->text_len;
  if (tokens > 8192) { /* bounds the attention scratch (tokens^2) and every size product below */
    wf_error(err, n, "config gives %llu context tokens, at most 8192", (unsigned long long)tokens);
    return TAO_INFER_E_CONFIG;
  }
  if (c->d_model % c->n_heads || c->d_model % 2) {
    wf_error(err, n, "config d_model %u must be even and divisible by n_heads %u", c->d_model, c->n_heads);
    return TAO_INFER_E_CONFIG;
  }
  if (c->hist_h < c->hist_k || (c->hist_h - c->hist_k) / 2 + 1 < c->hist_k) {
    wf_error(err, n, "config history %u too short for two convs of kernel %u", c->hist_h, c->hist_k);
    return TAO_INFER_E_CONFIG;
  }
  if (c->top_k > c->n_experts) {
    wf_error(err, n, "config top_k %u > n_experts %u", c->top_k, c->n_experts);
    return TAO_INFER_E_CONFIG;
  }
  return TAO_INFER_OK;
}

/* ---- binding tensors by name ------------------------------------------------------------------------------ */

/* Three walks over the tensors the configuration implies: count them and their floats; check each against the
 * file's table (there exactly once, of this shape) before anything is allocated, so the weights allocated are
 * ones the file carries; then copy them (values checked finite, linear weights transposed). */
typedef enum { BIND_COUNT, BIND_CHECK, BIND_COPY } bind_pass_t;

typedef struct {
  bind_pass_t pass;
  wf_file_t *wf;
  float *next;
  size_t n_floats, n_params;
  tao_infer_status_t st;
  char *err;
  size_t err_len;
} binder_t;

/* out = prefix "." leaf, cut to NAME_MAX_LEN - 1 characters (a cut name matches no tensor, so it is reported). */
static void join(char out[NAME_MAX_LEN], const char *prefix, const char *leaf) {
  size_t n = 0;
  for (const char *p = prefix; *p && n < NAME_MAX_LEN - 1; p++) out[n++] = *p;
  if (n < NAME_MAX_LEN - 1) out[n++] = '.';
  for (const char *p = leaf; *p && n < NAME_MAX_LEN - 1; p++) out[n++] = *p;
  out[n] = 0;
}

static size_t round16(size_t n) { return (n + 15) / 16 * 16; } /* 64-byte aligned tensors */

/* The file's entry for a tensor of this name and torch shape is marked used; b->st is set if it is missing, appears
 * twice or has another shape. */
static void check_tensor(binder_t *b, const char *name, uint32_t ndim, const uint32_t *dims) {
  int copies = 0;
  wf_entry_t *hit = wf_find(b->wf, name, &copies);
  if (copies > 1) {
    wf_error(b->err, b->err_len, "tensor '%s' appears twice", name);
    b->st = TAO_INFER_E_TENSOR;
    return;
  }
  if (!hit) {
    wf_error(b->err, b->err_len, "tensor '%s' missing (the configuration needs it)", name);
    b->st = TAO_INFER_E_TENSOR;
    return;
  }
  int same = hit->ndim == ndim;
  for (uint32_t i = 0; same && i < ndim; i++) same = hit->dims[i] == dims[i];
  if (!same) {
    char want[64], got[64];
    snprintf(want, sizeof want, "[%u,%u,%u,%u]/%u", dims[0], ndim > 1 ? dims[1] : 0, ndim > 2 ? dims[2] : 0,
             ndim > 3 ? dims[3] : 0, ndim);
    snprintf(got, sizeof got, "[%u,%u,%u,%u]/%u", hit->dims[0], hit->dims[1], hit->dims[2], hit->dims[3], hit->ndim);
    wf_error(b->err, b->err_len, "tensor '%s' has shape %s, the configuration needs %s", name, got, want);
    b->st = TAO_INFER_E_TENSOR;
    return;
  }
  hit->used = 1;
}

/* A tensor of the given torch shape; transposed stores it as [prod(dims[1:])][dims[0]]. */
static const float *bind(binder_t *b, const char *name, int transposed, uint32_t ndim, const uint32_t *dims) {
  size_t count = 1;
  for (uint32_t i = 0; i < ndim; i++) count *= dims[i];
  b->n_params++;
  if (b->pass == BIND_COUNT) {
    b->n_floats += round16(count);
    return NULL;
  }
  if (b->st != TAO_INFER_OK) return NULL;
  if (b->pass == BIND_CHECK) {
    check_tensor(b, name, ndim, dims);
    return NULL;
  }
  float *dst = b->next; /* BIND_COPY: CHECK found the entry, once, of this shape */
  b->next += round16(count);
  const uint8_t *src = b->wf->buf + wf_find(b->wf, name, NULL)->offset;
  const size_t rows = dims[0], cols = count / dims[0];
  for (size_t i = 0; i < count; i++) {
    const float f = wf_f32(src + 4 * i);
    if (!isfinite(f)) {
      wf_error(b->err, b->err_len, "tensor '%s' element %zu is not finite", name, i);
      b->st = TAO_INFER_E_TENSOR;
      return NULL;
    }
    if (transposed)
      dst[(i % cols) * rows + i / cols] = f;
    else
      dst[i] = f;
  }
  return dst;
}

static const float *bind1(binder_t *b, const char *name, uint32_t d0) { return bind(b, name, 0, 1, &d0); }
static const float *bind2(binder_t *b, const char *name, uint32_t d0, uint32_t d1) {
  const uint32_t d[2] = {d0, d1};
  return bind(b, name, 0, 2, d);
}

static void bind_linear(binder_t *b, linear_t *l, const char *prefix, uint32_t in, uint32_t out) {
  char n[NAME_MAX_LEN];
  const uint32_t d[2] = {out, in};
  join(n, prefix, "weight");
  l->w = bind(b, n, 1, 2, d);
  join(n, prefix, "bias");
  l->b = bind1(b, n, out);
  l->in = in;
  l->out = out;
}

/* A conv (kernel = stride) as a linear map over patches: torch weight [out][in][k]([k]) -> [in*k*k][out]. */
static void bind_conv(binder_t *b, linear_t *l, const char *prefix, uint32_t in, uint32_t out, uint32_t k,
                      uint32_t ndim) {
  char n[NAME_MAX_LEN];
  const uint32_t d[4] = {out, in, k, k};
  join(n, prefix, "weight");
  l->w = bind(b, n, 1, ndim, d);
  join(n, prefix, "bias");
  l->b = bind1(b, n, out);
  l->in = ndim == 4 ? in * k * k : in * k;
  l->out = out;
}

static void bind_ln(binder_t *b, ln_t *ln, const char *prefix, uint32_t d) {
  char n[NAME_MAX_LEN];
  join(n, prefix, "weight");
  ln->g = bind1(b, n, d);
  join(n, prefix, "bias");
  ln->b = bind1(b, n, d);
}

static void bind_attn(binder_t *b, attn_t *a, const char *prefix, uint32_t d) {
  char n[NAME_MAX_LEN];
  linear_t *ls[4] = {&a->q, &a->k, &a->v, &a->o};
  const char *names[4] = {"q", "k", "v", "o"};
  for (int i = 0; i < 4; i++) {
    join(n, prefix, names[i]);
    bind_linear(b, ls[i], n, d, d);
  }
}

static void bind_mlp(binder_t *b, mlp_t *m, const char *prefix, uint32_t in, uint32_t hidden, uint32_t out) {
  char n[NAME_MAX_LEN];
  join(n, prefix, "fc1");
  bind_linear(b, &m->fc1, n, in, hidden);
  join(n, prefix, "fc2");
  bind_linear(b, &m->fc2, n, hidden, out);
}

static void bind_hist(binder_t *b, hist_cnn_t *h, const char *prefix, const tao_infer_config_t *c) {
  char n[NAME_MAX_LEN];
  join(n, prefix, "conv1");
  bind_conv(b, &h->conv1, n, c->wrench_dim, c->hist_ch, c->hist_k, 3);
  join(n, prefix, "conv2");
  bind_conv(b, &h->conv2, n, c->hist_ch, c->hist_ch, c->hist_k, 3);
  join(n, prefix, "proj");
  bind_linear(b, &h->proj, n, c->hist_ch, c->d_model);
}

static void bind_force_enc(binder_t *b, force_enc_t *e, const tao_infer_config_t *c) {
  bind_mlp(b, &e->cur, "fusion.enc.cur", c->wrench_dim, c->d_model, c->d_model);
  bind_hist(b, &e->hist, "fusion.enc.hist", c);
  bind_mlp(b, &e->state, "fusion.enc.state", c->state_dim, c->d_model, c->d_model);
}

/* Every parameter of TaoForcePolicy(cfg).state_dict(), by name. */
static void bind_model(binder_t *b, model_t *m, const tao_infer_config_t *c, size_t P) {
  const uint32_t D = c->d_model, F = c->d_ff;
  char n[NAME_MAX_LEN];
  bind_conv(b, &m->conv1, "backbone.conv1", c->img_c, c->conv1_ch, c->conv1_k, 4);
  bind_conv(b, &m->conv2, "backbone.conv2", c->conv1_ch, c->conv2_ch, c->conv2_k, 4);
  bind_conv(b, &m->conv3, "backbone.conv3", c->conv2_ch, D, c->conv3_k, 4);
  m->img_pos = bind2(b, "backbone.img_pos", (uint32_t)(c->n_cams * P), D);
  m->tok_emb = bind2(b, "backbone.tok_emb.weight", c->vocab, D);
  m->text_pos = bind2(b, "backbone.text_pos", c->text_len, D);
  for (uint32_t i = 0; i < c->backbone_layers; i++) {
    enc_block_t *e = &m->bb[i];
    snprintf(n, sizeof n, "backbone.layers.%u.ln1", i);
    bind_ln(b, &e->ln1, n, D);
    snprintf(n, sizeof n, "backbone.layers.%u.attn", i);
    bind_attn(b, &e->attn, n, D);
    snprintf(n, sizeof n, "backbone.layers.%u.ln2", i);
    bind_ln(b, &e->ln2, n, D);
    snprintf(n, sizeof n, "backbone.layers.%u.mlp", i);
    bind_mlp(b, &e->mlp, n, D, F, D);
  }
  bind_ln(b, &m->bb_out, "backbone.ln_out", D);

  switch (c->variant) {
    case VAR_FFILM:
      bind_force_enc(b, &m->enc, c);
      bind_linear(b, &m->film1, "fusion.fc1", 3 * D, D);
      bind_linear(b, &m->film2, "fusion.fc2", D, 2 * D);
      break;
    case VAR_DEPOST:
      bind_hist(b, &m->hist_only, "fusion.hist", c);
      break;
    case VAR_FVLMOE:
      bind_force_enc(b, &m->enc, c);
      bind_ln(b, &m->fu_ln1, "fusion.ln1", D);
      bind_attn(b, &m->fu_attn, "fusion.attn", D);
      bind_ln(b, &m->fu_ln2, "fusion.ln2", D);
      bind_linear(b, &m->gate, "fusion.moe.gate", D, c->n_experts);
      for (uint32_t e = 0; e < c->n_experts; e++) {
        snprintf(n, sizeof n, "fusion.moe.experts.%u", e);
        bind_mlp(b, &m->experts[e], n, D, F, D);
      }
      break;
    default:
      break;
  }
  bind_mlp(b, &m->contact, "contact_head", D, D, 1);

  bind_linear(b, &m->t_fc1, "dit.t_fc1", D, D);
  bind_linear(b, &m->t_fc2, "dit.t_fc2", D, D);
  bind_linear(b, &m->state_in, "dit.state_in", c->state_dim, D);
  bind_linear(b, &m->in_a, "dit.in_a", c->act_dim, D);
  bind_linear(b, &m->in_f, "dit.in_f", c->wrench_dim, D);
  m->pos_a = bind2(b, "dit.pos_a", c->chunk_k, D);
  m->pos_f = bind2(b, "dit.pos_f", c->chunk_k, D);
  bind_ln(b, &m->ctx_norm, "dit.ctx_norm", D);
  for (uint32_t i = 0; i < c->dit_layers; i++) {
    dit_block_t *d = &m->dit[i];
    snprintf(n, sizeof n, "dit.blocks.%u.ada", i);
    bind_linear(b, &d->ada, n, D, 9 * D);
    snprintf(n, sizeof n, "dit.blocks.%u.self_attn", i);
    bind_attn(b, &d->self_attn, n, D);
    snprintf(n, sizeof n, "dit.blocks.%u.cross_attn", i);
    bind_attn(b, &d->cross_attn, n, D);
    snprintf(n, sizeof n, "dit.blocks.%u.mlp", i);
    bind_mlp(b, &d->mlp, n, D, F, D);
  }
  bind_linear(b, &m->final_ada, "dit.final_ada", D, 2 * D);
  bind_linear(b, &m->head_a, "dit.head_a", D, c->act_dim);
  bind_linear(b, &m->head_f, "dit.head_f", D, c->wrench_dim);
}

/* ---- arena ------------------------------------------------------------------------------------------------ */

static size_t max2(size_t a, size_t b) { return a > b ? a : b; }

/* Lay the arena out (base NULL: just count). All sizes are bounded by check_config, so no product overflows. */
static size_t layout_arena(tao_infer_t *g, float *base) {
  const tao_infer_config_t *c = &g->cfg;
  const size_t D = c->d_model, K = c->chunk_k;
  const size_t P1 = (size_t)(c->img_h / c->conv1_k) * (c->img_w / c->conv1_k);
  const size_t P2 = P1 / ((size_t)c->conv2_k * c->conv2_k);
  const size_t Tm = max2(max2(g->T_ctx, g->T_dit), g->T_contact);
  size_t col = P1 * c->img_c * c->conv1_k * c->conv1_k;
  col = max2(col, P2 * c->conv1_ch * c->conv2_k * c->conv2_k);
  col = max2(col, g->P * c->conv2_ch * c->conv3_k * c->conv3_k);
  col = max2(col, g->L1 * c->wrench_dim * c->hist_k);
  col = max2(col, g->L2 * c->hist_ch * c->hist_k);
  size_t off = 0;
#define TAKE(field, count)                          \
  do {                                              \
    g->a.field = base ? base + off : NULL;          \
    off += round16(count);                          \
  } while (0)
  TAKE(col, col);
  TAKE(a1, P1 * c->conv1_ch);
  TAKE(a2, P2 * c->conv2_ch);
  TAKE(z, Tm * D);
  TAKE(ctx, Tm * D);
  TAKE(ctxn, Tm * D);
  TAKE(e, 3 * D);
  TAKE(h, Tm * D);
  TAKE(q, Tm * D);
  TAKE(k, Tm * D);
  TAKE(kT, Tm * D);
  TAKE(v, Tm * D);
  TAKE(att, Tm * D);
  TAKE(tmp, Tm * D);
  TAKE(ff, Tm * max2(c->d_ff, D));
  TAKE(scores, max2(Tm * Tm, c->n_experts));
  TAKE(vec1, max2(3 * D, c->hist_ch));
  TAKE(vec2, 3 * D);
  TAKE(extra, D);
  TAKE(x, g->T_dit * D);
  TAKE(xa, K * c->act_dim);
  TAKE(xf, K * c->wrench_dim);
  TAKE(va, K * c->act_dim);
  TAKE(vf, K * c->wrench_dim);
  TAKE(temb, D);
  TAKE(c, D);
  TAKE(c_act, D);
  TAKE(s_emb, D);
  TAKE(mod, 9 * D);
  TAKE(hist1, g->L1 * c->hist_ch);
  TAKE(hist2, g->L2 * c->hist_ch);
  TAKE(noise, K * (c->act_dim + c->wrench_dim));
  for (uint32_t i = 0; i < c->dit_layers; i++) {
    TAKE(ckT[i], g->T_ctx * D);
    TAKE(cv[i], g->T_ctx * D);
  }
#undef TAKE
  return off;
}

/* ---- load ------------------------------------------------------------------------------------------------- */

static tao_infer_t *fail(tao_infer_t *g, wf_file_t *wf, tao_infer_status_t st, tao_infer_status_t *status) {
  if (status) *status = st;
  wf_release(wf);
  tao_infer_free(g);
  return NULL;
}

tao_infer_t *tao_infer_load(const uint8_t *buf, size_t len, const tao_infer_config_t *expect,
                            tao_infer_status_t *status, char *err, size_t err_len) {
  wf_file_t wf;
  memset(&wf, 0, sizeof wf);
  if (err && err_len) err[0] = 0;
  if (!buf) {
    wf_error(err, err_len, "NULL weight buffer");
    return fail(NULL, &wf, TAO_INFER_E_ARG, status);
  }
  tao_infer_status_t st = wf_parse(buf, len, &wf, err, err_len);
  if (st != TAO_INFER_OK) return fail(NULL, &wf, st, status);
  st = check_config(&wf.cfg, err, err_len);
  if (st != TAO_INFER_OK) return fail(NULL, &wf, st, status);
  if (expect && memcmp(expect, &wf.cfg, sizeof wf.cfg) != 0) {
    const uint32_t *a = (const uint32_t *)expect, *b = (const uint32_t *)&wf.cfg;
    int i = 0;
    while (a[i] == b[i]) i++;
    wf_error(err, err_len, "weight file is for another network: %s = %u, expected %u", kLimits[i].name, b[i], a[i]);
    return fail(NULL, &wf, TAO_INFER_E_CONFIG, status);
  }
  tao_infer_t *g = calloc(1, sizeof *g);
  if (!g) {
    wf_error(err, err_len, "out of memory");
    return fail(NULL, &wf, TAO_INFER_E_NOMEM, status);
  }
  const tao_infer_config_t *c = &wf.cfg;
  g->cfg = *c;
  const size_t k = (size_t)c->conv1_k * c->conv2_k * c->conv3_k;
  g->P = (c->img_h / k) * (c->img_w / k);
  g->T_vl = c->n_cams * g->P + c->text_len;
  g->T_ctx = g->T_vl + (c->variant == VAR_FVLMOE ? 3 : 0);
  g->T_dit = 2 * (size_t)c->chunk_k + (c->variant == VAR_DEPOST ? 1 : 0);
  g->T_contact = g->T_vl + (c->variant == VAR_FVLMOE ? 3 : c->variant == VAR_DEPOST ? 1 : 0);
  g->L1 = (c->hist_h - c->hist_k) / 2 + 1;
  g->L2 = (g->L1 - c->hist_k) / 2 + 1;

  binder_t b = {.pass = BIND_COUNT, .wf = &wf, .st = TAO_INFER_OK, .err = err, .err_len = err_len};
  bind_model(&b, &g->m, c, g->P);
  if (b.n_params != wf.n_tensors) {
    wf_error(err, err_len, "weight file has %u tensors, the configuration needs %zu", wf.n_tensors, b.n_params);
    return fail(g, &wf, TAO_INFER_E_TENSOR, status);
  }
  g->n_weights = b.n_floats;
  g->n_arena = layout_arena(g, NULL);
  if ((g->n_weights + g->n_arena) > ((size_t)1 << 28)) {
    wf_error(err, err_len, "network needs %zu floats, more than the 1 GiB this engine allows",
             g->n_weights + g->n_arena);
    return fail(g, &wf, TAO_INFER_E_CONFIG, status);
  }
  b = (binder_t){.pass = BIND_CHECK, .wf = &wf, .st = TAO_INFER_OK, .err = err, .err_len = err_len};
  bind_model(&b, &g->m, c, g->P);
  if (b.st != TAO_INFER_OK) return fail(g, &wf, b.st, status);
  for (uint32_t i = 0; i < wf.n_tensors; i++)
    if (!wf.entries[i].used) {
      wf_error(err, err_len, "tensor '%s' is not part of this configuration", wf.entries[i].name);
      return fail(g, &wf, TAO_INFER_E_TENSOR, status);
    }
  g->weights = aligned_alloc(64, g->n_weights * sizeof(float));
  g->arena = aligned_alloc(64, g->n_arena * sizeof(float));
  if (!g->weights || !g->arena) {
    wf_error(err, err_len, "out of memory for %zu floats", g->n_weights + g->n_arena);
    return fail(g, &wf, TAO_INFER_E_NOMEM, status);
  }
  memset(g->arena, 0, g->n_arena * sizeof(float));
  layout_arena(g, g->arena);
  b = (binder_t){.pass = BIND_COPY, .wf = &wf, .next = g->weights, .st = TAO_INFER_OK, .err = err, .err_len = err_len};
  bind_model(&b, &g->m, c, g->P);
  if (b.st != TAO_INFER_OK) return fail(g, &wf, b.st, status);
  wf_release(&wf);
  if (status) *status = TAO_INFER_OK;
  return g;
}

void tao_infer_free(tao_infer_t *g) {
  if (!g) return;
  free(g->weights);
  free(g->arena);
  free(g);
}

const tao_infer_config_t *tao_infer_config(const tao_infer_t *g) { return g ? &g->cfg : NULL; }
size_t tao_infer_bytes(const tao_infer_t *g) {
  return g ? sizeof *g + (g->n_weights + g->n_arena) * sizeof(float) : 0;
}

const char *tao_infer_status_str(tao_infer_status_t s) {
  switch (s) {
    case TAO_INFER_OK: return "ok";
    case TAO_INFER_E_ARG: return "bad argument or buffer length";
    case TAO_INFER_E_FORMAT: return "malformed weight file";
    case TAO_INFER_E_CHECKSUM: return "weight file checksum mismatch";
    case TAO_INFER_E_VERSION: return "unsupported weight file version";
    case TAO_INFER_E_CONFIG: return "bad or unexpected configuration";
    case TAO_INFER_E_TENSOR: return "bad tensor table";
    case TAO_INFER_E_NOMEM: return "out of memory";
    case TAO_INFER_E_INPUT: return "non-finite or out-of-range observation";
    case TAO_INFER_E_NUMERIC: return "non-finite network output";
  }
  return "unknown status";
}
