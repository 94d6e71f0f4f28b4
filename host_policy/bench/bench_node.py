"""Policy node latency, observation -> chunk published, for both backends (issue 18; target: p99 <= 20 ms with the
C engine: 5 Hz leaves 200 ms, the controller needs the chunk long before).

The node (host_policy.runtime.policy_node, lockstep requests) runs as its own process on LCM with a network of
the default sizes (host_policy/model/config.py: what training ships; untrained weights of a fixed seed,
host_policy.runtime.untrained) and the emulator's camera size (96 x 96, urdf/cameras.toml). This bench plays
the firmware and the emulator (host_policy.runtime.loopback): per request the 1 kHz telemetry up to the cycle,
three camera frames, then the state; it times
  round trip   state published -> chunk received here (both LCM hops included: an upper bound), and
  in the node  state received -> chunk published (the node's own figure, from its --stats file), and the
               CPU time of it (the node's thread: what a chunk costs, independent of how busy the machine is).
Run inside scripts/netns.sh (make bench does)."""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile

import numpy as np

from host_policy.runtime.loopback import NodeBench
from host_policy.runtime.untrained import export_untrained

TARGET_P99_MS = 20.0
CYCLES_PER_REQUEST = 198  # 6 states x 33 cycles


def line(name: str, t_ms: np.ndarray) -> str:
    p50, p99, p999 = np.percentile(t_ms, [50, 99, 99.9])
    return (f"{name:<28} p50 {p50:7.3f} ms  p99 {p99:7.3f} ms  p99.9 {p999:7.3f} ms  max {t_ms.max():7.3f} ms  "
            f"(n={t_ms.size})")


def run(weights: str, backend: str, n: int, warmup: int, stats_path: str) -> tuple[np.ndarray, dict]:
    bench = NodeBench(weights, "--backend", backend, "--stats", stats_path)
    rtt = []
    try:
        for i in range(warmup + n):
            cycle = i * CYCLES_PER_REQUEST
            t0 = bench.step(cycle)
            kind, t1, m = bench.answer(timeout_s=10.0)
            if kind != "chunk" or m.obs_cycle != cycle:
                raise RuntimeError(f"request {i}: {kind} {getattr(m, 'text', '')}")
            if i >= warmup:
                rtt.append((t1 - t0) * 1e3)
    finally:
        out = bench.close()
    if not os.path.exists(stats_path):
        raise RuntimeError("the node wrote no stats:\n" + out)
    return np.array(rtt), json.load(open(stats_path))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=200, help="requests per backend")
    ap.add_argument("--warmup", type=int, default=10)
    ap.add_argument("--size", choices=["default", "tiny"], default="default")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench_node_") as tmp:
        weights = export_untrained(tmp, a.size, seed=0)
        print(f"policy node, {a.size} network, cameras 3 x 96x96 rgb8, {a.n} lockstep requests per backend "
              f"(load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
        rc = 0
        for backend in ("c", "torch"):
            rtt, stats = run(weights, backend, a.n, a.warmup, os.path.join(tmp, f"{backend}.json"))
            node = stats["latency_ms"]
            print(line(f"{backend}: round trip", rtt))
            for what, d in (("in the node", node), ("its CPU time", stats["cpu_ms"])):
                print(f"{backend + ': ' + what:<28} p50 {d['p50']:7.3f} ms  p99 {d['p99']:7.3f} ms  "
                      f"max {d['max']:7.3f} ms  (n={d['n']}, warm-up included)")
            if backend == "c":
                p99 = float(np.percentile(rtt, 99))
                met = p99 <= TARGET_P99_MS
                print(f"target: C engine round-trip p99 <= {TARGET_P99_MS:.0f} ms: "
                      f"{'met' if met else 'NOT met'} ({p99:.2f} ms)")
    return rc


if __name__ == "__main__":
    sys.exit(main())
