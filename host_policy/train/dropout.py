"""Force-attentive modality dropout (paper Sec. IV-C, "force-attentive training"): inside force-critical segments
(the dataset's force_critical = 1: contact onsets, load changes) the visual and proprioceptive features are
partially masked, so the policy cannot explain those frames from vision and joint state alone and has to read the
force. Outside them nothing is masked.

Per sample b with force_critical_b = 1, with probability apply_prob:
  each image token of z_vl (the backbone's visual features; the instruction tokens are kept) is zeroed with
  probability visual_rate, and each dimension of the normalised state s_t (0 = the training mean) with
  probability state_rate — independently. Masks are 0/1 floats (TaoForcePolicy.encode multiplies them in).
The same number of random draws is made whatever the batch holds, so the draws of a step depend only on its
generator (resume reproduces them).
"""
from __future__ import annotations

import torch

from .config import DropoutConfig


def modality_masks(force_critical: torch.Tensor, n_image_tokens: int, state_dim: int, cfg: DropoutConfig,
                   generator: torch.Generator | None = None) -> dict | None:
    """force_critical [B] in {0, 1} -> {"visual": [B, n_image_tokens], "state": [B, state_dim]} keep-masks, or None
    when this configuration never masks anything."""
    if cfg.apply_prob == 0.0 or (cfg.visual_rate == 0.0 and cfg.state_rate == 0.0):
        return None
    b = force_critical.shape[0]
    apply = (force_critical.detach().cpu() > 0.5) & (torch.rand(b, generator=generator) < cfg.apply_prob)
    drop_v = torch.rand(b, n_image_tokens, generator=generator) < cfg.visual_rate
    drop_s = torch.rand(b, state_dim, generator=generator) < cfg.state_rate
    dev = force_critical.device
    return {"visual": (~(apply[:, None] & drop_v)).to(torch.float32).to(dev),
            "state": (~(apply[:, None] & drop_s)).to(torch.float32).to(dev)}
