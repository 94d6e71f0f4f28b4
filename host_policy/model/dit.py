"""The shared DiT decoder d^dit (paper Sec. IV-B) with separate noised action and force token streams.

Sequence: [K action tokens | K force tokens | (DePost: 1 force-history token)]. Every block (Peebles & Xie 2023,
adaLN-Zero, with a cross-attention sub-layer as in GR00T's action head):
    (sh_i, sc_i, g_i) for i = 1..3  = Linear(SiLU(c)),   c = MLP(sinusoid(tau)) + Linear(s_t)
    x += g_1 * SelfAttn(LN(x) (1 + sc_1) + sh_1)              -- both streams attend to each other
    x += g_2 * CrossAttn(LN(x) (1 + sc_2) + sh_2, LN_ctx(ctx)) -- to the (force-modulated) VL tokens
    x += g_3 * MLP(LN(x) (1 + sc_3) + sh_3)
then a final adaLN and two heads q^a, q^f giving the velocity fields v^a [B, K, act_dim], v^f [B, K, wrench_dim].
Flow matching (GR00T convention): x(tau) = (1 - tau) noise + tau x1, target v = x1 - noise, sampling by N Euler
steps x += v / N from tau = 0.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .config import PolicyConfig
from .layers import ADALN_EPS, LN_EPS, MLP, Attention, timestep_embedding


def _modulate(x: torch.Tensor, shift: torch.Tensor, scale: torch.Tensor) -> torch.Tensor:
    return F.layer_norm(x, x.shape[-1:], eps=ADALN_EPS) * (1.0 + scale[:, None, :]) + shift[:, None, :]


class DiTBlock(nn.Module):
    def __init__(self, d: int, n_heads: int, d_ff: int):
        super().__init__()
        self.ada = nn.Linear(d, 9 * d)
        nn.init.zeros_(self.ada.weight)  # adaLN-Zero: every block starts as the identity
        nn.init.zeros_(self.ada.bias)
        self.self_attn, self.cross_attn, self.mlp = Attention(d, n_heads), Attention(d, n_heads), MLP(d, d_ff)

    def forward(self, x, c_act, ctx_kv):
        m = self.ada(c_act).chunk(9, dim=-1)
        x = x + m[2][:, None, :] * self.self_attn(_modulate(x, m[0], m[1]))
        x = x + m[5][:, None, :] * self.cross_attn.attend(_modulate(x, m[3], m[4]), *ctx_kv)
        return x + m[8][:, None, :] * self.mlp(_modulate(x, m[6], m[7]))


class DiT(nn.Module):
    def __init__(self, cfg: PolicyConfig):
        super().__init__()
        d, k = cfg.d_model, cfg.chunk_k
        self.cfg = cfg
        self.t_fc1, self.t_fc2 = nn.Linear(d, d), nn.Linear(d, d)
        self.state_in = nn.Linear(cfg.state_dim, d)
        self.in_a, self.in_f = nn.Linear(cfg.act_dim, d), nn.Linear(cfg.wrench_dim, d)
        self.pos_a = nn.Parameter(torch.randn(k, d) * 0.02)
        self.pos_f = nn.Parameter(torch.randn(k, d) * 0.02)
        self.ctx_norm = nn.LayerNorm(d, eps=LN_EPS)
        self.blocks = nn.ModuleList(DiTBlock(d, cfg.n_heads, cfg.d_ff) for _ in range(cfg.dit_layers))
        self.final_ada = nn.Linear(d, 2 * d)
        nn.init.zeros_(self.final_ada.weight)
        nn.init.zeros_(self.final_ada.bias)
        self.head_a, self.head_f = nn.Linear(d, cfg.act_dim), nn.Linear(d, cfg.wrench_dim)

    def prepare(self, ctx: torch.Tensor, state: torch.Tensor) -> dict:
        """Everything that does not change over the flow steps of one chunk: cross-attention K/V, state embedding."""
        ctx_n = self.ctx_norm(ctx)
        return {"kv": [blk.cross_attn.kv(ctx_n) for blk in self.blocks], "s_emb": self.state_in(state)}

    def velocity(self, x_a, x_f, tau, prep, extra=None):
        """v^a, v^f at flow time tau [B] for noised chunks x_a [B, K, act_dim], x_f [B, K, wrench_dim]."""
        k = self.cfg.chunk_k
        c = self.t_fc2(F.silu(self.t_fc1(timestep_embedding(tau, self.cfg.d_model)))) + prep["s_emb"]
        c_act = F.silu(c)
        toks = [self.in_a(x_a) + self.pos_a, self.in_f(x_f) + self.pos_f]
        if extra is not None:
            toks.append(extra)
        x = torch.cat(toks, dim=1)
        for blk, kv in zip(self.blocks, prep["kv"]):
            x = blk(x, c_act, kv)
        shift, scale = self.final_ada(c_act).chunk(2, dim=-1)
        x = _modulate(x, shift, scale)
        return self.head_a(x[:, :k]), self.head_f(x[:, k:2 * k])
