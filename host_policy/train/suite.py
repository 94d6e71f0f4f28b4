"""Every variant from the same pipeline and data, base first (`make train`): the base policy, then each adapted
variant initialised from it. Writes OUT/<variant>/ per run, copies each exported bundle to OUT/weights/, and a
summary (OUT/summary.md, .json): per variant the steps, wall time, throughput and final validation metrics, and the
suite's total wall time.
"""
from __future__ import annotations

import json
import os
import shutil
import time

from host_policy.model.bundle import side_paths

from . import config as config_mod
from .trainer import commit_id, train

SUITE = ("base", "tao_force", "depost", "fvlmoe", "base_ffilm", "base_forcectl")
ROWS = (("val_act", "val act FM"), ("val_force_contact", "val force FM (contact)"),
        ("val_contact_acc", "val contact acc"), ("val_q_mse_rad2", "val joint MSE [rad^2]"),
        ("val_f_mse_contact_N2", "val force MSE contact [N^2]"))


def run_suite(data: str, out: str, preset: str | None = None, overrides=(), only=None, log=print, **kw) -> dict:
    names = [n for n in SUITE if only is None or n in only]
    unknown = set(only or ()) - set(SUITE)
    if unknown:
        raise ValueError(f"--only: {sorted(unknown)} are not in the suite {SUITE}")
    cfgs = [config_mod.load(n, preset, overrides) for n in names]  # every config checked before any training
    kw.setdefault("commit", commit_id())  # the code every variant is trained with: the tree at the suite's start
    t0 = time.time()
    results, demos = {}, None
    for cfg in cfgs:
        r = train(cfg, data, out, log=log, demos=demos, **kw)
        demos = r.demos
        results[cfg.name] = {"variant": cfg.model.variant.name, "stage": cfg.stage, "control": cfg.control,
                             "steps": r.steps_done, "wall_s": round(r.wall_s, 1),
                             "samples_per_s": round(r.samples_per_s, 1), "final": r.final, "bundle": r.bundle}
        if r.bundle:
            dst = os.path.join(out, "weights")
            os.makedirs(dst, exist_ok=True)
            for p in (r.bundle, *side_paths(r.bundle)):
                shutil.copy2(p, dst)
    total = time.time() - t0
    summary = {"data": os.path.abspath(data), "preset": preset, "overrides": list(overrides), "total_wall_s": total,
               "runs": results}
    if results and any(r["bundle"] for r in results.values()):
        with open(os.path.join(out, "summary.json"), "w") as f:
            json.dump(summary, f, indent=1, default=str)
        with open(os.path.join(out, "summary.md"), "w") as f:
            f.write(summary_table(summary))
        log(summary_table(summary))
    return summary


def summary_table(summary: dict) -> str:
    head = ["variant", "fusion", "stage", "control", "steps", "wall [min]", "samples/s"] + [t for _, t in ROWS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, r in summary["runs"].items():
        vals = [f"{r['final'].get(k, float('nan')):.4g}" for k, _ in ROWS]
        lines.append("| " + " | ".join([name, r["variant"], r["stage"], r["control"], str(r["steps"]),
                                        f"{r['wall_s'] / 60:.1f}", f"{r['samples_per_s']:.0f}"] + vals) + " |")
    lines.append(f"\ntotal wall time {summary['total_wall_s'] / 60:.1f} min (data {summary['data']}, "
                 f"preset {summary['preset']})\n")
    return "\n".join(lines) + "\n"
