"""Transformer building blocks shared by the backbone, the fusions and the DiT decoder.

Each op here has a C twin in cengine/src/ops.c written to the same formula (so the two agree to float32 rounding):
tanh-GELU, LayerNorm with biased variance, softmax attention with 1/sqrt(d_head) scaling.
"""
from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

LN_EPS = 1e-5  # affine LayerNorms (backbone, fusion, context norm), torch's default
ADALN_EPS = 1e-6  # non-affine LayerNorms under adaLN modulation (DiT, Peebles & Xie 2023)


def gelu(x: torch.Tensor) -> torch.Tensor:
    return F.gelu(x, approximate="tanh")


class Attention(nn.Module):
    """Multi-head attention, queries from x [B, Tq, D], keys/values from kv [B, Tk, D]."""

    def __init__(self, d: int, n_heads: int):
        super().__init__()
        self.n_heads, self.d_head = n_heads, d // n_heads
        self.q, self.k, self.v, self.o = (nn.Linear(d, d) for _ in range(4))

    def kv(self, ctx: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Keys and values of a context, split into heads [B, h, Tk, dh] (computed once per chunk for cross-attn)."""
        return self._heads(self.k(ctx)), self._heads(self.v(ctx))

    def _heads(self, x: torch.Tensor) -> torch.Tensor:
        b, t, _ = x.shape
        return x.view(b, t, self.n_heads, self.d_head).transpose(1, 2)

    def attend(self, x: torch.Tensor, k: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
        q = self._heads(self.q(x))
        w = torch.softmax(q @ k.transpose(-1, -2) / math.sqrt(self.d_head), dim=-1)  # [B, h, Tq, Tk]
        y = (w @ v).transpose(1, 2).reshape(x.shape)
        return self.o(y)

    def forward(self, x: torch.Tensor, kv: torch.Tensor | None = None) -> torch.Tensor:
        k, v = self.kv(x if kv is None else kv)
        return self.attend(x, k, v)


class MLP(nn.Module):
    def __init__(self, d: int, d_ff: int):
        super().__init__()
        self.fc1, self.fc2 = nn.Linear(d, d_ff), nn.Linear(d_ff, d)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.fc2(gelu(self.fc1(x)))


class EncoderBlock(nn.Module):
    """Pre-LN transformer encoder block: x += Attn(LN(x)); x += MLP(LN(x))."""

    def __init__(self, d: int, n_heads: int, d_ff: int):
        super().__init__()
        self.ln1, self.attn = nn.LayerNorm(d, eps=LN_EPS), Attention(d, n_heads)
        self.ln2, self.mlp = nn.LayerNorm(d, eps=LN_EPS), MLP(d, d_ff)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x + self.attn(self.ln1(x))
        return x + self.mlp(self.ln2(x))


def timestep_embedding(tau: torch.Tensor, d: int) -> torch.Tensor:
    """Sinusoidal embedding of flow time tau [B] in [0, 1] -> [B, d]: [cos(1000 tau w_i), sin(1000 tau w_i)],
    w_i = 10000^(-i / (d/2)). Frequencies and cos/sin in float64, arguments in float32, so C matches bit for bit."""
    half = d // 2
    freqs = torch.exp(-math.log(10000.0) * torch.arange(half, dtype=torch.float64) / half).to(torch.float32)
    args = (tau.to(torch.float32) * 1000.0)[:, None] * freqs[None, :]
    a = args.to(torch.float64)
    return torch.cat([torch.cos(a), torch.sin(a)], dim=-1).to(torch.float32)
