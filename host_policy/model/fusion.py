"""Force fusions of the paper's Table I. Each maps the frozen backbone tokens z_vl and the force/state inputs to
  ctx      [B, Tc, D]  the tokens the DiT cross-attends to,
  extra    [B, 1, D] or None, a token appended to the DiT's own sequence (DePost only),
  contact  [B, Tc', D] the tokens the contact head d^c pools (paper: d^c(z~_vl)).

- FFiLM (TAO-Force, paper Sec. IV-B): e_t = [g^cur, g^hist, g^state] -> h^film -> (dgamma, beta);
  z~ = (1 + dgamma) * z + beta, broadcast over tokens. The last layer of h^film is zero-initialised, so at init
  z~ == z bit for bit and the pretrained representation is untouched.
- DePost (TA-VLA, Zhang et al. 2025, "decoder, post"): force enters the decoder, not the encoder; the whole wrench
  history is summarised into a single token (1D-CNN) and placed after the action/force tokens of the DiT
  sequence; the VL context is left as it is.
- FVLMoE (ForceVLA, Yu et al. 2026): the force/state tokens are concatenated with the VL tokens and fused by one
  transformer block whose feed-forward part is a sparse mixture of experts (softmax gate, top-k experts per token,
  weights renormalised over the chosen k); the fused sequence is the DiT's context.
- NoForce: the plain VLA baseline; ctx = z, force is never read.
"""
from __future__ import annotations

import torch
from torch import nn

from .config import Fusion, PolicyConfig
from .encoders import ForceEncoders, HistoryCNN
from .layers import LN_EPS, MLP, Attention


class NoForce(nn.Module):
    def __init__(self, cfg: PolicyConfig):
        super().__init__()

    def forward(self, z, wrench, wrench_hist, state):
        return z, None, z


class FFiLM(nn.Module):
    def __init__(self, cfg: PolicyConfig):
        super().__init__()
        d = cfg.d_model
        self.enc = ForceEncoders(cfg)
        self.fc1, self.fc2 = nn.Linear(3 * d, d), nn.Linear(d, 2 * d)
        nn.init.zeros_(self.fc2.weight)  # identity at init: dgamma = beta = 0 exactly
        nn.init.zeros_(self.fc2.bias)

    def modulation(self, wrench, wrench_hist, state) -> tuple[torch.Tensor, torch.Tensor]:
        e = self.enc(wrench, wrench_hist, state).flatten(1)  # [B, 3D]
        dgamma, beta = self.fc2(torch.nn.functional.silu(self.fc1(e))).chunk(2, dim=-1)
        return dgamma, beta  # [B, D] each

    def forward(self, z, wrench, wrench_hist, state):
        dgamma, beta = self.modulation(wrench, wrench_hist, state)
        zt = (1.0 + dgamma[:, None, :]) * z + beta[:, None, :]
        return zt, None, zt


class DePost(nn.Module):
    def __init__(self, cfg: PolicyConfig):
        super().__init__()
        self.hist = HistoryCNN(cfg)

    def forward(self, z, wrench, wrench_hist, state):
        tok = self.hist(wrench_hist)[:, None, :]  # [B, 1, D]
        return z, tok, torch.cat([z, tok], dim=1)


class MoE(nn.Module):
    """Sparse mixture of MLP experts: y = sum_{e in topk(p)} p_e / sum_topk(p) * expert_e(x), p = softmax(gate(x))."""

    def __init__(self, cfg: PolicyConfig):
        super().__init__()
        self.top_k = cfg.top_k
        self.gate = nn.Linear(cfg.d_model, cfg.n_experts)
        self.experts = nn.ModuleList(MLP(cfg.d_model, cfg.d_ff) for _ in range(cfg.n_experts))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        p = torch.softmax(self.gate(x), dim=-1)  # [B, T, E]
        top_p, top_i = torch.topk(p, self.top_k, dim=-1)
        w = torch.zeros_like(p).scatter(-1, top_i, top_p / top_p.sum(-1, keepdim=True))
        # Dense evaluation is exact here (unchosen experts get weight 0) and cheap at these sizes.
        y = torch.stack([e(x) for e in self.experts], dim=-2)  # [B, T, E, D]
        return (w[..., None] * y).sum(-2)


class FVLMoE(nn.Module):
    def __init__(self, cfg: PolicyConfig):
        super().__init__()
        d = cfg.d_model
        self.enc = ForceEncoders(cfg)
        self.ln1, self.attn = nn.LayerNorm(d, eps=LN_EPS), Attention(d, cfg.n_heads)
        self.ln2, self.moe = nn.LayerNorm(d, eps=LN_EPS), MoE(cfg)

    def forward(self, z, wrench, wrench_hist, state):
        x = torch.cat([z, self.enc(wrench, wrench_hist, state)], dim=1)  # [B, T_vl + 3, D]
        x = x + self.attn(self.ln1(x))
        x = x + self.moe(self.ln2(x))
        return x, None, x


FUSIONS = {Fusion.NOFORCE: NoForce, Fusion.FFILM: FFiLM, Fusion.DEPOST: DePost, Fusion.FVLMOE: FVLMoE}


class ContactHead(nn.Module):
    """d^c: mean over tokens -> Linear -> SiLU -> Linear -> logit of p^c (sigmoid applied by the caller)."""

    def __init__(self, cfg: PolicyConfig):
        super().__init__()
        self.fc1, self.fc2 = nn.Linear(cfg.d_model, cfg.d_model), nn.Linear(cfg.d_model, 1)

    def forward(self, tokens: torch.Tensor) -> torch.Tensor:
        return self.fc2(torch.nn.functional.silu(self.fc1(tokens.mean(dim=1))))[:, 0]  # [B]
