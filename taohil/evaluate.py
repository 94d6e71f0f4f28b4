"""Evaluation (issue 19): the paper's success tables (III, IV) as HIL trials of shipped or trained weights, spread
with Ray; the offline force analyses (Tables I, II) live in taohil.eval_offline. Front end: tools/eval.py
(`make eval`, `make reproduce`).

A trial is one lockstep HIL episode (taohil.episode, cameras on) of a task under its ID or OOD conditions drawn
from an evaluation seed (taohil.seeds.EVAL: disjoint from every demonstration), with the policy node running a
weight file; its success is the emulator's outcome (TAO_SIM_EPISODE), never the policy's. Trials are taohil.pool
specs: Ray tasks, each in its own network namespace, cached under <out>/trials/<method>-<sha12>/<task>/<setting>/
<seed>/result.json, so an interrupted sweep resumes and a trial shared by two tables (the base and TAO-Force rows of
Table IV) runs once. The harness knows a method only by its weight file: the row's name is the bundle's own, and
whether it takes force input (the N/A rule of Blind Box Sorting) is read from the file's fusion variant.
"""
from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
import math
import os
import time

from . import episode, pool, seeds
from .env import ROOT, commit_id
from .hil_log import LOCKSTEP_WATCHDOG_TEXTS

TASKS = ("blind_box", "peel", "pump", "wipe", "cut")  # the paper's column order (Table III)
CONTACT_RICH = ("peel", "pump", "wipe", "cut")  # the average's tasks: all but Blind Box Sorting (Table III, dagger)
SETTINGS = ("id", "ood")
TASK_TITLES = {"blind_box": "Blind Box Sorting", "peel": "Peeling Cucumber", "pump": "Pressing Pump Head",
               "wipe": "Wiping Whiteboard Marks", "cut": "Cutting Cucumber"}
# The OOD perturbation of each task (the paper's Table III sub-header; the task scenes' [ood] tables implement it).
OOD_TITLES = {"blind_box": "Flickering Light", "peel": "Table Height -3 cm", "pump": "Bottle Height +2.5 cm",
              "wipe": "Different Eraser", "cut": "Different Knife"}
TABLE3_METHODS = ("base", "depost", "fvlmoe", "tao_force")  # weight-file names under --weights
TABLE4_METHODS = ("base", "base_ffilm", "base_forcectl", "tao_force")
TABLE4_TASKS = ("peel", "pump")

# The paper's figures [%], (ID, OOD) per task, for the tables' side-by-side rows.
PAPER_TABLE3 = {
    "GR00T N1.7": {"blind_box": None, "peel": (76.7, 26.7), "pump": (63.3, 23.3), "wipe": (53.3, 30.0),
                   "cut": (60.0, 0.0), "average": (63.3, 20.0)},
    "π0.5": {"blind_box": None, "peel": (53.3, 53.3), "pump": (63.3, 16.7), "wipe": (66.7, 36.7),
             "cut": (63.3, 10.0), "average": (61.7, 29.2)},
    "TAO-Force": {"blind_box": (100.0, 100.0), "peel": (96.7, 86.7), "pump": (80.0, 70.0), "wipe": (60.0, 53.3),
                  "cut": (83.3, 46.7), "average": (80.0, 64.2)},
}
PAPER_TABLE4 = {
    "GR00T N1.5": {"peel": (56.7, 3.3), "pump": (66.7, 26.7)},
    "GR00T N1.5 + F-FiLM": {"peel": (70.0, 23.3), "pump": (66.7, 63.3)},
    "GR00T N1.5 + Force Control": {"peel": (63.3, 60.0), "pump": (43.3, 33.3)},
    "TAO-Force": {"peel": (96.7, 86.7), "pump": (80.0, 70.0)},
}
# Our bundle names -> the paper's row each stands in for.
PAPER_ROW_OF = {"base": "GR00T N1.5 / N1.7, π0.5 (no force)", "tao_force": "TAO-Force",
                "base_ffilm": "GR00T N1.5 + F-FiLM", "base_forcectl": "GR00T N1.5 + Force Control",
                "depost": "DePost (TA-VLA)", "fvlmoe": "FVLMoE (ForceVLA)"}
TARGET_AVG = {"id": 80.0, "ood": 64.0}  # issue 19: TAO-Force's average success, ID and OOD [%]


# ----------------------------------------------------------------------------------------------- methods
@dataclasses.dataclass(frozen=True)
class Method:
    """A weight file as the harness sees it: nothing beyond what the file itself says."""

    path: str  # the .taow (its .stats.json beside it)
    name: str  # the bundle's name (stats file)
    control: str  # how the HIL executes it: "position" or "force"
    fusion: str  # the network's force fusion (weight file): NOFORCE, FFILM, DEPOST, FVLMOE
    sha256: str

    @property
    def force_input(self) -> bool:
        return self.fusion != "NOFORCE"

    @property
    def key(self) -> str:
        return f"{self.name}-{self.sha256[:12]}"


def method(path: str) -> Method:
    from host_policy.model.bundle import side_paths
    from host_policy.model.weights import from_bytes
    path = os.path.abspath(path)
    with open(path, "rb") as f:
        buf = f.read()
    cfg, _ = from_bytes(buf)
    with open(side_paths(path)[0]) as f:
        side = json.load(f)
    return Method(path, str(side["name"]), str(side["control"]), cfg.variant.name, hashlib.sha256(buf).hexdigest())


def find_methods(weights: list[str], names) -> list[Method]:
    """The weight files of `names` among --weights (files, or folders holding <name>.taow), in `names`' order.
    A name without a file is an error that lists what was found."""
    found: dict[str, Method] = {}
    for w in weights:
        paths = [os.path.join(w, f) for f in sorted(os.listdir(w)) if f.endswith(".taow")] if os.path.isdir(w) else [w]
        for p in paths:
            m = method(p)
            found.setdefault(m.name, m)
    missing = [n for n in names if n not in found]
    if missing:
        raise FileNotFoundError(f"no weight file for {missing} in {weights} (found: {sorted(found)})")
    return [found[n] for n in names]


# ------------------------------------------------------------------------------------------------ trials
def trial_specs(methods: list[Method], tasks, settings, trials: int, first: int = 0) -> list[pool.Spec]:
    """One spec per (method, task, setting, seed); the N/A cells (no force input on Blind Box Sorting) have none.
    Seed by seed (every cell's first trial, then every cell's second, ...): a sweep stopped anywhere leaves every
    cell with the same number of trials, give or take one. The weight file is named relative to the repository
    when it lies inside it, so a cache is the same for every clone (its sha256 is the method's identity)."""
    out = []
    for i, seed in enumerate(seeds.seeds(seeds.EVAL, trials, first)):
        for m in methods:
            path = os.path.relpath(m.path, ROOT) if m.path.startswith(str(ROOT) + os.sep) else m.path
            for task in tasks:
                if not applicable(m, task):
                    continue
                for setting in settings:
                    out.append(pool.Spec(f"{m.key}/{task}/{setting}/{seed:06d}",
                                         {"weights": path, "sha256": m.sha256, "task": task, "setting": setting,
                                          "seed": seed, "backend": "c"}))
    return out


def applicable(m: Method, task: str) -> bool:
    """Blind Box Sorting is N/A for a method without force input (the paper's rule: the cans look alike)."""
    return task != "blind_box" or m.force_input


def trial_args(p: dict, expert: bool = False) -> list[str]:
    """The episode runner's command line of one trial: the task's scene, setting and seed, the policy node on the
    weights, cameras on; lockstep with the demos' generous wall-clock watchdogs, so that a trial is a function of
    its seed on a loaded machine. expert: the same episode with the task's scripted expert as the chunk source
    (the runner's default for a task; taohil.divergence), p's weights and backend unused."""
    from .demos import lockstep_watchdog_args
    policy = [] if expert else ["--policy", os.path.join(ROOT, p["weights"]), "--backend", p["backend"]]
    return (["--task", p["task"], "--variant", p["setting"], "--seed", str(p["seed"])] + policy +
            ["--no-plots"] + lockstep_watchdog_args())


def run_trial(p: dict, workdir: str, keep_logs: bool = False) -> dict:
    """The pool's episode function: one trial in its own network namespace -> its summary (JSON, small). The
    run's LCM logs (~35 MB: the cameras) are deleted unless keep_logs; summary.json/.txt and the outputs stay."""
    run_dir = os.path.join(workdir, "run")
    s = episode.run_isolated(trial_args(p), run_dir, timeout_s=900)
    if not keep_logs:
        for f in os.listdir(run_dir):
            if f.endswith(".lcmlog"):
                os.remove(os.path.join(run_dir, f))
    st, oc = s["status"], s.get("outcome")
    if oc is None:
        raise RuntimeError(f"the trial has no task outcome (runner: {st.get('reason') or 'ok'})")
    m = s.get("metrics", {}).get("RIGHT", {})  # hil_log's arm names
    node = s.get("policy_node", {})
    return {"success": bool(oc["success"]) and st["ok"], "ran_through": bool(st["ok"]), "code": oc["code"],
            "reason": oc["reason"] or st.get("reason", ""), "value": oc["value"], "criterion": oc["criterion"],
            "faults": oc["faults"], "contact_fraction": oc["contact_fraction"], "conditions": oc["conditions"],
            "contact_s": m.get("contact_s"), "force_peak_N": m.get("force_peak_N"), "chunks": node.get("chunks"), "no_chunk": node.get("no_chunk"),
            "latency_ms": node.get("latency_ms"), "wall_s": st.get("wall_s"), "digest": s.get("digest"),
            "commit": commit_id(),
            "watchdog": next((e for e in s.get("events", []) if any(t in e for t in LOCKSTEP_WATCHDOG_TEXTS)), None)}


def run_trial_keep_logs(p: dict, workdir: str) -> dict:
    return run_trial(p, workdir, keep_logs=True)


def run_trials(specs: list[pool.Spec], cache: str, workers: int | None = None, address: str | None = None,
               progress: bool = True, keep_logs: bool = False) -> list[dict]:
    return pool.run(specs, run_trial_keep_logs if keep_logs else run_trial, os.path.join(cache, "trials"),
                    workers=workers, address=address, progress="trials" if progress else None)


# ------------------------------------------------------------------------------------------------ tables
def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % by default), as fractions."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    d = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    # exact at the ends (c + h is 1 for k = n, c - h is 0 for k = 0, but not in floating point)
    return 0.0 if k == 0 else max(0.0, c - h), 1.0 if k == n else min(1.0, c + h)


@dataclasses.dataclass
class Cell:
    method: str
    task: str
    setting: str
    successes: int = 0
    trials: int = 0
    errors: int = 0  # trials that did not run through (counted as failures: the task was not done)
    na: bool = False
    failures: dict = dataclasses.field(default_factory=dict)  # failure code -> count
    watchdogs: int = 0  # trials in which a lockstep watchdog of the firmware fired (chunk or feedback late: the
                        # trial is no function of its seed after it)
    ended: list = dataclasses.field(default_factory=list)  # per trial that ran through: (code, criterion, its
                        # value, peak |F| at the wrist [N], share of the episode in contact), as the emulator says

    @property
    def rate(self) -> float:
        return 100.0 * self.successes / self.trials if self.trials else float("nan")

    @property
    def ci(self) -> tuple[float, float]:
        lo, hi = wilson(self.successes, self.trials)
        return 100.0 * lo, 100.0 * hi


def cells(methods: list[Method], tasks, settings, records: list[dict]) -> dict[tuple, Cell]:
    """The table's cells from the trial records (those of other tables are ignored). A trial that raised (the pool
    kept it with its error) is a failed trial of its cell, under the failure code 'error'."""
    out = {(m.name, t, s): Cell(m.name, t, s, na=not applicable(m, t)) for m in methods for t in tasks for s in settings}
    by_key = {m.key: m.name for m in methods}
    for r in records:
        mkey, task, setting, _ = r["key"].split("/")
        c = out.get((by_key.get(mkey), task, setting))
        if c is None or c.na:
            continue
        c.trials += 1
        c.watchdogs += int(bool(r["ok"] and r["result"].get("watchdog")))
        if r["ok"]:
            res = r["result"]
            c.ended.append((res["code"], res.get("criterion") or "", res.get("value"), res.get("force_peak_N"),
                            res.get("contact_fraction")))
        if r["ok"] and r["result"]["success"]:
            c.successes += 1
        else:
            code = r["result"]["code"] if r["ok"] else "error"
            c.errors += 0 if r["ok"] else 1
            c.failures[code] = c.failures.get(code, 0) + 1
    return out


def average(cs: dict[tuple, Cell], name: str, setting: str, tasks=CONTACT_RICH) -> float:
    """The mean of the per-task success rates over `tasks` (the paper's average: equal weight per task)."""
    rates = [cs[(name, t, setting)].rate for t in tasks if (name, t, setting) in cs]
    return sum(rates) / len(rates) if rates else float("nan")


def fmt_cell(c: Cell) -> str:
    if c.na:
        return "N/A"
    if not c.trials:
        return "–"
    lo, hi = c.ci
    return f"{c.rate:.1f} % [{lo:.0f}, {hi:.0f}] ({c.successes}/{c.trials})"


def fmt_paper(v) -> str:
    return "N/A" if v is None else f"{v:.1f} %"


def table3_md(cs: dict, methods: list[Method], tasks=TASKS) -> str:
    head = ["Model"] + [f"{TASK_TITLES[t]} {s.upper()}" + (f" ({OOD_TITLES[t]})" if s == "ood" else "")
                        for t in tasks for s in SETTINGS] + ["Average† ID", "Average† OOD"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row, vals in PAPER_TABLE3.items():
        cols = [fmt_paper(None if vals.get(t) is None else vals[t][i]) for t in tasks for i in range(2)]
        lines.append("| " + " | ".join([f"paper: {row}"] + cols + [fmt_paper(v) for v in vals["average"]]) + " |")
    for m in methods:
        cols = [fmt_cell(cs[(m.name, t, s)]) for t in tasks for s in SETTINGS]
        avg = [average(cs, m.name, s, [t for t in CONTACT_RICH if t in tasks]) for s in SETTINGS]
        lines.append("| " + " | ".join([f"**ours: {m.name}** ({PAPER_ROW_OF.get(m.name, m.fusion)})"] + cols +
                                       [f"{a:.1f} %" for a in avg]) + " |")
    lines.append("\n† over the four contact-rich tasks (Blind Box Sorting excluded), each task weighted equally, as in "
                 "the paper. Cells: success rate [Wilson 95 % interval] (successes/trials). N/A: the method has no "
                 "force input (the cans look alike).")
    return "\n".join(lines) + "\n"


def table4_md(cs: dict, methods: list[Method], tasks=TABLE4_TASKS) -> str:
    head = ["Method"] + [f"{TASK_TITLES[t]} {s.upper()}" for t in tasks for s in SETTINGS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row, vals in PAPER_TABLE4.items():
        lines.append("| " + " | ".join([f"paper: {row}"] + [fmt_paper(vals[t][i]) for t in tasks for i in range(2)])
                     + " |")
    for m in methods:
        lines.append("| " + " | ".join([f"**ours: {m.name}** ({PAPER_ROW_OF.get(m.name, m.fusion)}, "
                                        f"{m.control} control)"] +
                                       [fmt_cell(cs[(m.name, t, s)]) for t in tasks for s in SETTINGS]) + " |")
    return "\n".join(lines) + "\n"


def failure_md(cs: dict) -> str:
    """Per cell, the emulator's failure codes (what the issue note analyses)."""
    lines = ["| method | task | setting | failures by code | lockstep watchdog fired |", "|---|---|---|---|---|"]
    for c in cs.values():
        if c.trials and (c.failures or c.watchdogs):
            lines.append(f"| {c.method} | {c.task} | {c.setting} | "
                         + ", ".join(f"{k} ×{v}" for k, v in sorted(c.failures.items())) + f" | {c.watchdogs} |")
    return "\n".join(lines) + "\n"


def median(xs) -> float:
    xs = sorted(xs)
    n = len(xs)
    return float("nan") if not n else xs[n // 2] if n % 2 else 0.5 * (xs[n // 2 - 1] + xs[n // 2])


def process_md(cs: dict) -> str:
    """Per cell and outcome code, how the trials ended by the emulator's own measures: the median of the value its
    criterion measured (a code has its own criterion: the pump's not_pressed is judged by head travel, too_hard by
    head force), of the peak wrist force and of the share of the episode in contact."""
    lines = ["| method | task | setting | outcome | trials | criterion | its value (median) | peak \\|F\\| median [N] | "
             "in contact (median share) |", "|---|---|---|---|---|---|---|---|---|"]
    fmt = lambda v: "–" if v != v else f"{v:.3g}"  # noqa: E731 (nan: not recorded)
    num = lambda xs: [float(x) for x in xs if x is not None]  # noqa: E731
    for c in cs.values():
        by_code: dict[tuple, list] = {}
        for e in c.ended:
            by_code.setdefault((e[0], e[1]), []).append(e)
        for (code, crit), es in sorted(by_code.items()):
            lines.append(f"| {c.method} | {c.task} | {c.setting} | {code} | {len(es)} | {crit or '–'} | "
                         f"{fmt(median(num(e[2] for e in es)))} | {fmt(median(num(e[3] for e in es)))} | "
                         f"{fmt(median(num(e[4] for e in es)))} |")
    return "\n".join(lines) + "\n"


def write_cells_csv(cs: dict, path: str) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["method", "task", "setting", "successes", "trials", "rate_pct", "wilson_lo_pct",
                    "wilson_hi_pct", "errors", "watchdogs", "na", "failures"])
        for c in cs.values():
            lo, hi = c.ci if c.trials else (float("nan"), float("nan"))
            w.writerow([c.method, c.task, c.setting, c.successes, c.trials, f"{c.rate:.2f}", f"{lo:.2f}", f"{hi:.2f}",
                        c.errors, c.watchdogs, int(c.na), json.dumps(c.failures, sort_keys=True)])


def plot_success(cs: dict, methods: list[Method], tasks, path: str, title: str) -> str:
    """Success rates with their Wilson 95 % intervals, per task and setting, one bar per method."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    fig, axes = plt.subplots(1, len(SETTINGS), figsize=(4.5 + 1.6 * len(tasks), 3.6), sharey=True)
    width = 0.8 / max(1, len(methods))
    for ax, s in zip(axes, SETTINGS):
        for i, m in enumerate(methods):
            xs, ys, err = [], [], [[], []]
            for j, t in enumerate(tasks):
                c = cs[(m.name, t, s)]
                if c.na or not c.trials:
                    continue
                lo, hi = c.ci
                xs.append(j + (i - (len(methods) - 1) / 2) * width)
                ys.append(c.rate)
                err[0].append(c.rate - lo)
                err[1].append(hi - c.rate)
            ax.bar(xs, ys, width, yerr=np.array(err), capsize=2, label=m.name)
        ax.set_xticks(range(len(tasks)))
        ax.set_xticklabels([TASK_TITLES[t].split()[0] for t in tasks], fontsize=8)
        ax.set_title(s.upper())
        ax.set_ylim(0, 105)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("success [%] (Wilson 95 %)")
    axes[-1].legend(fontsize=7, loc="upper right")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


# ------------------------------------------------------------------------------------------------ header
def header(title: str, command: str, methods: list[Method], extra: list[str] = (), commit: str | None = None) -> str:
    """commit: the tree the results were made with, taken before anything was written (default: now)."""
    lines = [f"# {title}", "", f"- command: `{command}`", f"- commit: `{commit or commit_id()}`",
             f"- date: {time.strftime('%Y-%m-%d %H:%M:%S %Z')}"]
    lines += [f"- weights `{m.name}`: `{os.path.relpath(m.path, ROOT)}` sha256 `{m.sha256}` "
              f"({m.fusion}, {m.control} control)" for m in methods]
    return "\n".join(lines + list(extra)) + "\n\n"


def success_table(which: str, methods: list[Method], tasks, records: list[dict], out: str, command: str,
                  trials: int, wall_s: float, commit: str | None = None) -> dict:
    """results/<which>.md, .csv, _success.png from the trial records; the targets' verdicts in the .md."""
    cs = cells(methods, tasks, SETTINGS, records)
    title = {"table3": "Table III — success rates (emulated)", "table4": "Table IV — ablation (emulated)"}[which]
    body = table3_md(cs, methods, tasks) if which == "table3" else table4_md(cs, methods, tasks)
    verdicts = targets(cs, methods, tasks) if which == "table3" else []
    episodes_s = sum(r["result"].get("wall_s") or 0.0 for r in records if r["ok"])
    extra = [f"- trials per cell: {trials} (evaluation seeds {seeds.EVAL.start}+); the trials' episodes took "
             f"{episodes_s / 60:.1f} min summed (each its own wall clock; run in parallel on this machine's "
             f"{os.cpu_count()} cores); this call {wall_s / 60:.1f} min (trials in the cache are not run again)"]
    made_at: dict[str, int] = {}
    for r in records:
        if r["ok"]:
            c = r["result"].get("commit") or "not recorded"
            made_at[c] = made_at.get(c, 0) + 1
    extra.append("- the trials ran at commit " + ", ".join(f"`{c}` ({n})" for c, n in sorted(made_at.items())))
    with open(os.path.join(out, f"{which}.md"), "w") as f:
        f.write(header(title, command, methods, extra, commit) + body + "\n" +
                ("## Against the targets\n\n" + "\n".join(f"- {v}" for v in verdicts) + "\n\n" if verdicts else "") +
                "## Failures (the emulator's codes)\n\n" + failure_md(cs) + "\n## How the trials ended (the emulator's "
                "measures)\n\n" + process_md(cs))
    write_cells_csv(cs, os.path.join(out, f"{which}.csv"))
    png = plot_success(cs, methods, tasks, os.path.join(out, f"{which}_success.png"), title)
    return {"cells": {"/".join(k): dataclasses.asdict(c) for k, c in cs.items()}, "png": png, "verdicts": verdicts}


def targets(cs: dict, methods: list[Method], tasks) -> list[str]:
    """Issue 19's claims checked on the measured cells (reported, never tuned for)."""
    names = [m.name for m in methods]
    if "tao_force" not in names:
        return []
    out = []
    rich = [t for t in CONTACT_RICH if t in tasks]
    for s in SETTINGS:
        a = average(cs, "tao_force", s, rich)
        out.append(f"TAO-Force average {s.upper()} {a:.1f} % (target ≥ {TARGET_AVG[s]:.0f} %): "
                   f"{'met' if a >= TARGET_AVG[s] else 'NOT met'}")
    behind = []
    for t in tasks:
        for s in SETTINGS:
            ours = cs[("tao_force", t, s)]
            for n in names:
                other = cs[(n, t, s)]
                if n != "tao_force" and not other.na and other.trials and ours.trials and other.rate >= ours.rate:
                    behind.append(f"{t} {s.upper()}: {n} {other.rate:.1f} % ≥ TAO-Force {ours.rate:.1f} %")
    out.append("TAO-Force ahead of every baseline in every setting: " +
               ("met" if not behind else "NOT met (" + "; ".join(behind) + ")"))
    return out


# ------------------------------------------------------------------------------------------------ driver
DEFAULT_WEIGHTS = os.path.join(ROOT, "weights")
DEFAULT_RESULTS = os.path.join(ROOT, "results")
DEFAULT_CACHE = os.path.join(ROOT, "out", "eval")
TABLE1_METHODS = ("tao_force", "depost", "fvlmoe")
TABLE2_METHODS = ("base_forcectl", "tao_force")  # w/o F-FiLM (force heads, no force input) vs w/ F-FiLM


def table_specs(which: str, a) -> tuple[list[Method], list[str], list[pool.Spec]]:
    """The methods, tasks and trial specs of success table `which` under the command line's selection."""
    names, tasks = (TABLE3_METHODS, TASKS) if which == "table3" else (TABLE4_METHODS, TABLE4_TASKS)
    names = [n for n in names if not a.methods or n in a.methods]
    tasks = [t for t in tasks if not a.tasks or t in a.tasks]
    methods = find_methods(a.weights, names)
    return methods, tasks, trial_specs(methods, tasks, SETTINGS, a.trials, a.first_trial)


def sweep_both(a) -> float:
    """Tables III and IV's trials as one sweep, seed by seed (a trial they share runs once): stopped anywhere, both
    tables have every cell at the same count, give or take one. Returns its wall time [s]."""
    merged: dict[str, tuple[int, pool.Spec]] = {}
    for which in ("table3", "table4"):
        for s in table_specs(which, a)[2]:
            merged.setdefault(s.key, (s.params["seed"], s))
    specs = [s for _, s in sorted(merged.values(), key=lambda v: v[0])]  # stable: table order within a seed
    t0 = time.monotonic()
    run_trials(specs, a.cache, workers=a.workers, address=a.address, progress=not a.quiet, keep_logs=a.keep_logs)
    return time.monotonic() - t0


def sweep(which: str, a, command: str, log=print) -> dict:
    """One success table: its trials (cached, resumable) and its results files."""
    methods, tasks, specs = table_specs(which, a)
    t0 = time.monotonic()
    recs = run_trials(specs, a.cache, workers=a.workers, address=a.address, progress=not a.quiet,
                      keep_logs=a.keep_logs)
    wall = time.monotonic() - t0
    res = success_table(which, methods, tasks, recs, a.out, command, a.trials, wall, a.commit)
    log(f"{which}: {len(specs)} trials in {wall / 60:.1f} min wall -> {os.path.join(a.out, which + '.md')}")
    for v in res["verdicts"]:
        log(f"  {v}")
    return {"trials": len(specs), "wall_s": wall, "errors": sum(not r["ok"] for r in recs), **res}


def offline(which: str, a, command: str, log=print) -> dict:
    from host_policy.model.bundle import TrainedPolicy

    from . import eval_offline as off
    names = TABLE1_METHODS if which == "table1" else TABLE2_METHODS
    methods = find_methods(a.weights, [n for n in names if not a.methods or n in a.methods])
    t0 = time.monotonic()
    if which == "table1":
        root = off.heldout("blind_box", a.trajectories, a.cache, balanced=True, workers=a.workers,
                           address=a.address, progress=not a.quiet)
    else:
        root = off.heldout("peel", a.peel_episodes, a.cache, workers=a.workers, address=a.address,
                           progress=not a.quiet)
    results = []
    for m in methods:
        bundle = TrainedPolicy.load(m.path, backend="c")
        fr = off.Frames(root, bundle, os.path.join(a.cache, "image_cache"))
        results.append(off.table1(bundle, fr, a.trajectories) if which == "table1" else off.table2_predict(bundle, fr))
    if which == "table2":
        results = off.table2(results)
    wall = time.monotonic() - t0
    title = {"table1": "Table I — counterfactual force injection (Blind Box Sorting, held-out, emulated)",
             "table2": "Table II — contact-force prediction (Peeling Cucumber, held-out, emulated)"}[which]
    body = off.table1_md(results) if which == "table1" else off.table2_md(results)
    extra = [f"- held-out demonstrations: `{os.path.relpath(root, ROOT)}` (demo seeds from index "
             f"{off.HELDOUT_FIRST}; the default sets record from 0)", f"- wall time {wall / 60:.1f} min"]
    with open(os.path.join(a.out, f"{which}.md"), "w") as f:
        f.write(header(title, command, methods, extra, a.commit) + body + "\n" +
                table_verdicts(which, results))
    off.dump({"results": results}, os.path.join(a.out, f"{which}.json"))
    write_offline_csv(which, results, os.path.join(a.out, f"{which}.csv"))
    png = (off.plot_table1 if which == "table1" else off.plot_table2)(
        results, os.path.join(a.out, "fig3_counterfactual.png" if which == "table1" else "fig4_force_prediction.png"))
    log(f"{which}: {len(methods)} methods in {wall / 60:.1f} min -> {os.path.join(a.out, which + '.md')}, {png}")
    return {"results": results, "png": png, "wall_s": wall}


def table_verdicts(which: str, results: list[dict]) -> str:
    lines = ["## Against the targets", ""]
    if which == "table1":
        for r in results:
            if r["fusion"] == "FFILM":
                for cls in ("empty", "full"):
                    fr = r[cls]["flip_rate_pct"]
                    lines.append(f"- F-FiLM flip rate, {cls} episodes: {fr:.0f} % (target ≥ 90 %): "
                                 f"{'met' if fr >= 90 else 'NOT met'}")
    else:
        by = {r["fusion"] == "FFILM": r for r in results}
        if True in by and False in by:
            ratio = by[True]["force_mse"] / by[False]["force_mse"]
            lines.append(f"- force MSE with F-FiLM / without: {ratio:.2f} (the claim: a fraction, paper 0.12): "
                         f"{'met' if ratio < 1 else 'NOT met'}")
    return "\n".join(lines) + "\n"


def write_offline_csv(which: str, results: list[dict], path: str) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        if which == "table1":
            w.writerow(["method", "fusion", "episode", "seed", "paired_seed", "err_factual", "err_counterfactual",
                        "flipped"])
            for r in results:
                for x in r["rows"]:
                    w.writerow([r["method"], r["fusion"], "full" if x["full"] else "empty", x["seed"],
                                x["paired_seed"], f"{x['err_factual']:.6g}", f"{x['err_counterfactual']:.6g}",
                                int(x["flipped"])])
        else:
            w.writerow(["method", "fusion", "anchors", "force_mse_N2", "torque_mse_Nm2"])
            for r in results:
                w.writerow([r["method"], r["fusion"], r["anchors"], f"{r['force_mse']:.6g}", f"{r['torque_mse']:.6g}"])


def main(argv=None) -> int:
    import argparse
    import shlex
    import sys

    from .env import hil_ready
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("table", choices=("table1", "table2", "table3", "table4", "tables34", "all"),
                    help="tables34: Tables III and IV as one sweep, seed by seed (all: every table)")
    ap.add_argument("--weights", nargs="+", default=[DEFAULT_WEIGHTS],
                    help="weight files or folders of <name>.taow (default: the shipped weights/)")
    ap.add_argument("--trials", type=int, default=30, help="trials per cell of Tables III/IV (the paper: 30)")
    ap.add_argument("--first-trial", type=int, default=0, help="index of the first trial seed in the eval range")
    ap.add_argument("--trajectories", type=int, default=20, help="Table I: held-out trajectories, half of each can")
    ap.add_argument("--peel-episodes", type=int, default=10, help="Table II: held-out peeling episodes")
    ap.add_argument("--methods", nargs="+", default=None, help="only these weight names")
    ap.add_argument("--tasks", nargs="+", default=None, choices=TASKS, help="only these tasks (Tables III/IV)")
    ap.add_argument("--out", default=DEFAULT_RESULTS, help="results folder (tables, csv, plots)")
    ap.add_argument("--cache", default=DEFAULT_CACHE, help="trial cache and held-out demonstrations (resumable)")
    ap.add_argument("--workers", type=int, default=None, help="parallel episodes (default: cores; 0: no Ray)")
    ap.add_argument("--address", default=None, help="join this Ray cluster (default: a local one on 127.0.0.1)")
    ap.add_argument("--quiet", action="store_true", help="no progress bars")
    ap.add_argument("--keep-logs", action="store_true", help="keep each trial's LCM logs (tools/replay.py)")
    a = ap.parse_args(argv)
    if a.trials < 1 or a.trajectories < 2 or a.trajectories % 2 or a.peel_episodes < 1:
        ap.error("--trials >= 1, --trajectories even and >= 2, --peel-episodes >= 1")
    if not hil_ready("eval", a.address):
        return 2
    a.commit = commit_id()  # before any results file is (re)written: writing them makes the tree dirty
    os.makedirs(a.out, exist_ok=True)
    command = "tools/eval.py " + " ".join(shlex.quote(x) for x in (argv if argv is not None else sys.argv[1:]))
    tables = {"all": ("table1", "table2", "table3", "table4"), "tables34": ("table3", "table4")}.get(a.table, (a.table,))
    if "table3" in tables and "table4" in tables:
        both_s = sweep_both(a)  # the two tables below then find every trial in the cache
        print(f"eval: Tables III + IV sweep {both_s / 60:.1f} min wall")
    errors = 0
    for t in tables:
        r = sweep(t, a, command) if t in ("table3", "table4") else offline(t, a, command)
        errors += r.get("errors", 0)
    if errors:
        print(f"eval: {errors} trial(s) did not run through (counted as failures; their errors in the trial cache)",
              file=sys.stderr)
    return 0
