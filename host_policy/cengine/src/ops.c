#include "ops.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

/* y[t][o] = bias[o] + sum_i x[t][i] w[i][o] with leading dimensions (row strides) ldx, ldw, ldy.
 * Register-blocked: 4 rows x 16 columns of accumulators stay in registers while i runs, so each step is one load
 * of w per 16 columns and 64 multiply-adds; every sum runs over i in index order (defined, deterministic). */
enum { MM_ROWS = 4, MM_COLS = 16, MM_VEC = 8 };

/* 8 floats as one value (GCC/Clang vector extension): a 256-bit register on AVX, two SSE/NEON registers
 * elsewhere. Written with it, the block's 8 accumulators are named registers; as float arrays GCC kept them
 * in registers only sometimes (a chunk of the shipped network, alternating runs on this machine: p50 8.4-9.4 ms
 * as arrays, 4.5-7.3 ms like this, outputs bit for bit the same). aligned(4): loads and stores need no
 * alignment. The arithmetic per element is the same as the scalar edge path's, so a sum does not depend on
 * which path computed it. */
typedef float vec8_t __attribute__((vector_size(MM_VEC * sizeof(float)), aligned(4)));

/* The hot path: a full 4 x 16 block with fixed trip counts, accumulators in registers. */
static void mm_block_full(const float *restrict x, size_t ldx, size_t in, const float *restrict w, size_t ldw,
                          const float *restrict bias, float *restrict y, size_t ldy) {
  /* Loads by memcpy, no helper returning a vector: without AVX that return would be an ABI question (-Wpsabi). */
  vec8_t b0 = {0.0f}, b1 = {0.0f};
  if (bias) {
    memcpy(&b0, bias, sizeof b0);
    memcpy(&b1, bias + MM_VEC, sizeof b1);
  }
  vec8_t a00 = b0, a01 = b1, a10 = b0, a11 = b1, a20 = b0, a21 = b1, a30 = b0, a31 = b1;
  const float *x1 = x + ldx, *x2 = x1 + ldx, *x3 = x2 + ldx;
  for (size_t i = 0; i < in; i++) {
    vec8_t w0, w1;
    memcpy(&w0, w + i * ldw, sizeof w0);
    memcpy(&w1, w + i * ldw + MM_VEC, sizeof w1);
    const float r0 = x[i], r1 = x1[i], r2 = x2[i], r3 = x3[i];
    a00 += r0 * w0;
    a01 += r0 * w1;
    a10 += r1 * w0;
    a11 += r1 * w1;
    a20 += r2 * w0;
    a21 += r2 * w1;
    a30 += r3 * w0;
    a31 += r3 * w1;
  }
  const vec8_t acc[MM_ROWS][2] = {{a00, a01}, {a10, a11}, {a20, a21}, {a30, a31}};
  for (size_t r = 0; r < MM_ROWS; r++) memcpy(y + r * ldy, acc[r], sizeof acc[r]);
}

/* Edge blocks (fewer rows or columns): the same sums in the same order, vectorised over the columns. */
static void mm_block_edge(const float *x, size_t ldx, size_t rows, size_t in, const float *w, size_t ldw,
                          size_t cols, const float *bias, float *y, size_t ldy) {
  float acc[MM_ROWS][MM_COLS];
  for (size_t r = 0; r < rows; r++)
    for (size_t j = 0; j < cols; j++) acc[r][j] = bias ? bias[j] : 0.0f;
  for (size_t i = 0; i < in; i++) {
    const float *wr = w + i * ldw;
    for (size_t r = 0; r < rows; r++) {
      const float a = x[r * ldx + i];
      for (size_t j = 0; j < cols; j++) acc[r][j] += a * wr[j];
    }
  }
  for (size_t r = 0; r < rows; r++)
    for (size_t j = 0; j < cols; j++) y[r * ldy + j] = acc[r][j];
}

void op_matmul(const float *x, size_t ldx, size_t T, size_t in, const float *w, size_t ldw, size_t out,
               const float *bias, float *y, size_t ldy) {
  for (size_t t = 0; t < T; t += MM_ROWS) {
    const size_t rows = T - t < MM_ROWS ? T - t : MM_ROWS;
    for (size_t o0 = 0; o0 < out; o0 += MM_COLS) {
      const size_t cols = out - o0 < MM_COLS ? out - o0 : MM_COLS;
      const float *b = bias ? bias + o0 : NULL;
      if (rows == MM_ROWS && cols == MM_COLS)
        mm_block_full(x + t * ldx, ldx, in, w + o0, ldw, b, y + t * ldy + o0, ldy);
      else
        mm_block_edge(x + t * ldx, ldx, rows, in, w + o0, ldw, cols, b, y + t * ldy + o0, ldy);
    }
  }
}

void op_linear(const float *x, size_t T, const linear_t *l, float *y) {
  op_matmul(x, l->in, T, l->in, l->w, l->out, l->out, l->b, y, l->out);
}

/* exp(x) in float32 without libm, written so loops over it vectorise: x = n ln2 + r, |r| <= ln2/2 (Cody-Waite
 * split of ln2), e^r by its degree-6 Taylor polynomial (truncation < 2e-8 relative on that interval), times 2^n
 * built in the exponent bits. Inputs are clamped to [-87, 88] (results 1.6e-38 .. 1.7e38). ~2 ulp. */
static inline float exp_f32(float x) {
  /* clamp as arithmetic on the comparison results: GCC vectorises this, not a ternary (NaN rules) */
  const float below = (float)(x < -87.0f), above = (float)(x > 88.0f);
  x = x + below * (-87.0f - x) + above * (88.0f - x);
  /* n = round(x / ln2) by adding 1.5 * 2^23: the integer lands in the low mantissa bits, read as bits (no
   * float -> int conversion, which would be undefined for a NaN that made it this far) */
  const float shifted = x * 1.44269504f + 12582912.0f;
  const float n = shifted - 12582912.0f;
  const float r = (x - n * 0.693145751953125f) - n * 1.428606765330187e-6f;
  float p = 1.0f / 720.0f;
  p = p * r + 1.0f / 120.0f;
  p = p * r + 1.0f / 24.0f;
  p = p * r + 1.0f / 6.0f;
  p = p * r + 0.5f;
  p = p * r + 1.0f;
  p = p * r + 1.0f;
  uint32_t bits;
  memcpy(&bits, &shifted, sizeof bits);
  bits = (bits - 0x4B400000u + 127u) << 23; /* 2^n in the exponent field; unsigned, so defined for any input */
  float scale;
  memcpy(&scale, &bits, sizeof scale);
  return p * scale;
}

void op_exp(float *x, size_t n) {
  for (size_t i = 0; i < n; i++) x[i] = exp_f32(x[i]);
}

void op_layernorm(const float *x, size_t T, size_t D, const float *g, const float *b, float eps, float *y) {
  for (size_t t = 0; t < T; t++) {
    const float *r = x + t * D;
    float *o = y + t * D;
    float mean = 0.0f, var = 0.0f;
    for (size_t i = 0; i < D; i++) mean += r[i];
    mean /= (float)D;
    for (size_t i = 0; i < D; i++) var += (r[i] - mean) * (r[i] - mean);
    var /= (float)D;
    const float inv = 1.0f / sqrtf(var + eps);
    for (size_t i = 0; i < D; i++) {
      const float n = (r[i] - mean) * inv;
      o[i] = g ? n * g[i] + b[i] : n;
    }
  }
}

void op_modulate(const float *x, size_t T, size_t D, const float *shift, const float *scale, float eps, float *y) {
  op_layernorm(x, T, D, NULL, NULL, eps, y);
  for (size_t t = 0; t < T; t++)
    for (size_t i = 0; i < D; i++) y[t * D + i] = y[t * D + i] * (1.0f + scale[i]) + shift[i];
}

void op_gelu(float *x, size_t n) {
  const float c = 0.7978845608028654f; /* sqrt(2/pi) */
  for (size_t i = 0; i < n; i++) {
    /* 0.5 (1 + tanh z) = 1 / (1 + e^{-2z}): the same function with one exponential */
    const float v = x[i];
    x[i] = v / (1.0f + exp_f32(-2.0f * c * (v + 0.044715f * v * v * v)));
  }
}

void op_silu(float *x, size_t n) {
  for (size_t i = 0; i < n; i++) x[i] = x[i] / (1.0f + exp_f32(-x[i]));
}

void op_transpose(const float *x, size_t R, size_t C, float *y) {
  for (size_t r = 0; r < R; r++)
    for (size_t c = 0; c < C; c++) y[c * R + r] = x[r * C + c];
}

void op_attention(const float *q, size_t Tq, const float *kT, const float *v, size_t Tk, size_t D, size_t n_heads,
                  float *out, float *scores) {
  const size_t dh = D / n_heads;
  const float inv_sqrt = 1.0f / sqrtf((float)dh);
  for (size_t h = 0; h < n_heads; h++) {
    const size_t c0 = h * dh;
    /* scores [Tq][Tk] = q_h kT_h: the head's query columns against its rows of the transposed keys */
    op_matmul(q + c0, D, Tq, dh, kT + c0 * Tk, Tk, Tk, NULL, scores, Tk);
    for (size_t tq = 0; tq < Tq; tq++) {
      float *s = scores + tq * Tk;
      float m = -INFINITY, sum = 0.0f;
      for (size_t tk = 0; tk < Tk; tk++) {
        s[tk] *= inv_sqrt;
        m = s[tk] > m ? s[tk] : m;
      }
      for (size_t tk = 0; tk < Tk; tk++) s[tk] -= m;
      op_exp(s, Tk);
      for (size_t tk = 0; tk < Tk; tk++) sum += s[tk];
      const float inv_sum = 1.0f / sum;
      for (size_t tk = 0; tk < Tk; tk++) s[tk] *= inv_sum;
    }
    /* out_h [Tq][dh] = P V_h */
    op_matmul(scores, Tk, Tq, Tk, v + c0, D, dh, NULL, out + c0, D);
  }
}

void op_im2col2d(const float *in, size_t C, size_t H, size_t W, size_t sc, size_t sy, size_t sx, size_t k,
                 float *out) {
  const size_t oh = H / k, ow = W / k, cols = C * k * k;
  for (size_t y = 0; y < oh; y++)
    for (size_t x = 0; x < ow; x++) {
      float *row = out + (y * ow + x) * cols;
      for (size_t c = 0; c < C; c++)
        for (size_t ky = 0; ky < k; ky++)
          for (size_t kx = 0; kx < k; kx++) row[(c * k + ky) * k + kx] = in[c * sc + (y * k + ky) * sy + (x * k + kx) * sx];
    }
}

void op_im2col1d(const float *x, size_t L, size_t C, size_t k, float *out) {
  const size_t lo = (L - k) / 2 + 1;
  for (size_t t = 0; t < lo; t++)
    for (size_t c = 0; c < C; c++)
      for (size_t j = 0; j < k; j++) out[(t * C + c) * k + j] = x[(2 * t + j) * C + c];
}

void op_gated_add(float *y, const float *x, const float *g, size_t T, size_t D) {
  for (size_t t = 0; t < T; t++)
    for (size_t i = 0; i < D; i++) y[t * D + i] += g[i] * x[t * D + i];
}
