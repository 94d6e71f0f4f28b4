"""Admittance and gate tuning against the ODE emulator through the real firmware (lockstep HIL episodes). Front
end: tools/tune_gains.py.

    tools/tune_gains.py step --experiment contact --surface stiff --set admittance.D[2]=250
    tools/tune_gains.py sweep --param admittance.D --axis z --values 80 150 300 --surface compliant stiff
    tools/tune_gains.py sweep --param admittance.K --axis rx --values 2 5 10 --experiment free
    tools/tune_gains.py sweep --param gate.eta --values 0.3 0.6 0.9 --experiment gate
    tools/tune_gains.py autotune                  -> out/tune/autotune/tuned.toml + report.png

Experiments (one lockstep episode each: tools/hil_run.py with tools/program_policy.py as the chunk source, the
config under test written as a TOML the firmware's loader validates):
  contact  (z, the surface normal) the tool rests on the surface (reference anchored at its top), the gate opens,
           F_d ramps to F0, then steps F0 -> F1: the force-step response of F_ext,z. Surfaces: compliant
           (tools/hil_scenes/press_pad.toml, foam 2 kN/m) and stiff (press_stiff.toml, 20 kN/m).
  free     (any axis x y z rx ry rz) gate on in free space (tools/hil_scenes/free_right.toml), a step of F_d on
           the axis: the displacement response of the controller point (FK of the measured q), ideal -F_d/K.
  gate     (gate.eta, gate.blend_time) the reference descends from 2 cm above to 4 mm below the surface while
           p_c ramps 0 -> 1 (the gate opens at p_c = eta: late means the tool meets the surface in position
           control), presses with F0, then p_c drops to 0 and the residual is blended out over blend_time.
Metrics per run: rise time (10-90 %), overshoot (past the final value, % of the step), settling time (last exit
from +-5 % of the step around the final value), steady-state error (final value - target; contact: F_ext - F_d,
which the anchor stiffness sets to K (x - x_d)), ITAE (integral of t |y - target| / |step|), peak contact force
at entry, command-step bound (max |q_cmd(k) - q_cmd(k-1)| over joints and cycles, against qd_max dt), faults,
contact lost, stable (no fault, no loss of contact, settled within the window). The gate experiment's own: when
the gate opened and the tool first touched (touched in position control if before), the entry peak, the residual
at the gate's close, the recovery time (close -> the command is the position reference again: blend_time) and the
largest command step from the close on.

autotune: minimises the sum over both surfaces of the contact step's ITAE over the z axis's damping (and
virtual mass with --tune M D), subject to overshoot <= --max-overshoot on each surface and stability (a run
that faults, loses contact or does not settle is infeasible): a log-spaced scan, then golden-section refinement
on the best bracket; writes the chosen gains into a config (validated by the firmware's loader) and a report PNG.
Episodes run one after another (one network namespace, one lockstep clock); --jobs N runs N at a time, each in
its own network namespace (only when this tool itself is not already inside one).
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import dataclasses
import json
import math
import os
import sys
import tomllib

import numpy as np

from . import config_edit, hil_log
from .config_edit import apply_overrides, current_values
from .env import ROOT, in_netns
from .episode import DEFAULT_CONFIG, SCENES as SCENE_DIR, surface_top
from .programs import run_program

SCENES = {"compliant": os.path.join(SCENE_DIR, "press_pad.toml"),
          "stiff": os.path.join(SCENE_DIR, "press_stiff.toml"),
          "free": os.path.join(SCENE_DIR, "free_right.toml")}
AXES = ["x", "y", "z", "rx", "ry", "rz"]
WHO = "tools/tune_gains.py"


# ---------- programs ----------

@dataclasses.dataclass
class Setup:
    """Joint-space waypoints of the experiments (position IK of the tool centre, orientation kept)."""
    q0: np.ndarray
    surface_z: float | None
    ik: object

    @classmethod
    def of_scene(cls, scene: str, tool: str = "eraser"):
        from host_policy.runtime.arm_ik import ArmIK
        with open(scene, "rb") as f:
            q0 = np.array(tomllib.load(f)["robot"]["q0"], dtype=float)
        return cls(q0, surface_top(scene), ArmIK(0, tool))

    def q_at_height(self, dz_surface: float) -> list[float]:
        p0, R0 = self.ik.fk(self.q0)
        return self.ik.solve(self.q0, np.array([p0[0], p0[1], self.surface_z + dz_surface]), R0).tolist()


def axis_wrench(axis: int, magnitude: float) -> list[float]:
    w = [0.0] * 6
    w[axis] = magnitude
    return w


def contact_program(s: Setup, f0: float, f1: float, t_step: float = 2.5) -> tuple[dict, dict]:
    """Rest on the surface (anchor at its top), gate on, F_d -> F0, then the step F0 -> F1 at `t_step` after."""
    q_s = s.q_at_height(0.0)
    segs = [{"duration": 0.3, "p_contact": 0.0},
            {"duration": 2.0, "q": q_s},
            {"duration": 0.5},
            {"duration": 1.0, "p_contact": 1.0, "wrench": axis_wrench(2, f0), "wrench_shape": "minjerk"},
            {"duration": 1.5},
            {"duration": t_step, "wrench": axis_wrench(2, f1)}]
    t_entry = 0.3 + 2.0 + 0.5
    return {"model_id": "tune-contact", "segments": segs}, {"t_entry": t_entry, "t_step": t_entry + 2.5,
                                                               "duration": t_entry + 2.5 + t_step}


def response_window(M: float, D: float, K: float, lo: float = 2.0, hi: float = 15.0) -> float:
    """Long enough for the free-space admittance M s^2 + D s + K to settle: 6 time constants of its slowest
    pole (overdamped: the slow real root; underdamped: 1/(zeta omega_n)), within [lo, hi] s."""
    roots = np.roots([M, D, K]) if K > 0 else np.array([-D / M])
    slow = float(np.min(-roots.real))
    return float(min(max(6.0 / slow, lo), hi)) if slow > 0 else hi


def free_program(s: Setup, axis: int, magnitude: float, t_resp: float = 4.0) -> tuple[dict, dict]:
    segs = [{"duration": 0.5, "p_contact": 0.0, "q": s.q0.tolist()},
            {"duration": 0.5, "p_contact": 1.0},
            {"duration": t_resp, "wrench": axis_wrench(axis, magnitude)}]
    return {"model_id": "tune-free", "segments": segs}, {"t_step": 1.0, "duration": 1.0 + t_resp}


def gate_program(s: Setup, f0: float) -> tuple[dict, dict]:
    q_hi, q_lo = s.q_at_height(0.02), s.q_at_height(-0.004)
    segs = [{"duration": 0.3, "p_contact": 0.0},
            {"duration": 1.5, "q": q_hi},
            {"duration": 2.0, "q": q_lo, "p_contact": [0.0, 1.0], "wrench": axis_wrench(2, f0),
             "wrench_shape": "minjerk"},
            {"duration": 1.5, "p_contact": 1.0},
            {"duration": 1.5, "q": q_hi, "p_contact": 0.0, "wrench": [0.0] * 6},
            {"duration": 1.0}]
    return {"model_id": "tune-gate", "segments": segs}, {"t_descend": 1.8, "t_release": 5.3, "duration": 7.3}


# ---------- metrics ----------

def step_metrics(t, y, t_step, y0, target, band=0.05, tail_s=0.3):
    """Response y(t) to a step of the target from y0 to `target` at t_step (see the module doc)."""
    sel = t >= t_step
    tt, yy = t[sel] - t_step, y[sel]
    step = target - y0
    if len(tt) < 10 or abs(step) < 1e-12:
        return {}
    y_final = float(np.mean(yy[tt >= tt[-1] - tail_s]))
    r = (yy - y0) / (y_final - y0) if abs(y_final - y0) > 1e-12 else np.zeros_like(yy)
    i10, i90 = np.argmax(r >= 0.1), np.argmax(r >= 0.9)
    rise = float(tt[i90] - tt[i10]) if r.max() >= 0.9 else float("nan")  # of the change actually reached
    over = max(0.0, float(np.max((yy - y_final) / step))) * 100.0
    outside = np.flatnonzero(np.abs(yy - y_final) > band * abs(step))
    settle = float(tt[outside[-1]]) if outside.size else 0.0
    dt = np.diff(tt, prepend=tt[0])
    itae = float(np.sum(tt * np.abs(yy - target) * dt) / abs(step))
    tail = yy[tt >= tt[-1] - tail_s]
    return {"rise_s": rise, "overshoot_pct": over, "settling_s": settle, "ss_error": y_final - target,
            "final": y_final, "itae": itae, "settled": bool(settle < tt[-1] - tail_s and
                                                           np.ptp(tail) < 2 * band * abs(step))}


def step_time(t, target, t_nominal: float) -> float:
    """When the target (as the firmware's reference processor delivered it) starts to change, near t_nominal."""
    i0 = int(np.searchsorted(t, t_nominal - 0.2))
    moved = np.flatnonzero(np.abs(target[i0:] - target[i0]) > 1e-9)
    return float(t[i0 + moved[0] - 1]) if moved.size else t_nominal


def command_step_bound(tel) -> float:
    """max |q_cmd(k) - q_cmd(k-1)| [rad] over joints and cycles where a command was sent (not INIT)."""
    step = np.abs(np.diff(tel.q_cmd, axis=0))
    valid = (tel.mode[1:] != 0) & (tel.mode[:-1] != 0)
    return float(step[valid].max()) if valid.any() else 0.0


def controller_pose(tel, params):
    """(N, 6) position [m] and rotation vector relative to the first sample [rad] of the controller point,
    from the measured q through the firmware's kinematics."""
    from scipy.spatial.transform import Rotation
    from tao_firmware import ffi, lib
    chain = ffi.new("tao_kin_chain_t *")
    lib.tao_kin_chain_init(chain, params.arm, params.tool)
    T = ffi.new("tao_pose_t *")
    qbuf = ffi.new("double[7]")
    p, R = np.zeros((len(tel.q), 3)), np.zeros((len(tel.q), 3, 3))
    for k, q in enumerate(tel.q):
        qbuf[0:7] = list(q)
        lib.tao_kin_fk(chain, qbuf, params.ctrl_frame, T)
        p[k] = list(T.p)
        R[k] = np.reshape(list(T.R), (3, 3))
    rot = Rotation.from_matrix(R) * Rotation.from_matrix(R[0]).inv()
    return np.hstack([p, rot.as_rotvec()])


def base_metrics(tel, params) -> dict:
    from tao_firmware import fault_names
    faults = int(np.bitwise_or.reduce(tel.faults)) if len(tel.faults) else 0
    return {"cmd_step_rad": command_step_bound(tel), "cmd_step_limit_rad": float(min(params.safety.qd_max)) * params.dt,
            "faults": fault_names(faults), "modes": sorted({int(m) for m in np.unique(tel.mode)})}


def analyse(kind: str, log_path: str, params, info: dict, axis: int) -> dict:
    tel = hil_log.read(log_path).telemetry["RIGHT"]
    t = tel.t - tel.t[0]
    m = base_metrics(tel, params)
    if kind == "contact":
        f, fd = tel.wrench_ext[:, 2], tel.wrench_d[:, 2]
        ts = step_time(t, fd, info["t_step"])
        i_step = int(np.searchsorted(t, ts))
        f0, f1 = fd[i_step], fd[-1]
        m.update(step_metrics(t, f, ts, f0, f1))
        ent = (t >= info["t_entry"]) & (t < ts)
        m["peak_entry_N"] = float(np.max(f[ent])) if ent.any() else float("nan")
        touched = np.flatnonzero((f > 0.2 * f0) & (t >= info["t_entry"]))
        m["contact_lost"] = bool(touched.size and np.any(f[touched[0]:] < 0.05 * f0))
        m["stable"] = not m["faults"] and not m["contact_lost"] and m.get("settled", False)
        m["series"] = {"t": t, "y": f, "target": fd, "t_step": ts, "label": "F_ext,z [N]"}
    elif kind == "free":
        x = controller_pose(tel, params)[:, axis]
        K = float(params.admittance.K[axis])
        ts = step_time(t, tel.wrench_d[:, axis], info["t_step"])
        i_step = int(np.searchsorted(t, ts))
        target = x[i_step] - float(tel.wrench_d[-1, axis]) / K if K > 0 else float("nan")
        m.update(step_metrics(t, x, ts, x[i_step], target))
        m["stable"] = not m["faults"] and m.get("settled", False)
        unit = "m" if axis < 3 else "rad"
        m["series"] = {"t": t, "y": x - x[i_step], "target": np.where(t >= ts, target - x[i_step], 0.0),
                       "t_step": ts, "label": f"displacement {AXES[axis]} [{unit}]"}
    else:  # gate
        f = tel.wrench_ext[:, 2]
        on, off = hil_log.transitions(tel.gate)
        m["gate_open_s"] = float(t[on[0]]) if len(on) else float("nan")
        touch = np.flatnonzero(f > 1.0)
        touch = touch[t[touch] >= info["t_descend"]]  # (before: the start-up re-zero's window)
        m["touch_s"] = float(t[touch[0]]) if touch.size else float("nan")
        m["touched_in_position_mode"] = bool(touch.size and (not len(on) or touch[0] < on[0]))
        m["peak_entry_N"] = float(np.max(f[(t >= info["t_descend"]) & (t < info["t_release"])]))
        # Recovery: from the cycle the gate closes (p_c drops at the release) the residual q_cmd - q_pos is
        # blended out along w(s); the blend ends when the command is the position reference again, bit for bit.
        m["gate_close_s"], m["recovery_s"], m["exit_residual_rad"] = float("nan"), float("nan"), float("nan")
        m["cmd_step_exit_rad"] = float("nan")
        if len(off):
            i_off = int(off[-1])
            resid = np.max(np.abs(tel.q_cmd[i_off:] - tel.q_pos[i_off:]), axis=1)
            left = np.flatnonzero(resid != 0.0)
            m["gate_close_s"] = float(t[i_off])
            if not left.size:
                m["recovery_s"] = 0.0
            elif i_off + left[-1] + 1 < len(t):  # else still blending when the log ends: nan
                m["recovery_s"] = float(t[i_off + left[-1] + 1] - t[i_off])
            m["exit_residual_rad"] = float(resid[0])
            m["cmd_step_exit_rad"] = float(np.abs(np.diff(tel.q_cmd[i_off - 1:], axis=0)).max())
        m["stable"] = not m["faults"]
        m["series"] = {"t": t, "y": f, "target": tel.wrench_d[:, 2], "t_step": info["t_descend"],
                       "label": "F_ext,z [N]", "gate": tel.gate}
    return m


# ---------- experiments ----------

@dataclasses.dataclass
class Experiment:
    kind: str            # contact | free | gate
    surface: str         # compliant | stiff | free
    axis: int = 2
    f0: float = 5.0      # contact / gate: pre-load [N]
    f1: float = 10.0     # contact: step to [N]
    magnitude: float = 5.0  # free: step of F_d on the axis [N] or [N m]

    @property
    def name(self) -> str:
        return f"{self.kind}-{self.surface}-{AXES[self.axis]}" if self.kind == "free" else f"{self.kind}-{self.surface}"

    def program(self, setups: dict, params) -> tuple[dict, dict]:
        s = setups[self.surface]
        if self.kind == "contact":
            return contact_program(s, self.f0, self.f1)
        if self.kind == "free":
            adm, i = params.admittance, self.axis
            return free_program(s, self.axis, self.magnitude, response_window(adm.M[i], adm.D[i], adm.K[i]))
        return gate_program(s, self.f0)


class Runner:
    """Runs experiments for configs; caches setups (IK) per scene."""

    def __init__(self, out: str, seed: int = 1, jobs: int = 1, log=print):
        self.out, self.seed, self.log = out, seed, log
        self.jobs = jobs if not in_netns() else 1
        if jobs > 1 and in_netns():
            log("[tune] already inside a network namespace: episodes run one after another")
        self.setups: dict = {}

    def setup(self, surface: str) -> Setup:
        if surface not in self.setups:
            self.setups[surface] = Setup.of_scene(SCENES[surface])
        return self.setups[surface]

    def run(self, tag: str, config_text: str, exps: list[Experiment]) -> dict:
        cfg = config_edit.validate(config_text)  # params below is a view into cfg: keep cfg alive
        params = cfg.arm[0]
        for e in exps:
            self.setup(e.surface)
        jobs = []
        for e in exps:
            prog, info = e.program(self.setups, params)
            jobs.append((e, prog, info))

        def one(job):
            e, prog, info = job
            log = run_program(f"{tag}_{e.name}", self.out, config_text, SCENES[e.surface], prog,
                              info["duration"] + 0.2, self.seed)
            return e.name, analyse(e.kind, log, params, info, e.axis)

        if self.jobs > 1:
            with cf.ThreadPoolExecutor(self.jobs) as ex:
                return dict(ex.map(one, jobs))
        return dict(map(one, jobs))


# ---------- reports ----------

METRIC_COLS = [("rise_s", "rise [s]", "{:.3f}"), ("overshoot_pct", "overshoot [%]", "{:.1f}"),
               ("settling_s", "settle [s]", "{:.3f}"), ("ss_error", "ss error", "{:+.4f}"), ("itae", "ITAE [s^2]", "{:.4f}"),
               ("peak_entry_N", "entry peak [N]", "{:.2f}"), ("cmd_step_rad", "cmd step [mrad]", "{:.3f}"),
               ("stable", "stable", "{}")]
# The gate experiment's own: when the gate opened and the tool touched, the entry peak, the recovery blend.
GATE_COLS = [("gate_open_s", "gate open [s]", "{:.3f}"), ("touch_s", "touch [s]", "{:.3f}"),
             ("touched_in_position_mode", "touched in position", "{}"), ("peak_entry_N", "entry peak [N]", "{:.2f}"),
             ("recovery_s", "recovery [s]", "{:.3f}"), ("cmd_step_exit_rad", "exit cmd step [mrad]", "{:.3f}"),
             ("cmd_step_rad", "cmd step [mrad]", "{:.3f}"), ("stable", "stable", "{}")]


def columns_of(experiment: str) -> list[tuple[str, str, str]]:
    return GATE_COLS if experiment.startswith("gate") else METRIC_COLS


def fmt_metric(m: dict, key: str, f: str) -> str:
    v = m.get(key)
    if v is None:
        return "-"
    if key in ("cmd_step_rad", "cmd_step_exit_rad"):
        v = v * 1e3
    if isinstance(v, float) and math.isnan(v):
        return "-"
    return f.format(v)


def print_table(title: str, rows: list[tuple[str, str, dict]]):
    from rich.console import Console
    from rich.table import Table
    t = Table(title=title)
    t.add_column("value")
    t.add_column("experiment")
    cols = columns_of(rows[0][1]) if rows else METRIC_COLS  # one experiment kind per run of the tool
    for _, h, _ in cols:
        t.add_column(h, justify="right")
    t.add_column("faults")
    for val, exp, m in rows:
        t.add_row(val, exp, *[fmt_metric(m, k, f) for k, _, f in cols], ",".join(m.get("faults", [])) or "-")
    Console().print(t)


def strip(m: dict) -> dict:
    return {k: v for k, v in m.items() if k != "series"}


def plot_overlays(results: dict, path: str, title: str) -> str:
    """results: value label -> {experiment: metrics with series}. One panel per experiment, one line per value."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    exps = sorted({e for r in results.values() for e in r})
    fig, axes = plt.subplots(len(exps), 1, figsize=(10, 3.2 * len(exps)), squeeze=False)
    for ax, e in zip(axes[:, 0], exps):
        for val, r in results.items():
            s = r.get(e, {}).get("series")
            if s is None:
                continue
            ax.plot(s["t"] - s["t_step"], s["y"], lw=1.0,
                    label=val + ("" if r[e].get("stable") else " (unstable)"))
        s = next(r[e]["series"] for r in results.values() if e in r)
        ax.plot(s["t"] - s["t_step"], s["target"], "k--", lw=1.0, label="target")
        window = (s["t"] >= s["t_step"] - 0.3) & (s["t"] <= s["t_step"] + 2.0)
        lo, hi = float(np.min(s["target"][window])), float(np.max(s["target"][window]))
        pad = max(hi - lo, 1e-3 if "rad" in s["label"] or "[m]" in s["label"] else 1.0)
        ax.set(title=e, xlabel="time since the step [s]", ylabel=s["label"], xlim=(-0.3, 2.0),
               ylim=(lo - 0.6 * pad, hi + 0.8 * pad))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncol=3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_metrics(values: list[float], results: dict, param: str, path: str) -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    exps = sorted({e for r in results.values() for e in r})
    keys = [("rise_s", "rise [s]"), ("overshoot_pct", "overshoot [%]"), ("settling_s", "settling [s]"),
            ("ss_error", "steady-state error"), ("peak_entry_N", "entry peak [N]"), ("cmd_step_rad", "cmd step [rad]")]
    if exps and all(e.startswith("gate") for e in exps):
        keys = [("gate_open_s", "gate open [s]"), ("touch_s", "touch [s]"), ("peak_entry_N", "entry peak [N]"),
                ("recovery_s", "recovery [s]"), ("cmd_step_exit_rad", "exit cmd step [rad]"),
                ("exit_residual_rad", "residual at exit [rad]")]
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5))
    labels = list(results)
    for ax, (k, lab) in zip(axes.ravel(), keys):
        for e in exps:
            ys = [results[v].get(e, {}).get(k, float("nan")) for v in labels]
            ys = [float("nan") if y is None or isinstance(y, bool) else float(y) for y in ys]
            ax.plot(values, ys, "o-", label=e)
        ax.set(xlabel=param, ylabel=lab)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"metrics vs {param}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ---------- subcommands ----------

def experiments_of(a) -> list[Experiment]:
    axis = AXES.index(a.axis)
    if a.experiment == "contact":
        if axis != 2:
            raise SystemExit("tune_gains: the contact experiment presses along z (the surface normal): --axis z")
        return [Experiment("contact", s, 2, a.f0, a.f1) for s in a.surface]
    if a.experiment == "free":
        mag = a.magnitude if a.magnitude is not None else (5.0 if axis < 3 else 0.25)
        return [Experiment("free", "free", axis, magnitude=mag)]
    return [Experiment("gate", s, 2, a.f0) for s in a.surface]


def cmd_step(a) -> int:
    text = apply_overrides(open(a.config).read(), a.set, who=WHO)
    runner = Runner(a.out, a.seed, a.jobs)
    res = runner.run("step", text, experiments_of(a))
    print_table("step", [("-", e, m) for e, m in res.items()])
    path = plot_overlays({"run": res}, os.path.join(a.out, "step.png"), "step response")
    with open(os.path.join(a.out, "step.json"), "w") as f:
        json.dump({e: strip(m) for e, m in res.items()}, f, indent=1)
    print(f"plot: {path}")
    return 0


def param_setting(config_text: str, param: str, axis: int, value: float) -> str:
    """The --set of one sweep value: a vector parameter (admittance M, D, K...) on the swept axis."""
    stage, key = param.split(".")
    vec = isinstance(current_values(config_text, stage, key), list)
    return f"{stage}.{key}[{axis}]={float(value)!r}" if vec else f"{stage}.{key}={float(value)!r}"


def cmd_sweep(a) -> int:
    base = apply_overrides(open(a.config).read(), a.set, who=WHO)
    axis = AXES.index(a.axis)
    runner = Runner(a.out, a.seed, a.jobs)
    exps = experiments_of(a)
    results, rows = {}, []
    from tqdm import tqdm
    for v in tqdm(a.values, desc=f"sweep {a.param}", unit="value"):
        text = apply_overrides(base, [param_setting(base, a.param, axis, v)], who=WHO)
        label = f"{a.param}={v:g}"
        results[label] = runner.run(f"sweep_{v:g}", text, exps)
        rows += [(f"{v:g}", e, m) for e, m in results[label].items()]
    print_table(f"sweep {a.param} ({a.axis})", rows)
    p1 = plot_overlays(results, os.path.join(a.out, "sweep_responses.png"), f"responses, sweep of {a.param}")
    p2 = plot_metrics(a.values, results, a.param, os.path.join(a.out, "sweep_metrics.png"))
    with open(os.path.join(a.out, "sweep.json"), "w") as f:
        json.dump({"param": a.param, "axis": a.axis, "values": a.values,
                   "results": {k: {e: strip(m) for e, m in r.items()} for k, r in results.items()}}, f, indent=1)
    print(f"plots: {p1}, {p2}")
    return 0


def cost_of(res: dict, max_overshoot: float) -> tuple[float, bool]:
    """Sum of the contact step's ITAE over the surfaces; infeasible (inf) if any run is unstable or overshoots."""
    total, feasible = 0.0, True
    for m in res.values():
        if not m.get("stable") or not (m.get("overshoot_pct", float("inf")) <= max_overshoot):
            feasible = False
        total += m.get("itae", float("inf"))
    return (total if feasible else float("inf")), feasible


def cmd_autotune(a) -> int:
    base = apply_overrides(open(a.config).read(), a.set, who=WHO)
    runner = Runner(a.out, a.seed, a.jobs)
    exps = [Experiment("contact", s, 2, a.f0, a.f1) for s in ("compliant", "stiff")]
    M0 = current_values(base, "admittance", "M")[2]
    evals: list[dict] = []

    def evaluate(D: float, M: float) -> float:
        D, M = float(D), float(M)
        key = (round(D, 6), round(M, 6))
        for e in evals:
            if e["key"] == key:
                return e["cost"]
        text = apply_overrides(base, [f"admittance.D[2]={D!r}", f"admittance.M[2]={M!r}"], who=WHO)
        res = runner.run(f"auto_{len(evals):02d}", text, exps)
        cost, feasible = cost_of(res, a.max_overshoot)
        evals.append({"key": key, "D": D, "M": M, "cost": cost, "feasible": feasible, "res": res})
        print(f"[autotune] eval {len(evals):2d}: M_z = {M:8.3f} kg, D_z = {D:8.2f} N s/m -> cost "
              f"{cost:.5f}" + ("" if feasible else "  (infeasible: " + "; ".join(
                  f"{e}: overshoot {m.get('overshoot_pct', float('nan')):.1f} %, stable {m.get('stable')}"
                  for e, m in res.items()) + ")"), flush=True)
        return cost

    masses = a.masses if "M" in a.tune else [M0]
    lo, hi = a.d_range
    for M in masses:
        grid = list(np.geomspace(lo, hi, a.scan))
        costs = [evaluate(D, M) for D in grid]
        k = int(np.argmin(costs))
        if not math.isfinite(costs[k]) or a.refine <= 0:
            continue
        # Golden-section on log D inside the bracket around the scan's best.
        a_, b_ = math.log(grid[max(k - 1, 0)]), math.log(grid[min(k + 1, len(grid) - 1)])
        gr = (math.sqrt(5) - 1) / 2
        c_, d_ = b_ - gr * (b_ - a_), a_ + gr * (b_ - a_)
        fc, fd = evaluate(math.exp(c_), M), evaluate(math.exp(d_), M)
        for _ in range(a.refine):
            if fc <= fd:
                b_, d_, fd = d_, c_, fc
                c_ = b_ - gr * (b_ - a_)
                fc = evaluate(math.exp(c_), M)
            else:
                a_, c_, fc = c_, d_, fd
                d_ = a_ + gr * (b_ - a_)
                fd = evaluate(math.exp(d_), M)
    feasible = [e for e in evals if e["feasible"]]
    if not feasible:
        print("autotune: no feasible gains in the range (every run overshot, faulted or did not settle); "
              "widen --d-range or relax --max-overshoot", file=sys.stderr)
        write_autotune_report(a, evals, None, base)
        return 3
    best = min(feasible, key=lambda e: e["cost"])
    tuned = apply_overrides(base, [f"admittance.D[2]={best['D']!r}", f"admittance.M[2]={best['M']!r}"],
                            who=WHO)
    header = (f"# Tuned by tools/tune_gains.py autotune: M_z = {best['M']:.6g} kg, D_z = {best['D']:.6g} N s/m, "
              f"cost {best['cost']:.5g} (sum of contact-step ITAE over compliant and stiff surfaces),\n"
              f"# overshoot <= {a.max_overshoot:g} %, every run stable. Report: autotune_report.png\n")
    tuned = header + tuned
    config_edit.validate(tuned)
    path = os.path.join(a.out, "tuned.toml")
    with open(path, "w") as f:
        f.write(tuned)
    rep = write_autotune_report(a, evals, best, base)
    print_table("autotune: chosen", [(f"D={best['D']:.1f} M={best['M']:.2f}", e, m) for e, m in best["res"].items()])
    print(f"tuned config: {path} (validated by the firmware's loader)\nreport: {rep}")
    return 0


def write_autotune_report(a, evals, best, base) -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    for M in sorted({e["M"] for e in evals}):
        es = sorted((e for e in evals if e["M"] == M), key=lambda e: e["D"])
        ax[0].plot([e["D"] for e in es], [e["cost"] if math.isfinite(e["cost"]) else np.nan for e in es], "o-",
                   label=f"M_z = {M:g} kg")
        for s, mk in (("contact-compliant", "o"), ("contact-stiff", "s")):
            ax[1].plot([e["D"] for e in es], [e["res"][s].get("overshoot_pct", np.nan) for e in es], mk + "-",
                       label=f"{s}, M {M:g}")
        infeasible = [e for e in es if not e["feasible"]]
        ax[0].plot([e["D"] for e in infeasible], [0] * len(infeasible), "rx")
    ax[0].set(xscale="log", xlabel="D_z [N s/m]", ylabel="cost: sum ITAE [s^2]", title="cost (x: infeasible)")
    ax[1].axhline(a.max_overshoot, color="r", ls=":", label="limit")
    ax[1].set(xscale="log", xlabel="D_z [N s/m]", ylabel="overshoot [%]", title="overshoot")
    for x in ax[:2]:
        x.grid(alpha=0.3)
        x.legend(fontsize=7)
    if best:
        for s in best["res"].values():
            sr = s["series"]
            sel = sr["t"] >= sr["t_step"] - 0.5
            ax[2].plot(sr["t"][sel], sr["y"][sel], lw=1.0)
            ax[2].plot(sr["t"][sel], sr["target"][sel], "k--", lw=0.8)
        ax[2].set(title=f"chosen D_z = {best['D']:.1f}, M_z = {best['M']:.2f}: F_ext,z on both surfaces",
                  xlabel="firmware time [s]", ylabel="[N]")
        ax[2].grid(alpha=0.3)
    fig.tight_layout()
    path = os.path.join(a.out, "autotune_report.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    with open(os.path.join(a.out, "autotune.json"), "w") as f:
        json.dump({"max_overshoot_pct": a.max_overshoot, "chosen": None if not best else
                   {"D_z": best["D"], "M_z": best["M"], "cost": best["cost"]},
                   "evals": [{"D_z": e["D"], "M_z": e["M"], "cost": e["cost"] if math.isfinite(e["cost"]) else None,
                              "feasible": e["feasible"], "results": {k: strip(m) for k, m in e["res"].items()}}
                             for e in evals]}, f, indent=1)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--config", default=DEFAULT_CONFIG)
    common.add_argument("--set", action="append", default=[],
                        help="override, e.g. admittance.D[2]=200, gate.eta=0.7 (into [arm.right.<stage>])")
    common.add_argument("--seed", type=int, default=1)
    common.add_argument("--jobs", type=int, default=1, help="episodes at a time (each its own network namespace)")
    common.add_argument("--f0", type=float, default=5.0, help="contact/gate: pre-load [N]")
    common.add_argument("--f1", type=float, default=10.0, help="contact: force step target [N]")
    exp = argparse.ArgumentParser(add_help=False)
    exp.add_argument("--experiment", choices=["contact", "free", "gate"], default="contact")
    exp.add_argument("--surface", nargs="+", choices=["compliant", "stiff"], default=["compliant", "stiff"])
    exp.add_argument("--axis", choices=AXES, default="z")
    exp.add_argument("--magnitude", type=float, default=None, help="free: F_d step [N] or [N m] (5 N, 0.25 N m)")
    p = sub.add_parser("step", parents=[common, exp], help="one run of an experiment")
    p.add_argument("--out", default=os.path.join(ROOT, "out", "tune", "step"))
    p = sub.add_parser("sweep", parents=[common, exp], help="metrics and responses over values of one parameter")
    p.add_argument("--param", required=True, help="admittance.M|D|K (per --axis) or gate.eta|gate.blend_time")
    p.add_argument("--values", type=float, nargs="+", required=True)
    p.add_argument("--out", default=os.path.join(ROOT, "out", "tune", "sweep"))
    p = sub.add_parser("autotune", parents=[common], help="minimise the contact-step ITAE on both surfaces")
    p.add_argument("--tune", nargs="+", choices=["D", "M"], default=["D"])
    p.add_argument("--masses", type=float, nargs="+", default=[1.0, 2.0, 4.0], help="M_z candidates with --tune M")
    p.add_argument("--d-range", type=float, nargs=2, default=[80.0, 2000.0], help="D_z scan range [N s/m]")
    p.add_argument("--scan", type=int, default=6, help="log-spaced scan points")
    p.add_argument("--refine", type=int, default=4, help="golden-section steps after the scan (0: the scan only)")
    p.add_argument("--max-overshoot", type=float, default=10.0, help="[%] on each surface")
    p.add_argument("--out", default=os.path.join(ROOT, "out", "tune", "autotune"))
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    return {"step": cmd_step, "sweep": cmd_sweep, "autotune": cmd_autotune}[a.cmd](a)

