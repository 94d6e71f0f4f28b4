"""Force and state encoders of the paper's e_t (Sec. IV-B): g^cur and g^state are MLPs, g^hist a lightweight 1D-CNN
over the last H wrench samples. Each yields one conditioning token of width d_model."""
from __future__ import annotations

import torch
from torch import nn

from .config import PolicyConfig
from .layers import gelu


class TokenMLP(nn.Module):
    """Linear -> SiLU -> Linear: one vector -> one token."""

    def __init__(self, d_in: int, d: int):
        super().__init__()
        self.fc1, self.fc2 = nn.Linear(d_in, d), nn.Linear(d, d)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.fc2(torch.nn.functional.silu(self.fc1(x)))


class HistoryCNN(nn.Module):
    """g^hist: wrench history [B, H, 6] -> two stride-2 conv1d + GELU -> mean over time -> Linear -> [B, D]."""

    def __init__(self, cfg: PolicyConfig):
        super().__init__()
        self.conv1 = nn.Conv1d(cfg.wrench_dim, cfg.hist_ch, cfg.hist_k, stride=2)
        self.conv2 = nn.Conv1d(cfg.hist_ch, cfg.hist_ch, cfg.hist_k, stride=2)
        self.proj = nn.Linear(cfg.hist_ch, cfg.d_model)

    def forward(self, hist: torch.Tensor) -> torch.Tensor:
        x = gelu(self.conv2(gelu(self.conv1(hist.transpose(1, 2)))))  # [B, ch, L2]
        return self.proj(x.mean(dim=2))


class ForceEncoders(nn.Module):
    """e_t = [g^cur(F_t), g^hist(F_{t-H:t}), g^state(s_t)] -> [B, 3, D]."""

    def __init__(self, cfg: PolicyConfig):
        super().__init__()
        self.cur = TokenMLP(cfg.wrench_dim, cfg.d_model)
        self.hist = HistoryCNN(cfg)
        self.state = TokenMLP(cfg.state_dim, cfg.d_model)

    def forward(self, wrench: torch.Tensor, wrench_hist: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        return torch.stack([self.cur(wrench), self.hist(wrench_hist), self.state(state)], dim=1)
