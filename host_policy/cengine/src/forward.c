/* The TAO-Force policy forward pass in C (twin of host_policy/{backbone,encoders,fusion,dit,policy}.py), over the
 * tensors and arena load.c set up. No allocation, no I/O, no global mutable state. */
#include <math.h>
#include <string.h>

#include "engine.h"

static const float kLnEps = 1e-5f;    /* affine LayerNorms (layers.py LN_EPS) */
static const float kAdaLnEps = 1e-6f; /* adaLN LayerNorms (layers.py ADALN_EPS) */

static void add_rows(float *y, const float *x, size_t n) {
  for (size_t i = 0; i < n; i++) y[i] += x[i];
}

/* Self-attention (kv == NULL) or attention to kv, writing o-projected result into a->tmp. */
static void attn_self(tao_infer_t *g, const attn_t *at, const float *h, size_t T) {
  arena_t *a = &g->a;
  const size_t D = g->cfg.d_model;
  op_linear(h, T, &at->q, a->q);
  op_linear(h, T, &at->k, a->k);
  op_linear(h, T, &at->v, a->v);
  op_transpose(a->k, T, D, a->kT);
  op_attention(a->q, T, a->kT, a->v, T, D, g->cfg.n_heads, a->att, a->scores);
  op_linear(a->att, T, &at->o, a->tmp);
}

static void mlp_fwd(tao_infer_t *g, const mlp_t *m, const float *h, size_t T, float *out) {
  op_linear(h, T, &m->fc1, g->a.ff);
  op_gelu(g->a.ff, T * m->fc1.out);
  op_linear(g->a.ff, T, &m->fc2, out);
}

/* Linear -> SiLU -> Linear on one vector (TokenMLP, ContactHead). */
static void token_mlp(tao_infer_t *g, const mlp_t *m, const float *x, float *out) {
  op_linear(x, 1, &m->fc1, g->a.vec2);
  op_silu(g->a.vec2, m->fc1.out);
  op_linear(g->a.vec2, 1, &m->fc2, out);
}

static void hist_fwd(tao_infer_t *g, const hist_cnn_t *h, const float *wrench_hist, float *out) {
  const tao_infer_config_t *c = &g->cfg;
  arena_t *a = &g->a;
  op_im2col1d(wrench_hist, c->hist_h, c->wrench_dim, c->hist_k, a->col);
  op_linear(a->col, g->L1, &h->conv1, a->hist1);
  op_gelu(a->hist1, g->L1 * c->hist_ch);
  op_im2col1d(a->hist1, g->L1, c->hist_ch, c->hist_k, a->col);
  op_linear(a->col, g->L2, &h->conv2, a->hist2);
  op_gelu(a->hist2, g->L2 * c->hist_ch);
  for (size_t ch = 0; ch < c->hist_ch; ch++) {
    float s = 0.0f;
    for (size_t t = 0; t < g->L2; t++) s += a->hist2[t * c->hist_ch + ch];
    a->vec1[ch] = s / (float)g->L2;
  }
  op_linear(a->vec1, 1, &h->proj, out);
}

static void force_tokens(tao_infer_t *g, const tao_infer_obs_t *obs, float *e) {
  const size_t D = g->cfg.d_model;
  token_mlp(g, &g->m.enc.cur, obs->wrench, e);
  hist_fwd(g, &g->m.enc.hist, obs->wrench_hist, e + D);
  token_mlp(g, &g->m.enc.state, obs->state, e + 2 * D);
}

static void backbone_fwd(tao_infer_t *g, const tao_infer_obs_t *obs) {
  const tao_infer_config_t *c = &g->cfg;
  const model_t *m = &g->m;
  arena_t *a = &g->a;
  const size_t D = c->d_model, H1 = c->img_h / c->conv1_k, W1 = c->img_w / c->conv1_k;
  const size_t H2 = H1 / c->conv2_k, W2 = W1 / c->conv2_k, P1 = H1 * W1, P2 = H2 * W2;
  for (size_t cam = 0; cam < c->n_cams; cam++) {
    const float *img = obs->images + cam * c->img_c * c->img_h * c->img_w;
    op_im2col2d(img, c->img_c, c->img_h, c->img_w, (size_t)c->img_h * c->img_w, c->img_w, 1, c->conv1_k, a->col);
    op_linear(a->col, P1, &m->conv1, a->a1);
    op_gelu(a->a1, P1 * c->conv1_ch);
    op_im2col2d(a->a1, c->conv1_ch, H1, W1, 1, W1 * c->conv1_ch, c->conv1_ch, c->conv2_k, a->col);
    op_linear(a->col, P2, &m->conv2, a->a2);
    op_gelu(a->a2, P2 * c->conv2_ch);
    op_im2col2d(a->a2, c->conv2_ch, H2, W2, 1, W2 * c->conv2_ch, c->conv2_ch, c->conv3_k, a->col);
    op_linear(a->col, g->P, &m->conv3, a->z + cam * g->P * D);
  }
  const size_t n_img = c->n_cams * g->P;
  add_rows(a->z, m->img_pos, n_img * D);
  for (size_t j = 0; j < c->text_len; j++) {
    float *r = a->z + (n_img + j) * D;
    memcpy(r, m->tok_emb + (size_t)obs->text[j] * D, D * sizeof *r);
    add_rows(r, m->text_pos + j * D, D);
  }
  const size_t T = g->T_vl;
  for (uint32_t i = 0; i < c->backbone_layers; i++) {
    const enc_block_t *e = &m->bb[i];
    op_layernorm(a->z, T, D, e->ln1.g, e->ln1.b, kLnEps, a->h);
    attn_self(g, &e->attn, a->h, T);
    add_rows(a->z, a->tmp, T * D);
    op_layernorm(a->z, T, D, e->ln2.g, e->ln2.b, kLnEps, a->h);
    mlp_fwd(g, &e->mlp, a->h, T, a->tmp);
    add_rows(a->z, a->tmp, T * D);
  }
  op_layernorm(a->z, T, D, m->bb_out.g, m->bb_out.b, kLnEps, a->z);
}

/* FVLMoE's mixture of experts on one token: softmax gate, top-k (ties to the lower index), renormalised. */
static void moe_token(tao_infer_t *g, const float *h, float *out) {
  const tao_infer_config_t *c = &g->cfg;
  arena_t *a = &g->a;
  const size_t D = c->d_model, E = c->n_experts;
  float p[MAX_EXPERTS];
  int chosen[MAX_EXPERTS] = {0};
  op_linear(h, 1, &g->m.gate, p);
  float mx = p[0], sum = 0.0f, sum_top = 0.0f;
  for (size_t e = 1; e < E; e++) mx = p[e] > mx ? p[e] : mx;
  for (size_t e = 0; e < E; e++) sum += (p[e] = expf(p[e] - mx));
  for (size_t e = 0; e < E; e++) p[e] /= sum;
  for (uint32_t j = 0; j < c->top_k; j++) {
    size_t best = E;
    for (size_t e = 0; e < E; e++)
      if (!chosen[e] && (best == E || p[e] > p[best])) best = e;
    chosen[best] = 1;
    sum_top += p[best];
  }
  memset(out, 0, D * sizeof *out);
  for (size_t e = 0; e < E; e++) {
    if (!chosen[e]) continue;
    const float w = p[e] / sum_top;
    mlp_fwd(g, &g->m.experts[e], h, 1, a->vec1);
    for (size_t i = 0; i < D; i++) out[i] += w * a->vec1[i];
  }
}

/* ctx (DiT context), extra token (DePost), contact logit. */
static float fusion_fwd(tao_infer_t *g, const tao_infer_obs_t *obs) {
  const tao_infer_config_t *c = &g->cfg;
  const model_t *m = &g->m;
  arena_t *a = &g->a;
  const size_t D = c->d_model, Tv = g->T_vl;
  const float *contact = a->ctx;
  memcpy(a->ctx, a->z, Tv * D * sizeof(float));
  switch (c->variant) {
    case VAR_FFILM: {
      force_tokens(g, obs, a->e);
      op_linear(a->e, 1, &m->film1, a->vec1);
      op_silu(a->vec1, D);
      op_linear(a->vec1, 1, &m->film2, a->vec2); /* [dgamma | beta] */
      for (size_t t = 0; t < Tv; t++)
        for (size_t i = 0; i < D; i++) a->ctx[t * D + i] = (1.0f + a->vec2[i]) * a->z[t * D + i] + a->vec2[D + i];
      break;
    }
    case VAR_DEPOST:
      hist_fwd(g, &m->hist_only, obs->wrench_hist, a->extra);
      memcpy(a->ctx + Tv * D, a->extra, D * sizeof(float)); /* contact tokens [z; token]; ctx itself is Tv rows */
      break;
    case VAR_FVLMOE: {
      const size_t T = g->T_ctx;
      force_tokens(g, obs, a->ctx + Tv * D);
      op_layernorm(a->ctx, T, D, m->fu_ln1.g, m->fu_ln1.b, kLnEps, a->h);
      attn_self(g, &m->fu_attn, a->h, T);
      add_rows(a->ctx, a->tmp, T * D);
      op_layernorm(a->ctx, T, D, m->fu_ln2.g, m->fu_ln2.b, kLnEps, a->h);
      for (size_t t = 0; t < T; t++) moe_token(g, a->h + t * D, a->tmp + t * D);
      add_rows(a->ctx, a->tmp, T * D);
      break;
    }
    default:
      break;
  }
  /* contact head: mean over the contact tokens */
  float *mean = a->vec1 + D; /* vec1[0:D] is scratch of token_mlp's callers; [D:2D] is free */
  for (size_t i = 0; i < D; i++) mean[i] = 0.0f;
  for (size_t t = 0; t < g->T_contact; t++) add_rows(mean, contact + t * D, D);
  for (size_t i = 0; i < D; i++) mean[i] /= (float)g->T_contact;
  float logit;
  token_mlp(g, &m->contact, mean, &logit);
  return logit;
}

static void timestep_embedding(float tau, size_t D, float *out) {
  const size_t half = D / 2;
  for (size_t i = 0; i < half; i++) {
    const float freq = (float)exp(-log(10000.0) * (double)i / (double)half);
    const float arg = (tau * 1000.0f) * freq;
    out[i] = (float)cos((double)arg);
    out[half + i] = (float)sin((double)arg);
  }
}

static void dit_velocity(tao_infer_t *g, float tau) {
  const tao_infer_config_t *c = &g->cfg;
  const model_t *m = &g->m;
  arena_t *a = &g->a;
  const size_t D = c->d_model, K = c->chunk_k, T = g->T_dit;
  timestep_embedding(tau, D, a->temb);
  op_linear(a->temb, 1, &m->t_fc1, a->vec1);
  op_silu(a->vec1, D);
  op_linear(a->vec1, 1, &m->t_fc2, a->c);
  for (size_t i = 0; i < D; i++) a->c_act[i] = a->c[i] + a->s_emb[i];
  op_silu(a->c_act, D);
  op_linear(a->xa, K, &m->in_a, a->x);
  add_rows(a->x, m->pos_a, K * D);
  op_linear(a->xf, K, &m->in_f, a->x + K * D);
  add_rows(a->x + K * D, m->pos_f, K * D);
  if (c->variant == VAR_DEPOST) memcpy(a->x + 2 * K * D, a->extra, D * sizeof(float));
  for (uint32_t l = 0; l < c->dit_layers; l++) {
    const dit_block_t *b = &m->dit[l];
    const float *md = a->mod;
    op_linear(a->c_act, 1, &b->ada, a->mod);
    op_modulate(a->x, T, D, md, md + D, kAdaLnEps, a->h);
    attn_self(g, &b->self_attn, a->h, T);
    op_gated_add(a->x, a->tmp, md + 2 * D, T, D);
    op_modulate(a->x, T, D, md + 3 * D, md + 4 * D, kAdaLnEps, a->h);
    op_linear(a->h, T, &b->cross_attn.q, a->q);
    op_attention(a->q, T, a->ckT[l], a->cv[l], g->T_ctx, D, c->n_heads, a->att, a->scores);
    op_linear(a->att, T, &b->cross_attn.o, a->tmp);
    op_gated_add(a->x, a->tmp, md + 5 * D, T, D);
    op_modulate(a->x, T, D, md + 6 * D, md + 7 * D, kAdaLnEps, a->h);
    mlp_fwd(g, &b->mlp, a->h, T, a->tmp);
    op_gated_add(a->x, a->tmp, md + 8 * D, T, D);
  }
  op_linear(a->c_act, 1, &m->final_ada, a->mod);
  op_modulate(a->x, 2 * K, D, a->mod, a->mod + D, kAdaLnEps, a->h);
  op_linear(a->h, K, &m->head_a, a->va);
  op_linear(a->h + K * D, K, &m->head_f, a->vf);
}

static int all_finite(const float *x, size_t n) {
  for (size_t i = 0; i < n; i++)
    if (!isfinite(x[i])) return 0;
  return 1;
}

static tao_infer_status_t check_obs(const tao_infer_t *g, const tao_infer_obs_t *o) {
  const tao_infer_config_t *c = &g->cfg;
  const size_t n_img = (size_t)c->n_cams * c->img_c * c->img_h * c->img_w;
  if (!o->images || !o->text || !o->wrench || !o->wrench_hist || !o->state || o->images_len != n_img ||
      o->text_len != c->text_len || o->wrench_len != c->wrench_dim ||
      o->wrench_hist_len != (size_t)c->hist_h * c->wrench_dim || o->state_len != c->state_dim)
    return TAO_INFER_E_ARG;
  if (!all_finite(o->images, n_img) || !all_finite(o->wrench, o->wrench_len) ||
      !all_finite(o->wrench_hist, o->wrench_hist_len) || !all_finite(o->state, o->state_len))
    return TAO_INFER_E_INPUT;
  for (size_t j = 0; j < c->text_len; j++)
    if (o->text[j] < 0 || (uint32_t)o->text[j] >= c->vocab) return TAO_INFER_E_INPUT;
  return TAO_INFER_OK;
}

/* The safe state on any error: a zero chunk with p_c = 0 (no contact), never garbage. */
static tao_infer_status_t safe_state(tao_infer_out_t *out, size_t na, size_t nf, tao_infer_status_t st) {
  memset(out->actions, 0, na * sizeof(float));
  memset(out->forces, 0, nf * sizeof(float));
  *out->p_contact = 0.0f;
  return st;
}

tao_infer_status_t tao_infer_run(tao_infer_t *g, const tao_infer_obs_t *obs, uint64_t seed, tao_infer_out_t *out) {
  if (!g || !obs || !out || !out->actions || !out->forces || !out->p_contact) return TAO_INFER_E_ARG;
  const tao_infer_config_t *c = &g->cfg;
  const size_t D = c->d_model, K = c->chunk_k, na = K * c->act_dim, nf = K * c->wrench_dim;
  if (out->actions_len != na || out->forces_len != nf) return TAO_INFER_E_ARG;
  const tao_infer_status_t st = check_obs(g, obs);
  if (st != TAO_INFER_OK) return safe_state(out, na, nf, st);
  arena_t *a = &g->a;
  const model_t *m = &g->m;
  backbone_fwd(g, obs);
  const float logit = fusion_fwd(g, obs);
  /* per-chunk DiT preparation: context norm, cross-attention keys (transposed) and values, state embedding */
  op_layernorm(a->ctx, g->T_ctx, D, m->ctx_norm.g, m->ctx_norm.b, kLnEps, a->ctxn);
  for (uint32_t l = 0; l < c->dit_layers; l++) {
    op_linear(a->ctxn, g->T_ctx, &m->dit[l].cross_attn.k, a->k);
    op_transpose(a->k, g->T_ctx, D, a->ckT[l]);
    op_linear(a->ctxn, g->T_ctx, &m->dit[l].cross_attn.v, a->cv[l]);
  }
  op_linear(obs->state, 1, &m->state_in, a->s_emb);
  tao_infer_noise(seed, a->noise, na + nf);
  memcpy(a->xa, a->noise, na * sizeof(float));
  memcpy(a->xf, a->noise + na, nf * sizeof(float));
  const float dt = (float)(1.0 / (double)c->flow_steps);
  for (uint32_t i = 0; i < c->flow_steps; i++) {
    dit_velocity(g, (float)((double)i / (double)c->flow_steps));
    for (size_t j = 0; j < na; j++) a->xa[j] += dt * a->va[j];
    for (size_t j = 0; j < nf; j++) a->xf[j] += dt * a->vf[j];
  }
  const float p = 1.0f / (1.0f + expf(-logit));
  if (!all_finite(a->xa, na) || !all_finite(a->xf, nf) || !isfinite(p))
    return safe_state(out, na, nf, TAO_INFER_E_NUMERIC);
  memcpy(out->actions, a->xa, na * sizeof(float));
  memcpy(out->forces, a->xf, nf * sizeof(float));
  *out->p_contact = p;
  return TAO_INFER_OK;
}
