"""What every scripted expert shares: privileged truth from the emulator, a plan of tool-centre poses, desired
wrenches and gate states over time, position IK onto the firmware's joint limits, and the chunk-source CLI.

An expert is a host_policy.runtime ``Policy`` (chunk_source.py): 30 Hz states in, 5 Hz chunks of K = 16 frames
out, exactly as the learned policy. It differs in what it may read: the emulator's ground truth
(``TAO_SIM_TRUTH``, tao.sim_truth_t: object poses and sizes, the task's process state) to plan, and a seed for
its human-like variation. It never touches the robot any other way, so the firmware's admittance and gate shape
its forces as they will shape the policy's.

Determinism (lockstep): the firmware's state k asks for a chunk; the emulator published the truth of cycle k
before it sent period k's feedback, so :meth:`Truth.at` waits (bounded) for exactly that message. The plan is a
function of the first state, the truth of the states' cycles and the seed: same seed -> same chunks. hil_run
runs the emulator with ``--truth-every 33`` (the firmware's state period) so that every state has its truth.

A plan (:class:`Plan`) is a list of segments in time since the first state. Each holds the tool centre point's
path (a minimum-jerk line between two poses, or a custom function), its desired wrench (base frame, environment
on tool, +z = pressing down) and the gate (p_contact). An expert builds the first segments from the first truth
(:meth:`Expert.plan`) and may append more whenever the plan is about to run out (:meth:`Expert.extend`: look at
the board again and wipe what is left, release, ...). Between chunks nothing is re-planned retroactively: frames
already sent stay what they were.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import threading
import time
import tomllib
import xml.etree.ElementTree as ET
from typing import Callable

import lcm
import numpy as np

from host_policy.runtime import FRAME_PERIOD_US, Policy, Prediction, serve
from host_policy.runtime.arm_ik import ArmIK
from tao import chunk_t, sim_truth_t
from taohil.env import LCM_URL, ROOT

DEFAULT_CONFIG = os.path.join(ROOT, "config", "default.toml")
IK_TOL_M = 2e-3           # a waypoint is reached when the tool centre is this close (the solver's usual result: < 1e-6)
# Accepted for a waypoint the arm cannot reach exactly inside the limits: a fraction of the objects (cans 66 mm,
# cucumbers 40 mm, pads >= 45 mm wide) and about the admittance's own excursion in contact. The emulator still judges
# the episode: a miss that matters (the cut's 3 mm kerf tolerance) fails it rather than being hidden.
IK_REACH_TOL_M = 5e-3
# In free motion through the air (segments labelled "free": from the start pose towards the hover point, >= 25 mm
# above anything; "retreat": up and away after the task, gate off) the path is the expert's own choice, as a
# person's is: the reachable pose nearest it will do.
FREE_LABELS = ("free", "retreat")
IK_FREE_REACH_TOL_M = 20e-3
IK_RESTARTS = 12
IK_RESTART_SPREAD_RAD = 0.4
IK_RESTART_SEED = 16
LIMIT_MARGIN_RAD = 0.03   # the plan keeps this far inside the firmware's command limits (its safety clamps there)
CHUNK_LATENCY_S = 0.05    # a lockstep chunk enters the core this long after its observation (firmware default)
CHUNK_PERIOD_S = 6 * 33e-3  # one chunk per 6 states


def minjerk(s: float) -> float:
    """Minimum-jerk blend 0 -> 1 over s in [0, 1] (clamped)."""
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def quat_to_R(q) -> np.ndarray:
    """(w, x, y, z) -> 3x3 rotation."""
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def slerp_R(R0: np.ndarray, R1: np.ndarray, s: float) -> np.ndarray:
    """Rotation R0 -> R1 at fraction s (geodesic)."""
    dR = R0.T @ R1
    angle = np.arccos(np.clip((np.trace(dR) - 1.0) / 2.0, -1.0, 1.0))
    if angle < 1e-9:
        return R0.copy()
    axis = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]]) / (2.0 * np.sin(angle))
    a = s * angle
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return R0 @ (np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K)


# --- privileged truth ---------------------------------------------------------------------------------------

@dataclasses.dataclass
class Body:
    """One scene object of a truth message, as arrays: pose (p, R), size, and the message's object itself."""

    name: str
    p: np.ndarray      # object frame origin, world [m]
    R: np.ndarray      # object frame orientation, world
    size: np.ndarray   # box full lengths etc. [m] (sim_object_t.size)
    msg: object        # the tao.sim_object_t (process state: pump_travel, ink_left, ink_box, ...)

    def top(self) -> np.ndarray:
        """Centre of the face on the object's +z side [m] (a box's top, a pump head's top)."""
        return self.p + self.R[:, 2] * 0.5 * self.size[2]


def body(truth: sim_truth_t, name: str) -> Body:
    for o in truth.objects:
        if o.name == name:
            return Body(name, np.array(o.p_world), quat_to_R(o.quat_world), np.array(o.size), o)
    raise KeyError(f"no object {name!r} in TAO_SIM_TRUTH (objects: {[o.name for o in truth.objects]})")


class Truth:
    """TAO_SIM_TRUTH on its own LCM instance and thread (the chunk source's handler must not block on it)."""

    def __init__(self, url: str = LCM_URL, keep: int = 64):
        self._lc = lcm.LCM(url)
        self._lc.subscribe("TAO_SIM_TRUTH", self._on)
        self._by_cycle: dict[int, sim_truth_t] = {}
        self._latest: sim_truth_t | None = None
        self._keep = keep
        self._cv = threading.Condition()
        self._stop = False
        self.late = 0  # lockstep look-ups that did not find their cycle in time (then the newest older one)
        self._thread = threading.Thread(target=self._run, name="truth", daemon=True)
        self._thread.start()

    def _on(self, channel, data):
        try:
            m = sim_truth_t.decode(data)
        except ValueError:
            return
        with self._cv:
            self._by_cycle[m.cycle] = m
            if len(self._by_cycle) > self._keep:
                del self._by_cycle[min(self._by_cycle)]
            if self._latest is None or m.cycle >= self._latest.cycle:
                self._latest = m
            self._cv.notify_all()

    def _run(self):
        while not self._stop:
            self._lc.handle_timeout(50)

    def close(self):
        self._stop = True

    def at(self, cycle: int, timeout_s: float = 2.0) -> sim_truth_t:
        """The truth of exactly `cycle` (lockstep: it was sent before the state that asks for it), waiting at
        most timeout_s; then the newest message older than it (counted in ``late``). Raises if none came."""
        t_end = time.monotonic() + timeout_s
        with self._cv:
            while cycle not in self._by_cycle and time.monotonic() < t_end:
                self._cv.wait(max(0.0, t_end - time.monotonic()))
            if cycle in self._by_cycle:
                return self._by_cycle[cycle]
            older = [c for c in self._by_cycle if c <= cycle]
            if not older:
                raise RuntimeError(f"no TAO_SIM_TRUTH up to cycle {cycle} within {timeout_s} s (is tao_sim publishing?)")
            self.late += 1
            return self._by_cycle[max(older)]

    def latest(self, timeout_s: float = 2.0) -> sim_truth_t:
        t_end = time.monotonic() + timeout_s
        with self._cv:
            while self._latest is None and time.monotonic() < t_end:
                self._cv.wait(max(0.0, t_end - time.monotonic()))
            if self._latest is None:
                raise RuntimeError(f"no TAO_SIM_TRUTH within {timeout_s} s (is tao_sim publishing?)")
            return self._latest


# --- kinematics -------------------------------------------------------------------------------------------

def firmware_limits(config_path: str = DEFAULT_CONFIG) -> tuple[np.ndarray, np.ndarray]:
    """The firmware's joint command limits [rad] (its config's [common.safety] q_min, q_max)."""
    with open(config_path, "rb") as f:
        s = tomllib.load(f)["common"]["safety"]
    return np.array(s["q_min"], dtype=float), np.array(s["q_max"], dtype=float)


class ExpertIK:
    """Pose IK of the tool centre point (host_policy.runtime.arm_ik, Pinocchio) inside the firmware's command
    limits, warm-started from the previous solution so that a path stays on one branch."""

    def __init__(self, arm: int, tool: str, config_path: str = DEFAULT_CONFIG):
        self.ik = ArmIK(arm, tool)
        lo, hi = firmware_limits(config_path)
        for k, i in enumerate(self.ik.idx_q):
            self.ik.model.lowerPositionLimit[i] = lo[k] + LIMIT_MARGIN_RAD
            self.ik.model.upperPositionLimit[i] = hi[k] - LIMIT_MARGIN_RAD
        self.q_last: np.ndarray | None = None
        self.near_misses = 0
        self.worst_miss_m = 0.0

    def fk(self, q7) -> tuple[np.ndarray, np.ndarray]:
        return self.ik.fk(q7)

    def solve(self, p: np.ndarray, R: np.ndarray, q_init: np.ndarray | None = None,
              reach_tol_m: float = IK_REACH_TOL_M) -> np.ndarray:
        """The joint solution of the pose (p, R) nearest q_init (default: the last solution). The warm start is
        taken when it reaches p within reach_tol_m (the projected DLS stalls against a joint limit a few mm off:
        every miss of the default demo set was 2-6 mm). Beyond that, IK_RESTARTS deterministic restarts around
        the warm start, and the solution nearest it in joint space is taken if it is within reach_tol_m, else the
        waypoint is refused. Each accepted near miss is counted in `near_misses` (worst in `worst_miss_m`)."""
        q0 = np.asarray(q_init if q_init is not None else self.q_last, dtype=float)
        q = self.ik.solve(q0, p, R, iters=300)
        err = np.linalg.norm(self.ik.fk(q)[0] - p)
        if err > reach_tol_m:  # restarts only where the warm start is no use: they cost 12 solves a frame
            q, err = self._restart(q0, p, R, q, err)
            if err > reach_tol_m:
                raise RuntimeError(f"IK: tool centre {np.round(p, 4)} unreachable inside the joint limits "
                                   f"({err * 1e3:.1f} mm off after {IK_RESTARTS} restarts)")
            if err > IK_TOL_M:
                self.near_misses += 1
                self.worst_miss_m = max(self.worst_miss_m, err)
        self.q_last = q
        return q

    def _restart(self, q0, p, R, q_best, err_best):
        """Restarts from q0 moved by up to IK_RESTART_SPREAD_RAD per joint (a fixed generator, so a run is a
        function of its seed); among those within IK_TOL_M the one nearest q0, else the one nearest p."""
        rng = np.random.default_rng(IK_RESTART_SEED)
        lo = np.array([self.ik.model.lowerPositionLimit[i] for i in self.ik.idx_q])
        hi = np.array([self.ik.model.upperPositionLimit[i] for i in self.ik.idx_q])
        good = []
        for _ in range(IK_RESTARTS):
            qs = np.clip(q0 + rng.uniform(-IK_RESTART_SPREAD_RAD, IK_RESTART_SPREAD_RAD, q0.shape), lo, hi)
            q = self.ik.solve(qs, p, R, iters=300)
            err = np.linalg.norm(self.ik.fk(q)[0] - p)
            if err <= IK_TOL_M:
                good.append(q)
            elif err < err_best:
                q_best, err_best = q, err
        if good:
            q = min(good, key=lambda g: float(np.max(np.abs(g - q0))))
            return q, float(np.linalg.norm(self.ik.fk(q)[0] - p))
        return q_best, err_best


def tool_pad(tool: str) -> np.ndarray:
    """Full lengths [m] of a tool's pad: the box collision of urdf/tools/<tool>.urdf (the eraser's block)."""
    root = ET.parse(os.path.join(ROOT, "urdf", "tools", f"{tool}.urdf")).getroot()
    for box in root.iter("box"):
        return np.array([float(v) for v in box.get("size").split()])
    raise ValueError(f"urdf/tools/{tool}.urdf has no box collision")


# --- plans ------------------------------------------------------------------------------------------------

Wrench = Callable[[float, float], np.ndarray]  # (time since the segment's start [s], fraction s) -> (6,)


def constant(w) -> Wrench:
    w = np.asarray(w, dtype=float)
    return lambda tau, s: w


def ramp(w0, w1) -> Wrench:
    """Minimum-jerk blend from wrench w0 to w1 over the segment."""
    w0, w1 = np.asarray(w0, dtype=float), np.asarray(w1, dtype=float)
    return lambda tau, s: w0 + minjerk(s) * (w1 - w0)


@dataclasses.dataclass
class Segment:
    t0: float
    duration: float
    p0: np.ndarray
    p1: np.ndarray
    R0: np.ndarray
    R1: np.ndarray
    wrench: Wrench
    gate: bool
    label: str = ""
    path: Callable[[float], np.ndarray] | None = None  # s -> tool centre [m]; None: minimum-jerk line p0 -> p1
    gripper: float = 0.0  # gripper opening target over the segment [m] (a step: the firmware's rate limit ramps it)

    @property
    def t1(self) -> float:
        return self.t0 + self.duration


class Plan:
    """Tool-centre poses, desired wrenches and the gate over time [s since the first state]."""

    def __init__(self, p: np.ndarray, R: np.ndarray):
        self.segments: list[Segment] = []
        self._p, self._R = np.array(p, dtype=float), np.array(R, dtype=float)  # where the plan ends so far
        self._w = np.zeros(6)
        self._g = 0.0  # gripper opening target [m] (0: closed; tools without a gripper ignore it)
        self.done = False  # no more segments will come: the plan holds its end

    @property
    def end(self) -> float:
        return self.segments[-1].t1 if self.segments else 0.0

    @property
    def end_pose(self) -> tuple[np.ndarray, np.ndarray]:
        return self._p.copy(), self._R.copy()

    @property
    def end_wrench(self) -> np.ndarray:
        return self._w.copy()

    def move(self, p1, duration: float, R1=None, wrench: Wrench | None = None, gate: bool = False, label: str = "",
             path: Callable[[float], np.ndarray] | None = None, gripper: float | None = None) -> Segment:
        """Append a segment from the plan's end pose to (p1, R1) over `duration` [s]; wrench and gripper opening
        default: hold the last ones. `path` overrides the straight minimum-jerk line (it must start at the end
        pose)."""
        p1 = np.array(p1, dtype=float)
        R1 = self._R if R1 is None else np.array(R1, dtype=float)
        wrench = wrench if wrench is not None else constant(self._w)
        self._g = self._g if gripper is None else float(gripper)
        seg = Segment(self.end, max(duration, 1e-3), self._p, p1, self._R, R1, wrench, gate, label, path, self._g)
        self.segments.append(seg)
        self._p, self._R = (path(1.0) if path else p1), R1
        self._w = np.asarray(wrench(seg.duration, 1.0), dtype=float)
        return seg

    def hold(self, duration: float, wrench: Wrench | None = None, gate: bool = False, label: str = "",
             gripper: float | None = None) -> Segment:
        return self.move(self._p, duration, None, wrench, gate, label, gripper=gripper)

    def segment(self, t: float) -> Segment | None:
        for seg in self.segments:
            if t < seg.t1:
                return seg if t >= seg.t0 else None
        return None

    def gripper_at(self, t: float) -> float:
        """The gripper opening target at time t [m] (past the end: the last one)."""
        seg = self.segment(t)
        return seg.gripper if seg is not None else self._g

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """(tool centre [m], orientation, desired wrench (6,), gate) at time t; past the end: the end, held."""
        seg = self.segment(t)
        if seg is None:
            last = self.segments[-1] if self.segments else None
            return self._p.copy(), self._R.copy(), self._w.copy(), bool(last.gate) if last else False
        s = (t - seg.t0) / seg.duration
        p = seg.path(s) if seg.path else seg.p0 + minjerk(s) * (seg.p1 - seg.p0)
        R = slerp_R(seg.R0, seg.R1, minjerk(s))
        return p, R, np.asarray(seg.wrench(t - seg.t0, s), dtype=float), seg.gate


# --- the expert -------------------------------------------------------------------------------------------

class Expert(Policy):
    """Base of the task experts: the first state -> plan(); before the plan runs out -> extend(); each chunk =
    the plan sampled at the chunk's 30 Hz frames, joint targets by IK, p_contact from the gate.

    Subclasses set ``task`` and ``MISTAKES`` (name -> (the failure code the emulator must report, what the motion
    does wrong): the tests' deliberately wrong motions) and implement plan(); extend() defaults to "done"."""

    task = "none"
    num_frames = 16
    MISTAKES: dict[str, tuple[str, str]] = {}

    def __init__(self, arm: int, tool: str, seed: int, truth: Truth | None, mistake: str | None = None,
                 config_path: str = DEFAULT_CONFIG, realtime: bool = False):
        if mistake is not None and mistake not in self.MISTAKES:
            raise ValueError(f"{self.task}: unknown mistake {mistake!r} (one of {sorted(self.MISTAKES)})")
        self.arm, self.tool, self.seed, self.mistake = arm, tool, seed, mistake
        self.model_id = f"expert-{self.task}-v1" + (f"-mistake-{mistake}" if mistake else "")
        self.rng = np.random.default_rng(seed)  # the human-like variation: one stream, drawn in plan order
        self.truth_source = truth
        self.realtime = realtime
        self.ikin = ExpertIK(arm, tool, config_path)
        self._misses_said = 0
        self.plan_: Plan | None = None
        self.t0_us: int | None = None
        self.log: list[str] = []

    # -- for subclasses --
    def plan(self, state, truth: sim_truth_t, p0: np.ndarray, R0: np.ndarray) -> Plan:  # pragma: no cover
        raise NotImplementedError

    def extend(self, state, truth: sim_truth_t, t: float) -> None:
        """The plan ends within the next chunk: append segments or set plan_.done (default)."""
        self.plan_.done = True

    def truth(self, state) -> sim_truth_t:
        if self.truth_source is None:
            raise RuntimeError("this expert needs TAO_SIM_TRUTH (a Truth listener)")
        return self.truth_source.latest() if self.realtime else self.truth_source.at(state.cycle)

    def say(self, text: str) -> None:
        self.log.append(text)
        print(f"[{self.model_id}] {text}", flush=True)

    # -- Policy --
    def predict(self, state) -> Prediction:
        if self.t0_us is None:
            self.t0_us = state.utime
            q = np.array(state.q, dtype=float)
            p0, R0 = self.ikin.fk(q)
            self.ikin.q_last = q
            self.plan_ = self.plan(state, self.truth(state), p0, R0)
        t = (state.utime - self.t0_us) * 1e-6
        horizon = t + self.num_frames * FRAME_PERIOD_US * 1e-6 + CHUNK_PERIOD_S
        while not self.plan_.done and self.plan_.end < horizon:
            before = len(self.plan_.segments)
            self.extend(state, self.truth(state), t)
            if len(self.plan_.segments) == before and not self.plan_.done:
                break  # extend() chose to wait (it looks again at the next chunk)
        ts = t + np.arange(self.num_frames) * FRAME_PERIOD_US * 1e-6
        q = np.zeros((self.num_frames, 7))
        w = np.zeros((self.num_frames, 6))
        g = np.array([self.plan_.gripper_at(tk) for tk in ts])
        q_prev = self.ikin.q_last
        self.ikin.worst_miss_m = 0.0  # this chunk's
        for k, tk in enumerate(ts):
            p, R, wk, _ = self.plan_.sample(tk)
            seg = self.plan_.segment(tk)
            free = seg is not None and seg.label in FREE_LABELS and not seg.gate
            try:
                q[k] = self.ikin.solve(p, R, q_prev, IK_FREE_REACH_TOL_M if free else IK_REACH_TOL_M)
            except RuntimeError as e:
                raise RuntimeError(f"{e}, t {tk:.2f} s, segment '{seg.label if seg else 'end'}'") from None
            q_prev = q[k]
            w[k] = wk
        if self.ikin.near_misses > self._misses_said:
            self.say(f"t {t:.2f} s: {self.ikin.near_misses - self._misses_said} waypoint(s) of this chunk reached only "
                     f"within {self.ikin.worst_miss_m * 1e3:.1f} mm (inside the limits; accepted up to {IK_REACH_TOL_M * 1e3:.0f} mm, "
                     f"{IK_FREE_REACH_TOL_M * 1e3:.0f} mm in free motion)")
            self._misses_said = self.ikin.near_misses
        # Warm start of the next chunk: the solution at its first frame (one chunk period on).
        self.ikin.q_last = q[min(self.num_frames - 1, int(round(CHUNK_PERIOD_S / (FRAME_PERIOD_US * 1e-6))))]
        # The gate holds for the whole chunk: decide it at the middle of its execution window.
        gate = self.plan_.sample(t + CHUNK_LATENCY_S + 0.5 * CHUNK_PERIOD_S)[3]
        return Prediction(q_target=q, wrench_d=w, p_contact=1.0 if gate else 0.0, gripper=g)


def main(expert_cls, argv=None) -> int:
    """The chunk-source process of an expert: ``python -m tao_experts.<task> --seed N [--mistake NAME]``."""
    ap = argparse.ArgumentParser(description=(expert_cls.__doc__ or "").split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--arm", choices=["right", "left"], default="right")
    ap.add_argument("--tool", default="eraser", help="the tool the firmware is configured for (its TCP: the IK's)")
    ap.add_argument("--seed", type=int, default=0, help="the expert's human-like variation (its own stream)")
    ap.add_argument("--mistake", default=None, choices=sorted(expert_cls.MISTAKES),
                    help="a deliberately wrong motion (tests): " +
                         "; ".join(f"{k}: {v[1]} -> {v[0]}" for k, v in expert_cls.MISTAKES.items()))
    ap.add_argument("--config", default=DEFAULT_CONFIG, help="firmware config (its joint command limits)")
    ap.add_argument("--realtime", action="store_true", help="own 5 Hz clock (else: answer lockstep chunk requests)")
    ap.add_argument("--duration", type=float, default=None, help="stop after this many wall seconds")
    ap.add_argument("--lcm", default=LCM_URL)
    a = ap.parse_args(argv)
    arm = chunk_t.ARM_RIGHT if a.arm == "right" else chunk_t.ARM_LEFT
    truth = Truth(a.lcm)
    expert = expert_cls(arm, a.tool, a.seed, truth, a.mistake, a.config, a.realtime)
    print(f"[{expert.model_id}] {a.arm} arm, tool {a.tool}, seed {a.seed} "
          f"({'real time' if a.realtime else 'lockstep requests'})", flush=True)
    try:
        serve(expert, arm, a.lcm, realtime=a.realtime, duration_s=a.duration, log=lambda m: print(m, flush=True))
    finally:
        truth.close()
        if truth.late:
            print(f"[{expert.model_id}] {truth.late} chunk(s) planned on an older truth than their state's "
                  f"(the emulator's --truth-every should divide the firmware's state period)", flush=True)
    return 0
