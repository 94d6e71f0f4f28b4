"""An untrained policy bundle (random weights of a fixed seed, the normalisation statistics of a synthetic
demonstration set), exported by the training side's own export (host_policy.train.export): what the policy
node's tests and its latency bench run when no trained weights are at hand. It exercises every path of the
node (observation, both backends, chunks in the loop) and behaves like nothing in particular.

    python -m host_policy.runtime.untrained OUT_DIR [--size tiny|default] [--seed 0]   -> OUT_DIR/untrained.taow
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import types

import numpy as np

# The test network: the training's tiny preset (host_policy/train/configs/presets/tiny.toml) but the default
# chunk K = 16 (0.53 s at 30 Hz: a chunk outlasts the 0.2 s between chunks, as the trained policy's does).
TINY = dict(img_h=16, img_w=16, conv1_ch=4, conv1_k=2, conv2_ch=8, conv2_k=2, conv3_k=2, text_len=8, d_model=16,
            n_heads=2, d_ff=32, dit_layers=2, hist_h=12, hist_ch=8, hist_k=3, flow_steps=2, n_experts=3, top_k=2)
JOINT_STD = 0.03  # [rad] joint std of centred statistics (centred_stats)
OUTPUT_SCALE = 0.05  # random velocity heads give chunks tens of stds off the data; scaled to about one
HIST_STRIDE = 2  # the training default (host_policy/train/configs/defaults.toml)


def synthetic_stats(seed: int = 0, frames: int = 60):
    """Normalisation statistics of one synthetic episode per task (host_policy.data.synthetic), computed as
    training computes them (Stats.compute on the training frames)."""
    from host_policy.data import schema
    from host_policy.data.normalize import Stats
    from host_policy.data.synthetic import TASKS, episode
    eps = [episode(task, seed * 100 + i, frames, (8, 8)) for i, task in enumerate(TASKS)]
    cat = {k: np.concatenate([e[k] for e in eps]) for k in (schema.STATE, schema.ACTION, schema.WRENCH, schema.CONTACT)}
    return Stats.compute(cat[schema.STATE], cat[schema.ACTION], cat[schema.WRENCH], cat[schema.CONTACT][:, 0],
                         n_episodes=len(eps))


def centred_stats(stats, q_centre, joint_std: float = JOINT_STD):
    """The statistics moved onto a scene's arm: joint mean (state and action) = q_centre [rad], joint stds
    joint_std [rad] (a synthetic set's home pose is not the scene's; an untrained network's chunk is about the
    mean +- a few stds, and inside the joint limits only around a pose the arm is in)."""
    from host_policy.data.normalize import Stats
    q = np.asarray(q_centre, np.float32)
    sm, ss, am, ast = (np.array(getattr(stats, f)) for f in ("state_mean", "state_std", "action_mean", "action_std"))
    sm[:7], am[:7], ss[:7], ast[:7] = q, q, joint_std, joint_std
    ss[7:14] = np.maximum(ss[7:14], 10 * joint_std)  # [rad/s]
    return Stats(state_mean=sm, state_std=ss, action_mean=am, action_std=ast, wrench_scale=stats.wrench_scale,
                 n_frames=stats.n_frames, n_episodes=stats.n_episodes)


def scene_q0(scene_path: str) -> list[float]:
    """The arm's start pose q0 [rad] of a scene file ([robot] q0)."""
    import tomllib
    with open(scene_path, "rb") as f:
        return list(tomllib.load(f)["robot"]["q0"])


def export_untrained(out_dir: str, size: str = "tiny", seed: int = 0, name: str = "untrained",
                     q_centre=None, variant: str = "FFILM", control: str = "force") -> str:
    """Write <out_dir>/<name>.taow, .stats.json, .manifest.json; returns the .taow path. q_centre: centre the
    joint statistics on this pose (centred_stats), e.g. scene_q0 of the scene it will run in. variant: the force
    fusion (model.config.Fusion name), control: how the HIL executes it ("force" or "position")."""
    import torch

    from host_policy.data.observation import ObservationSpec
    from host_policy.model.config import PolicyConfig
    from host_policy.model.fixtures import randomize_weights
    from host_policy.model.policy import TaoForcePolicy
    from host_policy.train.export import export_run

    from host_policy.model.config import Fusion
    cfg = PolicyConfig(**TINY, variant=Fusion[variant]) if size == "tiny" else PolicyConfig(variant=Fusion[variant])
    torch.manual_seed(seed)
    pol = randomize_weights(TaoForcePolicy(cfg), seed)
    with torch.no_grad():  # velocity heads scaled so that the chunk stays O(1) in normalised units (about the
        for head in (pol.dit.head_a, pol.dit.head_f):  # data's mean +- a std), an input-dependent stand-in
            head.weight.mul_(OUTPUT_SCALE)
            head.bias.mul_(OUTPUT_SCALE)
    os.makedirs(out_dir, exist_ok=True)
    run = types.SimpleNamespace(name=name, control=control)
    manifest = {"name": name, "untrained": True, "seed": seed, "size": size, "model": dataclasses.asdict(cfg)}
    stats = synthetic_stats(seed)
    if q_centre is not None:
        stats = centred_stats(stats, q_centre)
        manifest["q_centre"] = [float(v) for v in q_centre]
    return export_run(pol, ObservationSpec.for_policy(cfg, HIST_STRIDE), stats, run, manifest, out_dir,
                      log=lambda m: None)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m host_policy.runtime.untrained", description=__doc__.split("\n\n")[0])
    ap.add_argument("out")
    ap.add_argument("--size", choices=["tiny", "default"], default="tiny")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--name", default="untrained")
    ap.add_argument("--scene", default=None, help="centre the joint statistics on this scene's q0")
    a = ap.parse_args(argv)
    print(export_untrained(a.out, a.size, a.seed, a.name, scene_q0(a.scene) if a.scene else None))
    return 0


if __name__ == "__main__":
    sys.exit(main())
