"""Demonstrations: scripted experts recorded through the whole HIL stack into LeRobot datasets (issue 16).
Front end: tools/make_demos.py (`make demos`).

    tools/make_demos.py                                   the default set (config/demos.toml) into out/demos
    tools/make_demos.py --tasks pump --episodes 4 --out /tmp/d
    tools/make_demos.py --address auto                    episodes on a running Ray cluster

Each episode is one HIL run (taohil.episode: emulator, firmware, the task's expert as the chunk source,
the LCM recorder) in a network namespace of its own, run as a Ray task by taohil.pool, converted by
host_policy.data.record into frames, and cached under <out>/cache/<task>/<variant>/<seed>/ (an interrupted
run resumes; --fresh records everything again). Then, per task, in seed order:
    <out>/<task>/                    the LeRobot dataset (meta/tao_episodes.jsonl: seed, outcome, failed flag);
                                     <task>_<variant>/ for --variant other than id
    <out>/contact_sheet_<task>.png   camera frames, the force, the contact label and force-critical segments
    <out>/summary.md, summary.json   episodes, frames, expert success, contact fraction per task
Seeds come from taohil.seeds.DEMO (evaluation draws from the disjoint EVAL range).
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import shutil
import sys
import time
import tomllib

from . import episode, pool, seeds
from .env import ROOT, hil_ready

CONFIG = os.path.join(ROOT, "config", "demos.toml")
DEFAULT_OUT = os.path.join(ROOT, "out", "demos")
# The firmware's lockstep watchdogs in recordings (defaults 3000, 250 and 100 ms). The SYNC and feedback timeouts
# together stay below the runner's 5 s SIGTERM grace: the firmware notices SIGTERM only between its bus waits (an
# episode that ends on its outcome costs the SYNC timeout in wall time at its end).
CHUNK_WAIT_MS = 20000
SYNC_TIMEOUT_MS = 1000
FEEDBACK_TIMEOUT_MS = 1000


def lockstep_watchdog_args() -> list[str]:
    """The episode runner's flags for those watchdogs (recordings and evaluation trials)."""
    return ["--chunk-wait-ms", str(CHUNK_WAIT_MS), f"--firmware-arg=--sync-timeout-ms={SYNC_TIMEOUT_MS}",
            f"--firmware-arg=--feedback-timeout-ms={FEEDBACK_TIMEOUT_MS}"]


ENTRY_KEYS = ("task", "scene", "instruction", "policy", "policy_args", "runner_args", "contact", "cameras",
              "truth_every", "timeout_s", "duration_s", "force_critical")


def task_scenes() -> dict[str, str]:
    """Every task that has a scene: the [task] name of each sim_ode/scenes/tasks/*.toml -> its path (relative to
    the repository). The tasks of other engineers (peel, cut, blind_box) join by adding their scene."""
    out = {}
    for path in sorted(glob.glob(os.path.join(episode.TASK_SCENES, "*.toml"))):
        name = episode.scene_task(path).get("name")
        if name:
            out[name] = os.path.relpath(path, ROOT)
    return out


def load_config(path: str = CONFIG) -> dict:
    """config/demos.toml with its entries completed: one entry per task scene (task_scenes()), plus the tables
    [tasks.NAME] add or override (an entry may name another task's scene, e.g. a deliberately wrong expert)."""
    with open(path, "rb") as f:
        cfg = tomllib.load(f)
    d = cfg.get("defaults", {})
    scenes = task_scenes()
    tables = cfg.get("tasks", {})
    entries = {}
    for name in list(scenes) + [n for n in tables if n not in scenes]:
        t = dict(tables.get(name, {}))
        unknown = set(t) - set(ENTRY_KEYS)
        if unknown:
            raise ValueError(f"{path}: [tasks.{name}] has unknown keys {sorted(unknown)} (known: {ENTRY_KEYS})")
        t.setdefault("task", name)
        if "scene" not in t:
            if t["task"] not in scenes:
                raise ValueError(f"{path}: [tasks.{name}]: task {t['task']!r} has no scene in "
                                 f"{os.path.relpath(episode.TASK_SCENES, ROOT)} (tasks with one: {sorted(scenes)})")
            t["scene"] = scenes[t["task"]]
        t.setdefault("instruction", episode.scene_task(os.path.join(ROOT, t["scene"])).get("instruction", ""))
        for k in ("policy", "policy_args", "runner_args", "contact", "cameras", "truth_every", "timeout_s",
                  "duration_s", "force_critical"):
            t.setdefault(k, d.get(k))
        entries[name] = t
    cfg["tasks"] = entries
    return cfg


def default_tasks(cfg: dict) -> list[str]:
    """[defaults] tasks, or every task that has a scene."""
    return list(cfg.get("defaults", {}).get("tasks") or task_scenes())


def _fill(words: list, **kw) -> list[str]:
    return [str(w).format(**kw) for w in words]


def episode_params(name: str, t: dict, variant: str, seed: int) -> dict:
    """Everything that decides one episode (the pool's spec params; a change re-records it)."""
    kw = {"seed": seed, "variant": variant, "task": t["task"]}
    return {"task": t["task"], "entry": name, "variant": variant, "seed": seed, "scene": t["scene"],
            "instruction": t["instruction"], "policy": t["policy"] or "",
            "policy_args": _fill(t["policy_args"] or [], **kw), "runner_args": _fill(t["runner_args"] or [], **kw),
            "contact": t["contact"] or "field:task_contact", "cameras": list(t["cameras"] or []),
            "truth_every": int(t["truth_every"] or episode.STATE_EVERY), "duration_s": t["duration_s"],
            "timeout_s": float(t["timeout_s"] or 600), "force_critical": dict(t["force_critical"] or {})}


def episode_specs(cfg: dict, tasks: list[str], n: int, first_seed: int = 0, variant: str = "id") -> list[pool.Spec]:
    unknown = [t for t in tasks if t not in cfg["tasks"]]
    if unknown:
        raise ValueError(f"unknown tasks {unknown}; there are {sorted(cfg['tasks'])} (scenes + config/demos.toml)")
    return [pool.Spec(f"{name}/{variant}/{seed:06d}", episode_params(name, cfg["tasks"][name], variant, seed))
            for name in tasks for seed in seeds.seeds(seeds.DEMO, n, first_seed)]


def episode_limit_s(t: dict) -> float:
    """A task entry's episode limit [s]: its duration_s, else its scene's (what the episode runner uses)."""
    if t["duration_s"]:
        return float(t["duration_s"])
    return episode.scene_duration(os.path.join(ROOT, t["scene"]))


def record_order(cfg: dict, tasks: list[str]) -> list[str]:
    """The order the tasks' episodes are handed to the workers: the longest episode limit first (ties as given).
    A task's dataset is encoded as soon as its last episode is in, beside the next tasks' recording; the last
    task's alone, on an otherwise idle machine. Longest first leaves the smallest dataset for last (the default
    set: pump's 7.8k frames, not wipe's 16k, whose encoding at the end took ~4 min of the 30)."""
    return sorted(tasks, key=lambda name: -episode_limit_s(cfg["tasks"][name]))


def record_config(p: dict):
    from host_policy.data.record import ForceCriticalRule, RecordConfig
    return RecordConfig(task=p["task"], variant=p["variant"], seed=p["seed"], instruction=p["instruction"],
                        contact=p["contact"], cameras=tuple(p["cameras"]), truth_every=p["truth_every"],
                        force_critical=ForceCriticalRule(**p["force_critical"]))


def runner_args(p: dict) -> list[str]:
    """The episode runner's command line (taohil.episode) of one episode: the task's scene, variant and seed,
    its expert (the runner's default for the task, or `policy`), the cameras."""
    # Lockstep's wall-clock watchdogs far beyond any scheduling stall of a loaded machine: a recording must be a
    # function of its seed (record.lockstep_broken refuses one where a watchdog fired anyway).
    args = ["--scene", os.path.join(ROOT, p["scene"]), "--variant", p["variant"], "--seed", str(p["seed"]),
            "--cameras", ",".join(p["cameras"]) or "off", "--truth-every", str(p["truth_every"]), "--no-plots",
            "--timeout", str(p["timeout_s"])] + lockstep_watchdog_args()
    args += ["--policy", p["policy"]] if p["policy"] else []
    args += [f"--policy-arg={a}" for a in p["policy_args"]]
    args += ["--duration", str(p["duration_s"])] if p["duration_s"] else []
    return args + p["runner_args"]


def record_episode(p: dict, workdir: str, keep_logs: bool = False) -> dict:
    """The pool's episode function: one HIL run in its own network namespace, converted into workdir/episode.npz."""
    from host_policy.data import record

    run_dir = os.path.join(workdir, "run")
    summary = episode.run_isolated(runner_args(p), run_dir, timeout_s=p["timeout_s"] + 60)
    st = summary["status"]
    if not st["ok"]:
        raise RuntimeError(f"the episode did not run through: {st['reason']}\n{st.get('tail', '')}")
    ep = record.episode_from_logs(run_dir, record_config(p))
    ep.save(os.path.join(workdir, "episode.npz"))
    if not keep_logs:
        for f in os.listdir(run_dir):
            if f.endswith(".lcmlog"):
                os.remove(os.path.join(run_dir, f))
    m = ep.meta
    return {k: m[k] for k in ("task", "variant", "seed", "success", "failed", "frames", "contact_fraction",
                              "force_critical_fraction", "expert")} | {"reason": m["outcome"]["reason"],
                                                                      "code": m["outcome"]["code"],
                                                                      "episode_wall_s": st["wall_s"]}


def record_episode_keep_logs(p: dict, workdir: str) -> dict:
    return record_episode(p, workdir, keep_logs=True)


def episode_file(cache: str, rec: dict) -> str:
    return os.path.join(cache, rec["key"], "episode.npz")


# -------------------------------------------------------------------------------------------- the outputs
def task_summary(task: str, recs: list[dict]) -> dict:
    ok = [r["result"] for r in recs if r["ok"]]
    frames = sum(r["frames"] for r in ok)
    return {"task": task, "episodes": len(ok), "errors": len(recs) - len(ok),
            "expert_success": sum(r["success"] for r in ok), "failed_kept": sum(r["failed"] for r in ok),
            "frames": frames,
            "contact_fraction": sum(r["contact_fraction"] * r["frames"] for r in ok) / frames if frames else 0.0,
            "force_critical_fraction": sum(r["force_critical_fraction"] * r["frames"] for r in ok) / frames
            if frames else 0.0,
            "seeds": [r["seed"] for r in ok], "failed_seeds": [r["seed"] for r in ok if r["failed"]],
            "error_keys": [r["key"] for r in recs if not r["ok"]],
            "attempted": len(recs), "expert_success_rate": (sum(r["success"] for r in ok) / len(recs)) if recs else 0.0}


def attempted(row: dict) -> int:
    return row["episodes"] + row["errors"]


def success_rate(row: dict) -> float:
    """Expert success [%] over every episode attempted: one that errored (did not run through) is a failure."""
    n = attempted(row)
    return 100.0 * row["expert_success"] / n if n else 0.0


def render_summary(rows: list[dict], wall_s: float, workers: str) -> str:
    head = "| task | episodes recorded | frames | expert success (of attempted) | failed (kept, flagged) | contact fraction | force-critical | errors |"
    lines = [head, "|" + "---|" * 8]
    for r in rows:
        n, rate = attempted(r), success_rate(r)
        lines.append(f"| {r['task']} | {r['episodes']} | {r['frames']} | {r['expert_success']}/{n} "
                     f"({rate:.1f} %) | {r['failed_kept']} | {r['contact_fraction']:.3f} | "
                     f"{r['force_critical_fraction']:.3f} | {r['errors']} |")
    lines.append(f"\n{sum(r['episodes'] for r in rows)} episodes in {wall_s:.0f} s wall ({workers}).")
    return "\n".join(lines) + "\n"


def print_summary(rows: list[dict]) -> None:
    from rich.console import Console
    from rich.table import Table
    tab = Table(title="demonstrations")
    for c in ("task", "episodes", "frames", "expert success", "failed (kept)", "contact fraction", "force-critical",
              "errors"):
        tab.add_column(c, justify="left" if c == "task" else "right")
    for r in rows:
        rate = success_rate(r)
        tab.add_row(r["task"], str(r["episodes"]), str(r["frames"]), f"{rate:.1f} %", str(r["failed_kept"]),
                    f"{r['contact_fraction']:.3f}", f"{r['force_critical_fraction']:.3f}", str(r["errors"]))
    Console().print(tab)


def contact_sheet(task: str, episodes: list, path: str) -> str:
    """Camera frames of the first episode (at the start, the first contact onset, mid-contact, the end) and, for
    each episode given, the compensated force with c_t shaded and the force-critical frames marked."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from .plots import shade_gate

    ep0 = episodes[0]
    cams = sorted(k for k in ep0.frames if k.startswith("observation.images."))
    c0 = ep0.frames["contact"][:, 0]
    on = np.nonzero(c0 > 0.5)[0]
    picks = [0, int(on[0]) if len(on) else 0, int(on[len(on) // 2]) if len(on) else 0, ep0.num_frames - 1]
    n_img = max(1, len(cams))
    fig = plt.figure(figsize=(12, 2.2 * n_img + 2.4 * len(episodes)))
    grid = fig.add_gridspec(n_img + len(episodes), len(picks), height_ratios=[1.1] * n_img + [1.0] * len(episodes))
    for r in range(n_img):
        for c, f in enumerate(picks):
            ax = fig.add_subplot(grid[r, c])
            ax.set_xticks([])
            ax.set_yticks([])
            if cams:
                ax.imshow(ep0.frames[cams[r]][f])
                ax.set_title(f"{cams[r].split('.')[-1]}  frame {f}  c={int(c0[f])}", fontsize=8)
            else:
                ax.text(0.5, 0.5, f"frame {f} (c={int(c0[f])})\nno camera features recorded", ha="center",
                        va="center", fontsize=8, transform=ax.transAxes)
    for i, ep in enumerate(episodes):
        ax = fig.add_subplot(grid[n_img + i, :])
        t = ep.frames["observation.cycle"][:, 0] * 1e-3
        w = ep.frames["observation.wrench"]
        c = ep.frames["contact"][:, 0] > 0.5
        shade_gate(ax, t, c)
        ax.plot(t, w[:, 2], lw=1.0, label="$F_z$ (compensated)")
        ax.plot(t, np.linalg.norm(w[:, :3], axis=1), lw=0.8, label="$|F|$")
        ax.plot(t, ep.frames["action.wrench_desired"][:, 2], lw=0.8, ls="--", label="$F^d_z$")
        fc = ep.frames["force_critical"][:, 0] > 0.5
        lo = ax.get_ylim()[0]
        ax.plot(t[fc], np.full(fc.sum(), lo), "|", color="crimson", ms=6, label="force-critical")
        m = ep.meta
        ax.set_title(f"seed {m['seed']}: {'success' if m['success'] else 'FAILED'} ({m['outcome']['reason']}); "
                     f"contact c_t shaded", fontsize=8)
        ax.set_ylabel("[N]")
        ax.grid(alpha=0.3)
        if i == 0:
            ax.legend(loc="upper right", fontsize=7, ncol=4)
    fig.axes[-1].set_xlabel("firmware time [s]")
    fig.suptitle(f"{task}: {episodes[0].meta['instruction']}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def dataset_name(task: str, variant: str) -> str:
    return task if variant == "id" else f"{task}_{variant}"


def assemble(out: str, cache: str, task: str, variant: str, recs: list[dict], sheet_episodes: int = 3) -> dict:
    """The task's LeRobot dataset from the cached episodes (seed order), its contact sheet; its summary row."""
    from host_policy.data import record
    done = sorted((r for r in recs if r["ok"]), key=lambda r: r["params"]["seed"])
    name = dataset_name(task, variant)
    row = task_summary(name, recs)
    if not done:
        return row
    root = os.path.join(out, name)
    row["dataset"] = root
    row["contact_sheet"] = os.path.join(out, f"contact_sheet_{name}.png")
    stamp = assembled_stamp(cache, done)
    stamp_path = os.path.join(cache, f"assembled_{name}.json")
    if os.path.exists(stamp_path) and os.path.exists(row["contact_sheet"]) and os.path.isdir(root):
        with open(stamp_path) as f:
            if json.load(f) == stamp:  # these very episode files, written already: nothing to encode again
                return row
    n = record.write_dataset(root, f"tao-force/{name}", (record.Episode.load(episode_file(cache, r)) for r in done))
    contact_sheet(task, [record.Episode.load(episode_file(cache, r)) for r in done[:sheet_episodes]],
                  row["contact_sheet"])
    assert n == len(done)
    with open(stamp_path, "w") as f:
        json.dump(stamp, f, indent=0)
    return row


def assembled_stamp(cache: str, done: list[dict]) -> list:
    """What a task's dataset is a function of: each episode's key, spec hash and its cached file's size and
    mtime (a re-recorded episode is a new file). Kept as <cache>/assembled_<name>.json: a run whose episodes all
    come from the cache unchanged does not encode the dataset again."""
    out = []
    for r in done:
        st = os.stat(episode_file(cache, r))
        out.append([r["key"], r["params_sha"], st.st_size, st.st_mtime_ns])
    return out


def make_demos(tasks: list[str], episodes: int, out: str, *, first_seed: int = 0, variant: str = "id",
               workers: int | None = None,
               address: str | None = None, fresh: bool = False, keep_logs: bool = False, config: str = CONFIG,
               progress: bool = True) -> dict:
    """Record, assemble, summarise (the module doc); returns the summary dict also written to summary.json."""
    cfg = load_config(config)
    specs = episode_specs(cfg, record_order(cfg, tasks), episodes, first_seed, variant)
    out = os.path.abspath(out)
    cache = os.path.join(out, "cache")
    if fresh:
        shutil.rmtree(cache, ignore_errors=True)
    t0 = time.monotonic()
    fn = record_episode_keep_logs if keep_logs else record_episode
    # Each task's dataset is written as soon as its last episode is in, while the others are still recorded.
    by_task: dict[str, list] = {t: [] for t in tasks}
    rows: dict[str, dict] = {}

    def on_record(rec: dict) -> None:
        t = rec["params"]["entry"]
        by_task[t].append(rec)
        if len(by_task[t]) == episodes:
            rows[t] = assemble(out, cache, t, variant, by_task[t])

    recs = pool.run(specs, fn, cache, workers=workers, address=address, on_record=on_record,
                    progress="demos" if progress else None)
    rows = [rows[t] for t in tasks]
    wall = time.monotonic() - t0
    how = f"Ray cluster {address}" if address else ("in-process" if workers == 0 else
                                                    f"local Ray, {workers or os.cpu_count()} workers")
    summary = {"tasks": rows, "wall_s": round(wall, 1), "workers": how,
               "episodes_per_task": episodes, "first_seed": first_seed, "variant": variant, "out": out,
               "errors": {r["key"]: r["error"] for r in recs if not r["ok"]}}
    with open(os.path.join(out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1, sort_keys=True)
    with open(os.path.join(out, "summary.md"), "w") as f:
        f.write(render_summary(rows, wall, how))
    return summary


def main(argv=None) -> int:
    cfg = load_config()
    d = cfg.get("defaults", {})
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--tasks", nargs="+", default=default_tasks(cfg),
                    help=f"tasks (default: {' '.join(default_tasks(cfg))}; all: {' '.join(cfg['tasks'])})")
    ap.add_argument("--episodes", type=int, default=d.get("episodes", 50), help="ID episodes per task")
    ap.add_argument("--first-seed", type=int, default=0, help="index of the first seed in the demo range")
    ap.add_argument("--variant", default="id", help="the tasks' condition (id, ood: needs runner_args that pass it on)")
    ap.add_argument("--out", default=DEFAULT_OUT)
    ap.add_argument("--workers", type=int, default=None, help="parallel episodes (default: cores; 0: no Ray)")
    ap.add_argument("--address", default=None, help="join this Ray cluster (default: a local one on 127.0.0.1)")
    ap.add_argument("--fresh", action="store_true", help="ignore the cache: record every episode again")
    ap.add_argument("--keep-logs", action="store_true", help="keep each run's LCM logs in the cache")
    a = ap.parse_args(argv)
    if not hil_ready("make_demos", a.address):
        return 2
    s = make_demos(a.tasks, a.episodes, a.out, first_seed=a.first_seed, variant=a.variant, workers=a.workers,
                   address=a.address,
                   fresh=a.fresh, keep_logs=a.keep_logs)
    print_summary(s["tasks"])
    print(f"{sum(r['episodes'] for r in s['tasks'])} episodes in {s['wall_s']} s wall ({s['workers']})")
    for r in s["tasks"]:
        if "dataset" in r:
            print(f"dataset: {r['dataset']}   contact sheet: {r['contact_sheet']}")
    for k, e in s["errors"].items():
        print(f"ERROR {k}: {e.strip().splitlines()[-1]}", file=sys.stderr)
    print(f"summary: {os.path.join(s['out'], 'summary.md')}")
    return 1 if s["errors"] else 0


if __name__ == "__main__":
    sys.exit(main())
