"""Where a trained policy parts from the task's scripted expert (issue 19's failure analysis). Both run the same
evaluation seed — the same drawn conditions, so the same first observation — as lockstep HIL episodes with logs
kept, and are compared in the tool's space: the tool centre point by FK of the joints (Pinocchio on the URDF
composed with the task's tool, host_policy.runtime.arm_ik), objects by the emulator's ground truth. The truth is
used here as the task outcome uses it: to judge afterwards, never as a policy input. Front end: tools/divergence.py.

Per seed:
  first_chunk_mm   distance between the last frames of the two first chunks in TCP space [mm]. Both come from
                   the observation of cycle 0, which is the same for both: the network's own error on an
                   observation like those it was trained on, before any closed-loop drift.
  target           the object the expert's tool touches at its first task contact (c_t), and the TCP's offset from
                   that object's origin then [mm]: the point the expert works at.
  closest_mm       the policy's closest approach to that point (TCP offset from the same object, at any time) [mm],
                   and the offset left there (x, y, z) [mm].
  drift_mm         the largest horizontal distance from that point over the episode [mm], of the policy, and
                   (drift_expert_mm) of the expert itself: its way there from the start pose.
  contact          share of the states with task contact c_t, expert and policy.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from . import episode, seeds
from .env import commit_id
from .evaluate import SETTINGS, TASKS, header, method, trial_args


def task_tool(task: str) -> str:
    """The tool the firmware and the FK use for a task (its scene's [task] firmware_tool)."""
    return episode.scene_task(episode.task_scene(task))["firmware_tool"]


def load_run(run_dir: str, ik) -> dict:
    """A run's chunks (the first per observed cycle) and, per ground-truth state of the right arm: the TCP
    position [m], each object's position [m] and robot contact, and the task contact c_t."""
    import lcm
    from tao import chunk_t, sim_truth_t
    chunks, truth = {}, []
    for ev in lcm.EventLog(os.path.join(run_dir, "all.lcmlog"), "r"):
        if ev.channel == "TAO_CHUNK_RIGHT":
            c = chunk_t.decode(ev.data)
            chunks.setdefault(c.obs_cycle, c)
        elif ev.channel == "TAO_SIM_TRUTH":
            t = sim_truth_t.decode(ev.data)
            if t.arm == chunk_t.ARM_RIGHT:
                truth.append(t)
    if not truth or not chunks:
        raise ValueError(f"{run_dir}: no ground truth or no chunk of the right arm in all.lcmlog")
    names = [o.name for o in truth[0].objects]
    return {"chunks": chunks, "names": names,
            "tcp": np.array([ik.fk(np.asarray(t.q[:7]))[0] for t in truth]),
            "objects": np.array([[o.p_world for o in t.objects] for t in truth]),         # (states, objects, 3)
            "robot_contact": np.array([[o.robot_contact for o in t.objects] for t in truth]),
            "contact": np.array([bool(t.task_contact) for t in truth])}


def chunk_end(c, ik) -> np.ndarray:
    return ik.fk(np.asarray(c.q_target[-1]))[0]


def compare(expert: dict, policy: dict, ik) -> dict:
    """The measures of the module docstring, from two loaded runs of the same seed."""
    first = min(set(expert["chunks"]) & set(policy["chunks"]))
    out = {"first_chunk_cycle": int(first),
           "first_chunk_mm": 1e3 * float(np.linalg.norm(chunk_end(policy["chunks"][first], ik) -
                                                        chunk_end(expert["chunks"][first], ik))),
           "contact_expert": float(expert["contact"].mean()), "contact_policy": float(policy["contact"].mean())}
    if not expert["contact"].any():
        return out | {"target": None}
    k = int(np.argmax(expert["contact"]))
    touched = [i for i, n in enumerate(expert["names"]) if expert["robot_contact"][k, i] and n != "table"]
    j = touched[0] if touched else int(np.argmax(expert["robot_contact"][k]))
    point = expert["tcp"][k] - expert["objects"][k, j]                    # the expert's working point on it
    off = policy["tcp"] - policy["objects"][:, j] - point                  # the policy's TCP from that point
    own = expert["tcp"] - expert["objects"][:, j] - point
    dist = np.linalg.norm(off, axis=1)
    i = int(np.argmin(dist))
    return out | {"target": expert["names"][j], "target_offset_mm": (1e3 * point).round(1).tolist(),
                  "closest_mm": 1e3 * float(dist[i]), "closest_offset_mm": (1e3 * off[i]).round(1).tolist(),
                  "drift_mm": 1e3 * float(np.linalg.norm(off[:, :2], axis=1).max()),
                  "drift_expert_mm": 1e3 * float(np.linalg.norm(own[:, :2], axis=1).max())}


def run_seed(weights: str, backend: str, task: str, setting: str, seed: int, workdir: str, ik) -> dict:
    """Expert and policy on one seed (each its own episode in its own network namespace) -> outcomes + measures."""
    runs, p = {}, {"task": task, "setting": setting, "seed": seed, "weights": weights, "backend": backend}
    for who, args in (("expert", trial_args(p, expert=True)), ("policy", trial_args(p))):
        d = os.path.join(workdir, f"{task}-{setting}-{seed}-{who}")
        s = episode.run_isolated(args, d)
        oc = s.get("outcome") or {}
        runs[who] = {"dir": d, "code": oc.get("code"), "success": bool(oc.get("success"))}
    m = compare(load_run(runs["expert"]["dir"], ik), load_run(runs["policy"]["dir"], ik), ik)
    return {"task": task, "setting": setting, "seed": seed, "expert": runs["expert"]["code"],
            "policy": runs["policy"]["code"], "policy_success": runs["policy"]["success"]} | m


def table_md(rows: list[dict]) -> str:
    f = lambda v: "–" if v is None else f"{v:.0f}"  # noqa: E731
    lines = ["| task | setting | seed | expert | policy | first chunk [mm] | expert's target (offset [mm]) | "
             "closest [mm] (offset x, y, z) | largest horizontal distance expert / policy [mm] | "
             "task contact expert / policy |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        tgt = f"{r['target']} {r['target_offset_mm']}" if r.get("target") else "– (no contact)"
        close = f"{f(r.get('closest_mm'))} {r.get('closest_offset_mm', '')}"
        drift = f"{f(r.get('drift_expert_mm'))} / {f(r.get('drift_mm'))}"
        lines.append(f"| {r['task']} | {r['setting']} | {r['seed']} | {r['expert']} | {r['policy']} | "
                     f"{f(r['first_chunk_mm'])} | {tgt} | {close} | {drift} | "
                     f"{100 * r['contact_expert']:.0f} % / {100 * r['contact_policy']:.0f} % |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    from host_policy.runtime.arm_ik import ArmIK
    from tao import chunk_t
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--weights", required=True, help="the policy's weight file (<name>.taow)")
    ap.add_argument("--backend", choices=("c", "torch"), default="c")
    ap.add_argument("--tasks", nargs="+", choices=TASKS, default=["pump"])
    ap.add_argument("--setting", choices=SETTINGS, default="id")
    ap.add_argument("--trials", type=int, default=3, help="seeds per task (the evaluation's, taohil.seeds.EVAL)")
    ap.add_argument("--first-trial", type=int, default=0)
    ap.add_argument("--out", default="out/divergence", help="runs (logs kept) and divergence.md / .json")
    a = ap.parse_args(argv)
    commit = commit_id()  # before anything is written (a results folder inside the tree would dirty it)
    try:
        m = method(a.weights)  # a broken or missing weight file is refused before any episode runs
    except (OSError, ValueError, KeyError) as e:
        ap.error(f"--weights {a.weights}: {e!r}")
    rows = []
    for task in a.tasks:
        ik = ArmIK(chunk_t.ARM_RIGHT, task_tool(task))
        for seed in seeds.seeds(seeds.EVAL, a.trials, a.first_trial):
            rows.append(run_seed(a.weights, a.backend, task, a.setting, seed, os.path.abspath(a.out), ik))
            print(table_md(rows[-1:]).splitlines()[-1], flush=True)
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, "divergence.json"), "w") as f:
        json.dump(rows, f, indent=1)
    command = f"tools/divergence.py {' '.join(sys.argv[1:] if argv is None else argv)}"
    with open(os.path.join(a.out, "divergence.md"), "w") as f:
        f.write(header(f"Where `{m.name}` parts from the expert", command, [m], commit=commit,
                       extra=["- measures: taohil/divergence.py's docstring; ground truth used to judge only"]) +
                table_md(rows))
    print(f"-> {os.path.join(a.out, 'divergence.md')}")
    return 0
