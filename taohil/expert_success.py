"""The scripted experts' success rates: N seeded HIL episodes per task (emulator + firmware + the task's expert,
tools/hil_run.py), each in its own network namespace, the emulator's outcome of every one counted (failed
episodes are listed, never dropped). Front end: tools/expert_success.py.

    tools/expert_success.py --tasks pump wipe peel cut blind_box --seeds 20   in-domain, seeds 0..19
    tools/expert_success.py --tasks wipe --variant ood --first-seed 100 --seeds 10
"""
from __future__ import annotations

import argparse
import collections
import concurrent.futures as cf
import json
import os
import subprocess
import sys

from tqdm import tqdm

from tao_experts import EXPERTS

from .env import NETNS_ENV, ROOT

HIL_RUN = os.path.join(ROOT, "tools", "hil_run.py")


def run_one(task: str, variant: str, seed: int, out: str, extra: list[str], timeout_s: float) -> dict:
    """One episode in a fresh network namespace; its summary's outcome (or why there is none)."""
    env = {k: v for k, v in os.environ.items() if k != NETNS_ENV}  # a namespace of its own, even from inside one
    argv = ["bash", os.path.join(ROOT, "scripts", "netns.sh"), sys.executable, HIL_RUN, "--task", task,
            "--variant", variant, "--seed", str(seed), "--out", out] + extra
    try:
        p = subprocess.run(argv, capture_output=True, text=True, timeout=timeout_s, env=env, cwd=ROOT)
        rc = p.returncode
    except subprocess.TimeoutExpired:
        rc = "timeout"
    path = os.path.join(out, "summary.json")
    s = json.load(open(path)) if os.path.exists(path) else {}
    o = s.get("outcome")
    row = {"task": task, "variant": variant, "seed": seed, "out": out, "rc": rc}
    if o is None:
        row.update(status="no outcome", success=False, code="", value=float("nan"), reason=s.get("status", {}).get("reason", ""))
    else:
        row.update(status=o["status"], success=o["success"], code=o["code"], value=o["value"], reason=o["reason"],
                   criterion=o["criterion"], threshold=o["threshold"], contact_fraction=o["contact_fraction"],
                   wall_s=s.get("status", {}).get("wall_s"))
    return row


def report(rows: list[dict]) -> str:
    by = collections.defaultdict(list)
    for r in rows:
        by[(r["task"], r["variant"])].append(r)
    lines = [f"{'task':10s} {'variant':8s} {'episodes':>8s} {'success':>8s} {'rate':>7s}  failures (code: seeds)"]
    for (task, variant), rs in sorted(by.items()):
        ok = sum(r["success"] for r in rs)
        fails = collections.defaultdict(list)
        for r in rs:
            if not r["success"]:
                fails[r["code"] or r["status"]].append(r["seed"])
        f = "; ".join(f"{c}: {s}" for c, s in fails.items()) or "-"
        lines.append(f"{task:10s} {variant:8s} {len(rs):8d} {ok:8d} {100.0 * ok / len(rs):6.1f}%  {f}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--tasks", nargs="+", default=list(EXPERTS), help="default: every task with an expert")
    ap.add_argument("--variant", choices=["id", "ood", "nominal"], default="id")
    ap.add_argument("--seeds", type=int, default=20, help="episodes per task")
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=1, help="episodes at once (each in its own network namespace)")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "expert_success"))
    ap.add_argument("--timeout", type=float, default=300.0, help="wall-clock limit per episode [s]")
    ap.add_argument("--min-rate", type=float, default=None, help="exit 1 if a task's rate is below this [0..1]")
    ap.add_argument("--hil-arg", action="append", default=[], help="extra tools/hil_run.py argument (repeatable)")
    ap.add_argument("--cameras", default="off", help="the emulator's cameras (default off: outcomes only)")
    a = ap.parse_args(argv)
    a.hil_arg += ["--cameras", a.cameras]
    jobs = [(t, a.variant, s, os.path.join(a.out, t, f"{a.variant}-{s}")) for t in a.tasks
            for s in range(a.first_seed, a.first_seed + a.seeds)]
    rows = []
    with cf.ThreadPoolExecutor(max_workers=a.jobs) as ex:
        futs = [ex.submit(run_one, t, v, s, o, a.hil_arg, a.timeout) for t, v, s, o in jobs]
        for f in tqdm(cf.as_completed(futs), total=len(futs), desc="episodes", unit="ep"):
            rows.append(f.result())
    rows.sort(key=lambda r: (r["task"], r["seed"]))
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, f"results-{a.variant}.json"), "w") as f:
        json.dump(rows, f, indent=2, default=str)
    text = report(rows)
    print(text)
    for r in rows:
        if not r["success"]:
            print(f"  {r['task']} seed {r['seed']}: {r['status']} {r['code']}: {r['reason']} ({r['out']})")
    print(f"results: {os.path.join(a.out, f'results-{a.variant}.json')}")
    if a.min_rate is not None:
        rates = collections.defaultdict(list)
        for r in rows:
            rates[r["task"]].append(r["success"])
        if any(sum(v) / len(v) < a.min_rate for v in rates.values()):
            return 1
    return 0
