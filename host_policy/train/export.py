"""Export of a trained variant: the C engine's weight file, the stats file the observation builder needs, and
the manifest (model/bundle.py describes the three files), with the C-vs-torch parity measured on held-out frames.

    python -m host_policy.train.export RUN_DIR [--out DIR]     (re-export a finished run from its final.pt)
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys

import numpy as np
import torch

from host_policy.data.normalize import Stats
from host_policy.data.observation import ObservationSpec
from host_policy.model.bundle import side_paths, stats_document
from host_policy.model.policy import Runner, TaoForcePolicy
from host_policy.model.weights import to_bytes

PARITY_TOL = 1e-4  # the bound on |C - torch| (test_equivalence.py explains the float32 error budget)
PARITY_FRAMES = 8


def parity(policy: TaoForcePolicy, weights: bytes, frames, n: int = PARITY_FRAMES) -> dict:
    """Max |C - torch| over actions, forces and p_contact on n evenly spaced frames of `frames` (TrainFrames)."""
    from host_policy.model.c_backend import Engine

    eng = Engine(weights, expect=policy.cfg)
    runner = Runner(policy.eval(), "torch")
    ids = np.linspace(0, len(frames) - 1, min(n, len(frames))).round().astype(np.int64)
    b = frames.batch(ids)
    worst = {"actions": 0.0, "forces": 0.0, "p_contact": 0.0}
    for j in range(len(ids)):
        obs = {k: b[k][j] for k in ("images", "text", "wrench", "wrench_hist", "state")}
        seed = 1000 + int(b["row"][j])
        t, c = runner.predict(obs, seed), eng.run(obs, seed)
        for k in ("actions", "forces"):
            worst[k] = max(worst[k], float(np.max(np.abs(t[k] - c[k]))))
        worst["p_contact"] = max(worst["p_contact"], abs(t["p_contact"] - c["p_contact"]))
    return {"frames": len(ids), "rows": [int(r) for r in b["row"]], "max_abs_err": worst, "tol": PARITY_TOL}


def export_run(policy: TaoForcePolicy, spec: ObservationSpec, stats: Stats, cfg, manifest: dict, out_dir: str,
               held_out=None, log=print) -> str:
    """Write <out_dir>/<name>.taow, .stats.json, .manifest.json; held_out (TrainFrames of validation episodes):
    measure parity and refuse (ValueError) above PARITY_TOL."""
    policy = policy.cpu().eval()
    weights = to_bytes(policy)
    path = os.path.join(out_dir, f"{cfg.name}.taow")
    manifest = dict(manifest)
    if held_out is not None and len(held_out):
        p = parity(policy, weights, held_out)
        manifest["parity"] = p
        bad = {k: v for k, v in p["max_abs_err"].items() if v > PARITY_TOL}
        if bad:
            raise ValueError(f"{cfg.name}: C engine and torch differ by {bad} on held-out frames (> {PARITY_TOL})")
        log(f"[export] {cfg.name}: C vs torch on {p['frames']} held-out frames, max |diff| "
            + ", ".join(f"{k} {v:.2e}" for k, v in p["max_abs_err"].items()))
    else:
        manifest.setdefault("parity", None)  # a re-export of the same weights keeps the measured one
    n_params = int(sum(t.numel() for t in policy.state_dict().values()))
    manifest["weights"] = {"file": os.path.basename(path), "sha256": hashlib.sha256(weights).hexdigest(),
                           "bytes": len(weights), "parameters": n_params}
    stats_path, manifest_path = side_paths(path)
    with open(path, "wb") as f:
        f.write(weights)
    with open(stats_path, "w") as f:
        json.dump(stats_document(weights, spec, stats, cfg.name, cfg.control), f, indent=1)
    with open(manifest_path, "w") as f:
        json.dump(manifest, f, indent=1, default=str)
    log(f"[export] {path} ({len(weights) / 2**20:.2f} MiB), {os.path.basename(stats_path)}, "
        f"{os.path.basename(manifest_path)}")
    return path


def main(argv=None) -> int:
    from .config import from_dict

    ap = argparse.ArgumentParser(prog="python -m host_policy.train.export", description=__doc__.splitlines()[0])
    ap.add_argument("run_dir")
    ap.add_argument("--out", help="directory for the three files (default: the run directory)")
    a = ap.parse_args(argv)
    ck = torch.load(os.path.join(a.run_dir, "final.pt"), map_location="cpu", weights_only=False)
    cfg = from_dict(ck["config"], source=a.run_dir)
    pol = TaoForcePolicy(cfg.model)
    pol.load_state_dict(ck["model"])
    old = os.path.join(a.run_dir, f"{cfg.name}.manifest.json")
    manifest = json.load(open(old)) if os.path.exists(old) else {"name": cfg.name}
    manifest["re_exported_by"] = " ".join(sys.argv)
    export_run(pol, ObservationSpec.from_dict(ck["spec"]), Stats.from_dict(ck["stats"]), cfg, manifest,
               a.out or a.run_dir)
    return 0


if __name__ == "__main__":
    sys.exit(main())
