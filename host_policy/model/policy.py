"""The TAO-Force policy pi_{theta,phi}(o_t, l, s_t, F^ext_t) -> (a_{t:t+K}, F^d_{t:t+K}, p^c_t) (paper eq. 3).

theta: the frozen backbone. phi: force encoders, fusion, DiT decoder, heads. Shapes (B = batch):
  images [B, n_cams, C, H, W] in [0, 1]; text [B, text_len] int64; wrench [B, 6] (current F^ext_t, force [N] then
  torque [Nm]); wrench_hist [B, H, 6] (oldest first, the last row is F^ext_t); state [B, state_dim].
Outputs: actions [B, K, act_dim], forces [B, K, 6], p_contact [B]. Normalisation of inputs/outputs belongs to the
data pipeline (pre/post-processors), not to the model.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from .backbone import Backbone, SmallVLBackbone
from .config import PolicyConfig
from .dit import DiT
from .fusion import FUSIONS, ContactHead
from .noise import chunk_noise

OBS_KEYS = ("images", "text", "wrench", "wrench_hist", "state")


class TaoForcePolicy(nn.Module):
    def __init__(self, cfg: PolicyConfig, backbone: Backbone | None = None,
                 lambda_force: float = 1.0, lambda_contact: float = 0.1):
        super().__init__()
        self.cfg = cfg
        self.backbone = backbone if backbone is not None else SmallVLBackbone(cfg)
        if self.backbone.d_model != cfg.d_model:
            raise ValueError(f"backbone width {self.backbone.d_model} != d_model {cfg.d_model}")
        self.fusion = FUSIONS[cfg.variant](cfg)
        self.contact_head = ContactHead(cfg)
        self.dit = DiT(cfg)
        self.lambda_force, self.lambda_contact = lambda_force, lambda_contact  # paper eq. 8
        self.freeze_backbone()

    def freeze_backbone(self, frozen: bool = True) -> None:
        """theta stays as pretrained: no gradients, and eval mode so nothing in it drifts. frozen=False: the base
        policy's own training (stage 1), where the backbone is what is being learned."""
        for p in self.backbone.parameters():
            p.requires_grad_(not frozen)
        self.backbone.eval()

    def train(self, mode: bool = True):
        super().train(mode)
        self.backbone.eval()  # no dropout / batch statistics in it: eval and train mode compute the same
        return self

    def encode(self, obs: dict, keep: dict | None = None, z: torch.Tensor | None = None):
        """z_vl, the DiT's per-chunk preparation, the DePost extra token and the contact logit.
        keep: force-attentive modality dropout masks (training only), {"visual": [B, n_image_tokens],
        "state": [B, state_dim]} of 0/1, multiplied into the image tokens of z_vl and into s_t (both where the
        DiT and the force encoders read it). z: precomputed backbone tokens (the frozen backbone's cache)."""
        if z is None:
            z = self.backbone(obs["images"], obs["text"])
        state = obs["state"]
        if keep is not None:
            n_img = self.backbone.n_image_tokens
            z = torch.cat([z[:, :n_img] * keep["visual"][:, :, None], z[:, n_img:]], dim=1)
            state = state * keep["state"]
        ctx, extra, contact_tokens = self.fusion(z, obs["wrench"], obs["wrench_hist"], state)
        return z, self.dit.prepare(ctx, state), extra, self.contact_head(contact_tokens)

    @torch.no_grad()
    def predict_chunk(self, obs: dict, seeds: int | Sequence[int]) -> dict:
        """Flow-matching sampling: N Euler steps from the noise of `seeds` (one per batch element, noise.py)."""
        cfg = self.cfg
        b = obs["state"].shape[0]
        seeds = [seeds] if isinstance(seeds, int) else list(seeds)
        if len(seeds) != b:
            raise ValueError(f"{len(seeds)} seeds for a batch of {b}")
        noise = [chunk_noise(s, cfg.chunk_k, cfg.act_dim, cfg.wrench_dim) for s in seeds]
        dev = obs["state"].device
        x_a = torch.from_numpy(np.stack([n[0] for n in noise])).to(dev)
        x_f = torch.from_numpy(np.stack([n[1] for n in noise])).to(dev)
        _, prep, extra, logit = self.encode(obs)
        dt = torch.tensor(1.0 / cfg.flow_steps, dtype=torch.float32, device=dev)
        for i in range(cfg.flow_steps):
            tau = torch.full((b,), i / cfg.flow_steps, dtype=torch.float32, device=dev)
            v_a, v_f = self.dit.velocity(x_a, x_f, tau, prep, extra)
            x_a, x_f = x_a + dt * v_a, x_f + dt * v_f
        return {"actions": x_a, "forces": x_f, "p_contact": torch.sigmoid(logit)}

    def loss_terms(self, batch: dict, generator: torch.Generator | None = None, keep: dict | None = None,
                   z: torch.Tensor | None = None) -> dict:
        """Per-sample terms of the training objective (paper eqs. 5-8), each [B]: "act" (action flow matching,
        eq. 5), "force" (force flow matching on the contact-causal target c_t F*, eqs. 4 and 6), "contact" (BCE,
        eq. 7 before the mean) and the contact "logit". batch = obs + actions [B,K,act_dim], forces [B,K,6]
        (raw F*), contact [B] in {0, 1}. tau ~ U[0, 1) and the noise come from `generator`."""
        b = batch["state"].shape[0]
        dev = batch["state"].device
        _, prep, extra, logit = self.encode(batch, keep, z)
        c = batch["contact"].to(torch.float32)
        x1_a = batch["actions"]
        x1_f = contact_causal_target(batch["forces"], c)
        tau = _draw(torch.rand, (b,), generator, dev)
        n_a, n_f = _draw(torch.randn, x1_a.shape, generator, dev), _draw(torch.randn, x1_f.shape, generator, dev)
        t = tau[:, None, None]
        v_a, v_f = self.dit.velocity((1 - t) * n_a + t * x1_a, (1 - t) * n_f + t * x1_f, tau, prep, extra)
        return {"act": ((v_a - (x1_a - n_a)) ** 2).mean(dim=(1, 2)),
                "force": ((v_f - (x1_f - n_f)) ** 2).mean(dim=(1, 2)),
                "contact": F.binary_cross_entropy_with_logits(logit, c, reduction="none"),
                "logit": logit}

    def forward(self, batch: dict, generator: torch.Generator | None = None,
                keep: dict | None = None, z: torch.Tensor | None = None) -> tuple[torch.Tensor, dict]:
        """The composite loss L = L_act + lambda_force L_force + lambda_contact L_contact (eq. 8) and its parts
        (batch means, detached). A term whose lambda is 0 is not added (its head is not trained)."""
        terms = self.loss_terms(batch, generator, keep, z)
        parts = {k: terms[k].mean() for k in ("act", "force", "contact")}
        loss = parts["act"]
        if self.lambda_force:
            loss = loss + self.lambda_force * parts["force"]
        if self.lambda_contact:
            loss = loss + self.lambda_contact * parts["contact"]
        return loss, {k: v.detach() for k, v in parts.items()}


def contact_causal_target(forces: torch.Tensor, contact: torch.Tensor) -> torch.Tensor:
    """The force chunk's training target c_t F*_{t:t+K} (paper eq. 4): the recorded wrench chunk F* [B, K, 6]
    where the frame is in task-relevant contact (c_t = 1), exactly zero where it is not (c_t = 0), so force is
    never predicted ahead of the contact evidence."""
    return torch.where(contact.to(torch.bool)[:, None, None], forces, torch.zeros_like(forces))


def _draw(fn, shape, generator: torch.Generator | None, dev) -> torch.Tensor:
    """Random draws on the generator's own device (a CPU generator gives the same numbers for any model device)."""
    return fn(shape, generator=generator, device=generator.device if generator is not None else dev).to(dev)


def batch_obs(obs: dict) -> dict:
    """One arm's numpy observation (no batch axis) -> a batch-1 torch observation."""
    out = {}
    for k in OBS_KEYS:
        a = np.asarray(obs[k])
        out[k] = torch.from_numpy(a.astype(np.int64 if k == "text" else np.float32))[None]
    return out


class Runner:
    """Chunk inference through either backend with one switch: backend="torch" or "c" (the C twin, via cffi).
    predict(obs, seed) takes one arm's numpy observation and returns numpy actions [K, act_dim],
    forces [K, 6] and p_contact (float). Call refresh() after the weights change."""

    def __init__(self, policy: TaoForcePolicy, backend: str = "torch"):
        if backend not in ("torch", "c"):
            raise ValueError(f"backend must be 'torch' or 'c', got {backend!r}")
        self.policy, self.backend, self.engine = policy, backend, None
        self.refresh()

    def refresh(self) -> None:
        if self.backend == "c":
            from .c_backend import Engine
            from .weights import to_bytes
            self.engine = Engine(to_bytes(self.policy))

    def predict(self, obs: dict, seed: int) -> dict:
        if self.backend == "c":
            return self.engine.run(obs, seed)
        self.policy.eval()
        out = self.policy.predict_chunk(batch_obs(obs), seed)
        return {"actions": out["actions"][0].numpy(), "forces": out["forces"][0].numpy(),
                "p_contact": float(out["p_contact"][0])}
