"""The offline analyses of the paper's §IV (issue 19), on held-out demonstrations: Table I (counterfactual force
injection, Blind Box Sorting) and Table II (contact-force prediction, Peeling Cucumber), with their figures
(Fig. 3 and Fig. 4 alike). Front end: tools/eval.py table1 | table2.

Held-out demonstrations are recorded by the demo pipeline itself (taohil.demos, the task's expert through the
whole HIL stack) from seeds the default sets never use (HELDOUT_FIRST onwards in taohil.seeds.DEMO; `make demos`
records from index 0), cached under <cache>/heldout_<task>/. The models see exactly what the policy node would
build from those frames (the dataset's rows through the bundle's own ObservationBuilder and statistics, the images
through the same resize); the noise of each chunk is seeded as the node seeds it, from (episode seed, cycle).
Which can is full (the task's `task.fill[0]` condition) and the routes are ground truth: the analysis uses them to
choose and label trajectories, never as a model input.
"""
from __future__ import annotations

import dataclasses
import json
import os

import numpy as np

from . import demos as demos_mod

HELDOUT_FIRST = 9000  # index into taohil.seeds.DEMO of the first held-out analysis seed (9000..9999)
JOINT2 = 1  # "Joint 2" of the paper's Fig. 3: the arm's second joint (shoulder), action column 1
DIVERGE_RAD = 0.02  # class means of joint 2 further apart than this: the routes have begun to diverge
P_CONTACT_ANCHOR = 0.8  # Table II: anchors inside intervals with predicted p_c >= 0.8
ANCHORS_PER_EPISODE = 20  # Table II: anchors drawn uniformly from each episode's p_c >= 0.8 frames

PAPER_TABLE1 = {  # episode -> method -> (trajectory error factual, counterfactual, flip rate %)
    "empty": {"F-FiLM": (0.0001, 0.0186, 90), "DePost": (0.0005, 0.0056, 20), "FVLMoE": (0.0005, 0.0005, 0)},
    "full": {"F-FiLM": (0.0001, 0.0302, 100), "DePost": (0.0002, 0.0326, 90), "FVLMoE": (0.0001, 0.0036, 10)},
}
PAPER_TABLE2 = {"w/o F-FiLM": (35.097, 0.653), "w/ F-FiLM": (4.098, 0.070)}
FUSION_TITLE = {"FFILM": "F-FiLM", "DEPOST": "DePost", "FVLMOE": "FVLMoE", "NOFORCE": "no force"}


# ---------------------------------------------------------------------------------------- held-out data
def heldout(task: str, n: int, cache: str, *, balanced: bool = False, workers=None, address=None,
            progress: bool = True) -> str:
    """The held-out demonstration dataset of `task` with at least `n` recorded episodes (its root). balanced: at
    least n/2 full and n/2 empty cans (Blind Box Sorting), recording n/2 more seeds at a time, up to 4 n."""
    out = os.path.join(cache, f"heldout_{task}")
    size_file = os.path.join(out, "heldout_size.json")  # how many seeds it took last time (balanced): start there,
    m = n                                                # not re-encode the dataset at each smaller size again
    if balanced and os.path.exists(size_file):
        with open(size_file) as f:
            m = max(n, min(4 * n, int(json.load(f).get(str(n), n))))
    while True:
        demos_mod.make_demos([task], m, out, first_seed=HELDOUT_FIRST, workers=workers, address=address,
                             progress=progress)
        root = os.path.join(out, task)
        if not balanced:
            return root
        from host_policy.data.dataset import DemoSet
        counts = np.bincount([int(is_full(e.record)) for e in DemoSet(root, log=lambda _: None).episodes], minlength=2)
        if counts.min() >= n // 2:
            with open(size_file, "w") as f:
                json.dump({str(n): m}, f)
            return root
        if m >= 4 * n:
            raise RuntimeError(f"{task}: {counts[1]} full and {counts[0]} empty cans in {m} held-out episodes; "
                               f"{n // 2} of each needed")
        m += max(1, n // 2)


def is_full(record: dict) -> bool:
    """The blind box's can is full (task.fill[0] >= 0.5, sim_ode/scenes/tasks/blind_box.toml) — ground truth."""
    for c in record["outcome"]["conditions"]:
        if c.startswith("task.fill[0]"):
            return float(c.split("=")[1]) >= 0.5
    raise ValueError(f"episode seed {record.get('seed')}: no task.fill[0] among its conditions")


class Frames:
    """A held-out dataset's rows as one bundle's inputs (the node's observation, built by the bundle's builder)."""

    def __init__(self, root: str, bundle, cache_dir: str):
        from host_policy.data.dataset import DemoSet, TrainFrames
        self.demos = DemoSet(root, log=lambda _: None)
        images = self.demos.image_cache(bundle.spec, cache_dir, progress=False)
        self.tf = TrainFrames(self.demos, self.demos.episodes, bundle.builder, images, bundle.cfg.chunk_k)
        self.bundle = bundle
        self.f = self.demos.frames
        self._sample = {int(r): i for i, r in enumerate(self.tf.rows)}

    def obs(self, row: int) -> dict:
        b = self.tf.batch(np.array([self._sample[row]]))
        return {k: b[k][0] for k in ("images", "text", "wrench", "wrench_hist", "state")}

    def predict(self, obs: dict, seed: int, row: int):
        from host_policy.runtime.policy_node import chunk_seed
        return self.bundle.predict(obs, chunk_seed(seed, int(self.f["observation.cycle"][row])))


# -------------------------------------------------------------------------------- Table I: counterfactual
@dataclasses.dataclass
class Trajectory:
    seed: int
    full: bool
    start: int  # first row
    length: int
    close: int  # frame of the grasp (the gripper target closes)

    def rows(self, a: int, k: int) -> np.ndarray:
        return self.start + np.minimum(np.arange(a, a + k), self.length - 1)


def trajectories(demos, n: int) -> list[Trajectory]:
    """The first n/2 empty and n/2 full held-out episodes in seed order."""
    act = demos.frames["action"]
    out = {False: [], True: []}
    for e in sorted(demos.episodes, key=lambda e: e.record["seed"]):
        full = is_full(e.record)
        if len(out[full]) < n // 2:
            g = act[e.start:e.start + e.length, -1]
            close = int(np.argmax(g < 0.5 * g.max()))
            out[full].append(Trajectory(int(e.record["seed"]), full, e.start, e.length, close))
    if min(len(v) for v in out.values()) < n // 2:
        raise ValueError(f"{len(out[True])} full and {len(out[False])} empty episodes; {n // 2} of each needed")
    return out[False] + out[True]


def divergence(demos, trajs: list[Trajectory], k: int) -> tuple[int, dict]:
    """The decision anchor's offset from the grasp: the first frame after it at which the two classes' mean
    joint-2 actions (aligned on the grasp) are further apart than DIVERGE_RAD; and the class means over the
    anchor's chunk window (offsets d .. d+k-1), the routes the flip is judged against."""
    a2 = demos.frames["action"][:, JOINT2]
    span = min(t.length - t.close for t in trajs)
    mean = {c: np.mean([a2[t.start + t.close:t.start + t.close + span] for t in trajs if t.full == c], axis=0)
            for c in (False, True)}
    far = np.flatnonzero(np.abs(mean[True] - mean[False]) > DIVERGE_RAD)
    if not len(far):
        raise ValueError(f"the full and empty routes never diverge by {DIVERGE_RAD} rad in joint 2")
    d = int(far[0])
    route = {c: np.array([mean[c][min(d + i, span - 1)] for i in range(k)]) for c in (False, True)}
    return d, route


def nearer_route(chunk: np.ndarray, route: dict, cls: bool) -> bool:
    """The chunk's joint-2 motion is nearer (MSE) the class `cls` route's than the other's, both taken relative to
    their first frame: episodes differ in joint 2 by a few centiradians where the routes are still together, so
    absolute values would judge the offset rather than where the chunk heads."""
    rel = chunk - chunk[0]
    d = {c: float(np.mean((rel - (route[c] - route[c][0])) ** 2)) for c in (False, True)}
    return d[cls] < d[not cls]


def counterfactual_obs(fr: Frames, own_row: int, other_row: int) -> dict:
    """The observation at own_row with the force signature (current wrench and the wrench history) of other_row:
    vision, state and instruction stay the trajectory's own."""
    o = fr.obs(own_row)
    other = fr.obs(other_row)
    o["wrench"], o["wrench_hist"] = other["wrench"].copy(), other["wrench_hist"].copy()
    return o


def table1(bundle, fr: Frames, n: int = 20) -> dict:
    """Per trajectory: the joint-2 chunk at the anchor under the factual and the swapped force signature (each
    empty trajectory paired with the full one of the same rank, and back); trajectory error = MSE [rad^2] of the
    chunk's joint 2 vs the trajectory's recorded actions; flipped = the counterfactual chunk's motion nearer the
    other class's route than its own (nearer_route)."""
    k = bundle.cfg.chunk_k
    trajs = trajectories(fr.demos, n)
    d, route = divergence(fr.demos, trajs, k)
    a2 = fr.f["action"][:, JOINT2]
    empties, fulls = [t for t in trajs if not t.full], [t for t in trajs if t.full]
    pairs = list(zip(empties, fulls)) + list(zip(fulls, empties))
    rows = []
    for own, other in pairs:
        r_own, r_other = own.start + min(own.close + d, own.length - 1), other.start + min(other.close + d,
                                                                                            other.length - 1)
        gt = a2[own.rows(own.close + d, k)]
        fact = fr.predict(fr.obs(r_own), own.seed, r_own).q_target[:, JOINT2]
        cf = fr.predict(counterfactual_obs(fr, r_own, r_other), own.seed, r_own).q_target[:, JOINT2]
        rows.append({"seed": own.seed, "full": own.full, "paired_seed": other.seed, "anchor_row": r_own,
                     "err_factual": float(np.mean((fact - gt) ** 2)), "err_counterfactual": float(np.mean((cf - gt) ** 2)),
                     "flipped": nearer_route(cf, route, not own.full),
                     "factual_on_own_route": nearer_route(fact, route, own.full),
                     "gt": gt.tolist(), "factual": fact.tolist(), "counterfactual": cf.tolist()})
    out = {"method": bundle.name, "fusion": bundle.cfg.variant.name, "anchor_offset_frames": d, "rows": rows,
           "route_empty": route[False].tolist(), "route_full": route[True].tolist()}
    for cls in ("empty", "full"):
        sel = [r for r in rows if r["full"] == (cls == "full")]
        out[cls] = {"n": len(sel), "err_factual": float(np.mean([r["err_factual"] for r in sel])),
                    "err_counterfactual": float(np.mean([r["err_counterfactual"] for r in sel])),
                    "flip_rate_pct": 100.0 * float(np.mean([r["flipped"] for r in sel])),
                    "factual_on_own_route_pct": 100.0 * float(np.mean([r["factual_on_own_route"] for r in sel]))}
    return out


def table1_md(results: list[dict]) -> str:
    lines = ["| Episode | Method | Force input | Trajectory error [rad²] | Flip rate | paper: error | paper: flip |",
             "|---|---|---|---|---|---|---|"]
    for cls, other in (("empty", "full"), ("full", "empty")):
        for r in results:
            t = FUSION_TITLE.get(r["fusion"], r["fusion"])
            p = PAPER_TABLE1[cls].get(t, (float("nan"),) * 3)
            c = r[cls]
            lines.append(f"| {cls.title()} (n={c['n']}) | {t} (`{r['method']}`) | {cls.title()} (factual) | "
                         f"{c['err_factual']:.4f} | – | {p[0]:.4f} | – |")
            lines.append(f"| | | {other.title()} (swapped) | {c['err_counterfactual']:.4f} | "
                         f"**{c['flip_rate_pct']:.0f} %** | {p[1]:.4f} | {p[2]:.0f} % |")
    lines.append(f"\nAnchor: the grasp + {results[0]['anchor_offset_frames']} frames (where the full and empty mean "
                 f"joint-2 routes part by > {DIVERGE_RAD} rad); error: MSE of the {len(results[0]['rows'][0]['gt'])}-frame "
                 "joint-2 chunk against the trajectory's recorded actions; flip: the swapped-force chunk's motion (relative "
                 "to its first frame) nearer the other class's mean route than its own. Factual chunks on their own route: " +
                 ", ".join(f"{FUSION_TITLE.get(r['fusion'], r['fusion'])} {r['empty']['factual_on_own_route_pct']:.0f} % "
                           f"empty / {r['full']['factual_on_own_route_pct']:.0f} % full" for r in results) + ".")
    return "\n".join(lines) + "\n"


def plot_table1(results: list[dict], path: str) -> str:
    """Fig. 3 alike: joint-2 chunks at the anchor of the first empty and first full trajectory, factual vs
    counterfactual, beside the recorded trajectory, one panel per method."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, len(results), figsize=(4 * len(results), 5.2), squeeze=False, sharey=True)
    for j, r in enumerate(results):
        for i, full in enumerate((False, True)):
            ax = axes[i, j]
            row = next(x for x in r["rows"] if x["full"] == full)
            ax.plot(row["gt"], "k-", lw=1.5, label="recorded")
            ax.plot(row["factual"], "-", color="tab:blue", label="factual force")
            ax.plot(row["counterfactual"], "--", color="tab:red", label="swapped force")
            ax.plot(r["route_empty"], ":", color="tab:green", lw=0.8, label="empty route (mean)")
            ax.plot(r["route_full"], ":", color="tab:purple", lw=0.8, label="full route (mean)")
            ax.set_title(f"{FUSION_TITLE.get(r['fusion'], r['fusion'])}: {'full' if full else 'empty'} can, "
                         f"seed {row['seed']}", fontsize=8)
            ax.grid(alpha=0.3)
            if j == 0:
                ax.set_ylabel("joint 2 target [rad]")
            if i == 1:
                ax.set_xlabel("chunk frame (30 Hz)")
    axes[0, -1].legend(fontsize=6)
    fig.suptitle("Counterfactual force injection at the decision anchor (Blind Box Sorting)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


# ---------------------------------------------------------------------------- Table II: force prediction
def table2_predict(bundle, fr: Frames) -> dict:
    """Every frame of every held-out episode through the bundle: its p_c and the first frame of its desired-force
    chunk, beside the recorded wrench (the training's force target F*_t) and the emulator's contact label."""
    w = fr.f["observation.wrench"]
    eps = []
    for e in fr.demos.episodes:
        rows = np.arange(e.start, e.start + e.length)
        p, f0 = np.zeros(len(rows)), np.zeros((len(rows), 6))
        for i, r in enumerate(rows):
            c = fr.predict(fr.obs(int(r)), int(e.record["seed"]), int(r))
            p[i], f0[i] = c.p_contact, c.wrench_d[0]
        eps.append({"seed": int(e.record["seed"]), "frames": len(rows), "p_contact": p.tolist(),
                    "force_pred": f0.tolist(), "force_gt": w[rows].tolist(),
                    "contact": fr.f["contact"][rows].astype(float).tolist()})
    return {"method": bundle.name, "fusion": bundle.cfg.variant.name, "episodes": eps}


def table2(results: list[dict], seed: int = 0, anchors: int = ANCHORS_PER_EPISODE) -> list[dict]:
    """Anchors drawn uniformly (a generator seeded by `seed`) from each episode's frames where the F-FiLM model
    (TAO-Force: the method the protocol is defined on) predicts p_c >= 0.8, the same anchors for every method, so
    that with and without F-FiLM are compared on the same frames (a network without force input may never reach
    0.8 itself: its own p_c is kept beside). MSE of (Fx, Fy, Fz) [N^2] and (Tx, Ty, Tz) [Nm^2] of the chunk's
    first frame against the recorded wrench at the anchor."""
    ref = next((r for r in results if r["fusion"] == "FFILM"), results[0])
    rng = np.random.default_rng(seed)
    picks = []
    for ep in ref["episodes"]:
        cand = np.flatnonzero(np.array(ep["p_contact"]) >= P_CONTACT_ANCHOR)
        picks.append(np.sort(rng.choice(cand, size=min(anchors, len(cand)), replace=False)) if len(cand) else cand)
    out = []
    for r in results:
        err_f, err_t, own = [], [], []
        for ep, pick in zip(r["episodes"], picks):
            f0, gt = np.array(ep["force_pred"]), np.array(ep["force_gt"])
            err_f += list(np.mean((f0[pick, :3] - gt[pick, :3]) ** 2, axis=1))
            err_t += list(np.mean((f0[pick, 3:] - gt[pick, 3:]) ** 2, axis=1))
            ep["anchor_frames"], ep["anchors"] = pick.tolist(), len(pick)
            own.append(float(np.mean(np.array(ep["p_contact"]) >= P_CONTACT_ANCHOR)))
        out.append(dict(r, anchors=len(err_f), anchors_from=ref["method"],
                        force_mse=float(np.mean(err_f)) if err_f else float("nan"),
                        torque_mse=float(np.mean(err_t)) if err_t else float("nan"),
                        own_p_ge_08_fraction=float(np.mean(own)) if own else 0.0))
    return out


def table2_md(results: list[dict]) -> str:
    lines = ["| Method | Force MSE [N²] | Torque MSE [N²m²] | anchors | frames with own p_c ≥ 0.8 | paper: force | "
             "paper: torque |", "|---|---|---|---|---|---|---|"]
    for r in results:
        label = "w/ F-FiLM" if r["fusion"] == "FFILM" else "w/o F-FiLM"
        p = PAPER_TABLE2[label]
        lines.append(f"| {label} (`{r['method']}`) | {r['force_mse']:.3f} | {r['torque_mse']:.5f} | {r['anchors']} | "
                     f"{100 * r['own_p_ge_08_fraction']:.0f} % | {p[0]:.3f} | {p[1]:.3f} |")
    lines.append(f"\nAnchors: up to {ANCHORS_PER_EPISODE} per held-out episode, drawn uniformly from the frames where "
                 f"`{results[0]['anchors_from']}` predicts a contact probability ≥ {P_CONTACT_ANCHOR}, the same for "
                 "every row; the prediction is the first frame of the desired-force chunk, the truth the recorded "
                 "compensated wrist wrench at that frame.")
    return "\n".join(lines) + "\n"


def plot_table2(results: list[dict], path: str) -> str:
    """Fig. 4 alike: predicted vs recorded force and torque over the first held-out peeling episode, p_c >= 0.8
    shaded, one row per method."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = ("Fx", "Fy", "Fz", "Tx", "Ty", "Tz")
    fig, axes = plt.subplots(len(results), 6, figsize=(16, 2.6 * len(results)), squeeze=False, sharex=True)
    for i, r in enumerate(results):
        ep = r["episodes"][0]
        t = np.arange(ep["frames"]) / 30.0
        gt, pr, p = np.array(ep["force_gt"]), np.array(ep["force_pred"]), np.array(ep["p_contact"])
        for j in range(6):
            ax = axes[i, j]
            ax.fill_between(t, 0, 1, where=p >= P_CONTACT_ANCHOR, color="0.9", transform=ax.get_xaxis_transform())
            ax.plot(t, gt[:, j], "k-", lw=1.0, label="recorded")
            ax.plot(t, pr[:, j], "-", color="tab:red", lw=0.9, label="predicted (chunk frame 0)")
            ax.set_title(f"{'w/ F-FiLM' if r['fusion'] == 'FFILM' else 'w/o F-FiLM'}: {names[j]}", fontsize=8)
            ax.grid(alpha=0.3)
            if i == len(results) - 1:
                ax.set_xlabel("t [s]")
        axes[i, 0].set_ylabel("[N] / [Nm]")
    axes[0, -1].legend(fontsize=6)
    fig.suptitle(f"Contact-force prediction, held-out peeling episode seed {results[0]['episodes'][0]['seed']} "
                 f"(shaded: predicted p_c ≥ {P_CONTACT_ANCHOR})", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def dump(obj: dict, path: str) -> None:
    with open(path, "w") as f:
        json.dump(obj, f, indent=1)
