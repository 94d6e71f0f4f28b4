"""F-FiLM (paper Sec. IV-B): identity at initialisation, force-dependent after training; the backbone stays frozen."""
import numpy as np
import torch

from host_policy.model import Fusion, TaoForcePolicy, batch_obs, tiny_config
from host_policy.model.fixtures import random_obs


def _batch(cfg, n, seed):
    obs = [random_obs(cfg, seed + i) for i in range(n)]
    b = {k: torch.cat([batch_obs(o)[k] for o in obs]) for k in obs[0]}
    g = torch.Generator().manual_seed(seed)
    b["actions"] = torch.randn(n, cfg.chunk_k, cfg.act_dim, generator=g)
    b["forces"] = torch.randn(n, cfg.chunk_k, cfg.wrench_dim, generator=g)
    # contact exactly when the measured normal force is large: a loss that only force can explain
    b["contact"] = (b["wrench"][:, 2] > 0).to(torch.float32)
    return b


def _modulated(pol, b):
    with torch.no_grad():
        z = pol.backbone(b["images"], b["text"])
        zt, _, _ = pol.fusion(z, b["wrench"], b["wrench_hist"], b["state"])
    return z, zt


def test_ffilm_is_exactly_the_identity_at_init():
    torch.manual_seed(0)
    pol = TaoForcePolicy(tiny_config(Fusion.FFILM))
    z, zt = _modulated(pol, _batch(pol.cfg, 4, 1))
    assert torch.equal(z, zt)  # bit for bit: dgamma = beta = 0 exactly, (1 + 0) z + 0 == z in IEEE arithmetic


def test_one_optimizer_step_on_a_force_dependent_loss_makes_ffilm_modulate():
    torch.manual_seed(0)
    pol = TaoForcePolicy(tiny_config(Fusion.FFILM)).train()
    b = _batch(pol.cfg, 8, 2)
    backbone_before = {k: v.clone() for k, v in pol.backbone.state_dict().items()}
    opt = torch.optim.AdamW([p for p in pol.parameters() if p.requires_grad], lr=1e-3)
    loss, parts = pol(b, generator=torch.Generator().manual_seed(3))
    assert np.isfinite(loss.item()) and set(parts) == {"act", "force", "contact"}
    opt.zero_grad()
    loss.backward()
    opt.step()
    z, zt = _modulated(pol, b)
    assert not torch.equal(z, zt)
    # the modulation depends on the force: two samples that differ only in force get different (dgamma, beta)
    other = dict(b, wrench=b["wrench"] + 3.0, wrench_hist=b["wrench_hist"] + 3.0)
    _, zt2 = _modulated(pol, other)
    assert float((zt - zt2).abs().max()) > 1e-6
    # theta stays as pretrained: frozen, untouched by the step
    for k, v in pol.backbone.state_dict().items():
        assert torch.equal(v, backbone_before[k]), k
    assert all(not p.requires_grad for p in pol.backbone.parameters())


def test_no_force_variant_ignores_force_and_the_backbone_is_shared_code():
    torch.manual_seed(0)
    pol = TaoForcePolicy(tiny_config(Fusion.NOFORCE))
    b = _batch(pol.cfg, 2, 5)
    z, ctx = _modulated(pol, b)
    assert torch.equal(z, ctx)
