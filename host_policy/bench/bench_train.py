"""Training-step time of every suite variant at the configured sizes, interleaved round-robin so that all variants
see the same machine load; prints p50/p99/p99.9/max per variant, the cost relative to the base, and the projected
wall time of the default suite (steps from the configs; an epoch of EPOCH_FRAMES frames).

    .venv/bin/python host_policy/bench/bench_train.py [--preset gpu] [--rounds 3] [--steps 5] [--threads 1]

The CPU-time columns (process time per step) are what a step costs with a core to itself: on a machine shared
with other work the wall-clock columns grow with the load, the CPU time much less. Random batches of the real
shapes; the dataset gather comes on top (TrainFrames.batch of 64 samples from the 150 k-frame cache: 11 ms of
CPU, ~4 % of a base step; more wall time while the cache file is not in the page cache). Forward + backward +
AdamW as trainer.py runs them (dropout masks included where the config has them).
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from host_policy.train import config as C
from host_policy.train.dropout import modality_masks
from host_policy.train.suite import SUITE
from host_policy.train.trainer import build_policy

EPOCH_FRAMES = 135_224  # training frames of 5 tasks x 45 episodes x ~600 frames (the budget's synthetic set)


def _batch(cfg, b, g):
    m = cfg.model
    return {"images": torch.rand(b, m.n_cams, 3, m.img_h, m.img_w, generator=g),
            "text": torch.randint(0, 256, (b, m.text_len), generator=g), "wrench": torch.randn(b, 6, generator=g),
            "wrench_hist": torch.randn(b, m.hist_h, 6, generator=g), "state": torch.randn(b, m.state_dim, generator=g),
            "actions": torch.randn(b, m.chunk_k, m.act_dim, generator=g),
            "forces": torch.randn(b, m.chunk_k, 6, generator=g),
            "contact": (torch.rand(b, generator=g) > 0.5).float(),
            "force_critical": (torch.rand(b, generator=g) > 0.8).float()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=5, help="steps per variant per round")
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args(argv)
    torch.set_num_threads(a.threads)
    cfgs = {n: C.load(n, a.preset) for n in SUITE}
    base_sd = build_policy(cfgs["base"]).state_dict()
    g = torch.Generator().manual_seed(0)
    runs = {}
    for name, cfg in cfgs.items():
        pol = build_policy(cfg, None if cfg.stage == "base" else base_sd).train()
        params = [p for p in pol.parameters() if p.requires_grad]
        runs[name] = (cfg, pol, params, torch.optim.AdamW(params, lr=1e-4), _batch(cfg, cfg.optim.batch_size, g))
    times = {n: [] for n in runs}
    cpu = {n: [] for n in runs}  # process CPU time per step: with 1 thread, the step's wall time on an idle core
    for _ in range(a.rounds):
        for name, (cfg, pol, params, opt, b) in runs.items():
            for i in range(a.steps + 1):
                t0, c0 = time.perf_counter(), time.process_time()
                keep = modality_masks(b["force_critical"], pol.backbone.n_image_tokens, cfg.model.state_dim,
                                      cfg.dropout, g)
                loss, _ = pol(b, generator=g, keep=keep)
                opt.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(params, 1.0)
                opt.step()
                if i:  # the first step of a round warms the caches after the other variants ran
                    times[name].append(time.perf_counter() - t0)
                    cpu[name].append(time.process_time() - c0)
    base = np.median(times["base"])
    total, total_cpu = 0.0, 0.0
    print(f"training step, batch {cfgs['base'].optim.batch_size}, {a.threads} thread(s), {a.rounds}x{a.steps} steps")
    print(f"{'variant':<14} {'p50 ms':>8} {'p99 ms':>8} {'p99.9 ms':>9} {'max ms':>8} {'vs base':>8} {'steps':>6} "
          f"{'min':>6} {'cpu ms':>7} {'cpu min':>8}")
    for name, ts in times.items():
        t = np.array(ts) * 1e3
        steps = cfgs[name].optim.total_steps
        minutes, c = steps * np.median(ts) / 60, np.median(cpu[name])
        total += minutes
        total_cpu += steps * c / 60
        print(f"{name:<14} {np.percentile(t, 50):8.0f} {np.percentile(t, 99):8.0f} {np.percentile(t, 99.9):9.0f} "
              f"{t.max():8.0f} {np.median(ts) / base:8.2f} {steps:6d} {minutes:6.1f} {c * 1e3:7.0f} "
              f"{steps * c / 60:8.1f}")
    print(f"projected training steps of the suite: {total:.0f} min at this load, {total_cpu:.0f} min of CPU time "
          f"(= wall on one idle core with {a.threads} thread(s)); an epoch of {EPOCH_FRAMES} frames with the base "
          f"{EPOCH_FRAMES / cfgs['base'].optim.batch_size * base / 60:.0f} min (validation, start-up and the "
          "one-off image cache come on top)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
