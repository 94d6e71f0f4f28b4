"""Chunk latency of the TAO-Force policy at the default sizes (host_policy/model/config.py), batch 1, N flow steps:
torch with 1 and 2 threads and the C engine (libtao_infer via cffi), same weights, same observation, same run.
Targets (issue 7): C engine >= 3x faster than torch at 1 thread, and <= 10 ms per chunk.
Prints p50/p99/p99.9/max per backend and the C-vs-torch agreement at these sizes."""
from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from host_policy.model import Fusion, PolicyConfig, Runner, TaoForcePolicy
from host_policy.model.fixtures import random_obs, randomize_weights


def timings_ms(fn, n: int, warmup: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """Wall time and process CPU time (all threads) per call [ms]. On a shared machine the wall time includes
    waiting for a core; the CPU time is what the chunk costs."""
    for _ in range(warmup):
        fn()
    wall, cpu = np.empty(n), np.empty(n)
    for i in range(n):
        t0, c0 = time.perf_counter_ns(), time.process_time_ns()
        fn()
        wall[i] = (time.perf_counter_ns() - t0) * 1e-6
        cpu[i] = (time.process_time_ns() - c0) * 1e-6
    return wall, cpu


def line(name: str, t: np.ndarray) -> str:
    p50, p99, p999 = np.percentile(t, [50, 99, 99.9])
    return f"{name:<26} p50 {p50:7.3f} ms  p99 {p99:7.3f} ms  p99.9 {p999:7.3f} ms  max {t.max():7.3f} ms  (n={t.size})"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=100, help="chunks per backend")
    ap.add_argument("--variant", default="FFILM", choices=[v.name for v in Fusion])
    args = ap.parse_args()
    cfg = PolicyConfig(variant=Fusion[args.variant])
    pol = randomize_weights(TaoForcePolicy(cfg), seed=1).eval()
    obs = random_obs(cfg, seed=2)
    torch_runner, c_runner = Runner(pol, "torch"), Runner(pol, "c")
    n_params = sum(p.numel() for p in pol.parameters())
    print(f"TAO-Force policy {cfg.variant.name}: d_model {cfg.d_model}, DiT {cfg.dit_layers} layers, K {cfg.chunk_k}, "
          f"H {cfg.hist_h}, {cfg.n_cams} cams {cfg.img_h}x{cfg.img_w}, N {cfg.flow_steps} flow steps, "
          f"{n_params} parameters; C engine holds {c_runner.engine.nbytes / 2**20:.1f} MiB")
    t, c = torch_runner.predict(obs, 3), c_runner.predict(obs, 3)
    err = max(float(np.max(np.abs(t[k] - c[k]))) for k in ("actions", "forces"))
    print(f"C vs torch at default sizes: max abs error {err:.2e} (p_c {abs(t['p_contact'] - c['p_contact']):.2e})")
    results = {}
    for threads in (1, 2):
        torch.set_num_threads(threads)
        results[f"torch {threads} thread"] = timings_ms(lambda: torch_runner.predict(obs, 3), args.n)
    results["C engine"] = timings_ms(lambda: c_runner.predict(obs, 3), args.n)
    for name, (wall, cpu) in results.items():
        print(line(name + " wall", wall))
        print(line(name + " CPU", cpu))
    for kind, i in (("wall", 0), ("CPU", 1)):
        speedup = np.median(results["torch 1 thread"][i]) / np.median(results["C engine"][i])
        c50 = float(np.median(results["C engine"][i]))
        ok = speedup >= 3.0 and c50 <= 10.0
        print(f"{kind}: speed-up C vs torch (1 thread), p50: {speedup:.1f}x (target >= 3x); C p50 {c50:.2f} ms "
              f"(target <= 10 ms): {'MET' if ok else 'NOT MET'}")
    print(f"torch 1 thread gives {1000.0 / np.median(results['torch 1 thread'][0]):.0f} chunks/s per arm "
          "(target >= 5 Hz)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
