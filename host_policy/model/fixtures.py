"""Random-weight policies and observations for tests and for the C engine's ctest fixtures.

`python -m host_policy.model.fixtures OUT_DIR` writes OUT_DIR/tiny/<variant>.taow for the tiny configuration of
every fusion and OUT_DIR/default_ffilm.taow at the default sizes (for the C benchmark). CMake runs it at build time,
so the C tests read files made by the real writer; nothing generated is committed.
"""
from __future__ import annotations

import os
import sys

import numpy as np
import torch

from .config import Fusion, PolicyConfig, tiny_config
from .policy import TaoForcePolicy
from .weights import save


@torch.no_grad()
def randomize_weights(policy: TaoForcePolicy, seed: int) -> TaoForcePolicy:
    """Replace every parameter (zero-initialised ones included) by random values of a sane scale: weights
    N(0, 1/fan_in) keep activations O(1) through the depth, biases N(0, 0.1^2), LayerNorm gains 1 + N(0, 0.1^2).
    With zero-initialised layers left as they are the network would be trivially input-independent."""
    g = torch.Generator().manual_seed(seed)
    for name, p in policy.named_parameters():
        if p.ndim >= 2:
            fan_in = p[0].numel() if "pos" not in name and "emb" not in name else 1
            p.copy_(torch.randn(p.shape, generator=g) / np.sqrt(fan_in) * (0.3 if fan_in == 1 else 1.0))
        elif name.endswith("ln1.weight") or name.endswith("ln2.weight") or "norm" in name or "ln_out" in name:
            p.copy_(1.0 + 0.1 * torch.randn(p.shape, generator=g))
        else:
            p.copy_(0.1 * torch.randn(p.shape, generator=g))
    return policy


def random_obs(cfg: PolicyConfig, seed: int) -> dict:
    """One arm's observation with every field exercised: images in [0, 1], wrench of a few N / Nm."""
    r = np.random.default_rng(seed)
    return {
        "images": r.random((cfg.n_cams, cfg.img_c, cfg.img_h, cfg.img_w), dtype=np.float32),
        "text": r.integers(0, cfg.vocab, cfg.text_len).astype(np.int64),
        "wrench": r.normal(0.0, 1.0, cfg.wrench_dim).astype(np.float32),
        "wrench_hist": r.normal(0.0, 1.0, (cfg.hist_h, cfg.wrench_dim)).astype(np.float32),
        "state": r.normal(0.0, 1.0, cfg.state_dim).astype(np.float32),
    }


def main(out_dir: str) -> None:
    os.makedirs(os.path.join(out_dir, "tiny"), exist_ok=True)
    torch.manual_seed(0)
    for v in Fusion:
        pol = randomize_weights(TaoForcePolicy(tiny_config(v)), seed=int(v) + 1)
        save(pol, os.path.join(out_dir, "tiny", f"{v.name.lower()}.taow"))
    # the default sizes, for the C benchmark
    save(randomize_weights(TaoForcePolicy(PolicyConfig()), seed=1), os.path.join(out_dir, "default_ffilm.taow"))


if __name__ == "__main__":
    main(sys.argv[1])
