/* The engine's layout, shared by the loader (load.c) and the forward passes (forward.c): the model's tensors as
 * bound from a weight file, the activation arena and the handle. Internal: not installed. */
#ifndef TAO_INFER_ENGINE_H
#define TAO_INFER_ENGINE_H

#include <stddef.h>

#include "ops.h"
#include "tao/infer.h"

enum { MAX_LAYERS = 32, MAX_EXPERTS = 16 };
enum { VAR_NOFORCE = 0, VAR_FFILM = 1, VAR_DEPOST = 2, VAR_FVLMOE = 3 };

typedef struct { const float *g, *b; } ln_t;
typedef struct { linear_t q, k, v, o; } attn_t;
typedef struct { linear_t fc1, fc2; } mlp_t;
typedef struct { ln_t ln1; attn_t attn; ln_t ln2; mlp_t mlp; } enc_block_t;
typedef struct { linear_t ada; attn_t self_attn, cross_attn; mlp_t mlp; } dit_block_t;
typedef struct { linear_t conv1, conv2, proj; } hist_cnn_t;
typedef struct { mlp_t cur; hist_cnn_t hist; mlp_t state; } force_enc_t;

typedef struct {
  /* backbone */
  linear_t conv1, conv2, conv3;
  const float *img_pos, *tok_emb, *text_pos;
  enc_block_t bb[MAX_LAYERS];
  ln_t bb_out;
  /* fusion */
  force_enc_t enc;      /* F-FiLM, FVLMoE */
  hist_cnn_t hist_only; /* DePost */
  linear_t film1, film2;
  ln_t fu_ln1, fu_ln2;
  attn_t fu_attn;
  linear_t gate;
  mlp_t experts[MAX_EXPERTS];
  /* heads and decoder */
  mlp_t contact;
  linear_t t_fc1, t_fc2, state_in, in_a, in_f, final_ada, head_a, head_f;
  const float *pos_a, *pos_f;
  ln_t ctx_norm;
  dit_block_t dit[MAX_LAYERS];
} model_t;

/* Activation arena, all [rows][cols] row-major. */
typedef struct {
  float *col, *a1, *a2, *z, *ctx, *ctxn, *e, *h, *q, *k, *kT, *v, *att, *tmp, *ff, *scores, *vec1, *vec2,
      *extra, *x, *xa, *xf, *va, *vf, *temb, *c, *c_act, *s_emb, *mod, *hist1, *hist2, *noise;
  float *ckT[MAX_LAYERS], *cv[MAX_LAYERS];
} arena_t;

struct tao_infer {
  tao_infer_config_t cfg;
  size_t P, T_vl, T_ctx, T_dit, T_contact, L1, L2;
  model_t m;
  arena_t a;
  float *weights, *arena;
  size_t n_weights, n_arena;
};

#endif
