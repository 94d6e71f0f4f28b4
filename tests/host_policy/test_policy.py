"""Properties of the torch policy: the flow-matching convention, stream coupling in the shared DiT, frozen backbone."""
import numpy as np
import torch

from host_policy.model import Fusion, TaoForcePolicy, batch_obs, tiny_config
from host_policy.model.fixtures import random_obs, randomize_weights
from host_policy.model.noise import chunk_noise


def test_euler_sampling_integrates_the_velocity_from_noise_to_data():
    """With the exact field of a straight path, v = x1 - x0 (GR00T's convention x_tau = (1 - tau) x0 + tau x1),
    N Euler steps of 1/N land on x1, up to float32 rounding of N additions (N * 2^-23 relative: < 1e-5 here)."""
    cfg = tiny_config(Fusion.FFILM)
    pol = TaoForcePolicy(cfg).eval()
    x0_a, x0_f = (torch.from_numpy(n)[None] for n in chunk_noise(11, cfg.chunk_k, cfg.act_dim, cfg.wrench_dim))
    x1_a, x1_f = torch.full_like(x0_a, 0.5), torch.full_like(x0_f, -2.0)
    pol.dit.velocity = lambda x_a, x_f, tau, prep, extra=None: (x1_a - x0_a, x1_f - x0_f)
    out = pol.predict_chunk(batch_obs(random_obs(cfg, 0)), 11)
    assert torch.allclose(out["actions"], x1_a, atol=1e-5)
    assert torch.allclose(out["forces"], x1_f, atol=1e-5)


def test_shared_self_attention_couples_the_action_and_force_streams():
    cfg = tiny_config(Fusion.FFILM)
    pol = randomize_weights(TaoForcePolicy(cfg), seed=3).eval()
    obs = batch_obs(random_obs(cfg, 1))
    with torch.no_grad():
        _, prep, extra, _ = pol.encode(obs)
        x_a = torch.randn(1, cfg.chunk_k, cfg.act_dim)
        x_f = torch.randn(1, cfg.chunk_k, cfg.wrench_dim)
        tau = torch.tensor([0.25])
        v_a, _ = pol.dit.velocity(x_a, x_f, tau, prep, extra)
        v_a2, _ = pol.dit.velocity(x_a, x_f + 1.0, tau, prep, extra)  # only the force stream changes
    assert float((v_a - v_a2).abs().max()) > 1e-4


def test_the_dit_ignores_the_context_at_init():
    """adaLN-Zero: every block's gates are 0 at init, so the velocity is the heads applied to the input tokens and
    does not depend on the observation; after randomisation it does."""
    cfg = tiny_config(Fusion.FFILM)
    pol = TaoForcePolicy(cfg).eval()
    x_a, x_f, tau = torch.randn(1, cfg.chunk_k, cfg.act_dim), torch.randn(1, cfg.chunk_k, 6), torch.tensor([0.5])

    def v(obs_seed):
        with torch.no_grad():
            _, prep, extra, _ = pol.encode(batch_obs(random_obs(cfg, obs_seed)))
            return pol.dit.velocity(x_a, x_f, tau, prep, extra)[0]

    assert torch.equal(v(1), v(2))
    randomize_weights(pol, seed=9)
    assert not torch.equal(v(1), v(2))
