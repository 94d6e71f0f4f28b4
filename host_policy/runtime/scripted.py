"""Scripted chunk source: approach a compliant surface, press with a desired force profile, retreat.

    python -m host_policy.runtime.scripted --arm right --surface-z 0.455     (or tools/scripted_policy.py)

Until the learned policy exists this process stands in for it over the very same interface (chunk_source.py):
30 Hz states in, 5 Hz chunks of K = 16 frames at 30 Hz out. It exercises the three regimes of the paper's
controller: free motion (p_c = 0, position control), contact (p_c = 1, admittance regulating F_ext toward F_d),
and the return to nominal motion (p_c = 0, quintic residual blend).

The plan is made once, from the first observed state (q0 and the tool pose by FK), as joint-space waypoints
solved by position IK (arm_ik.py: Pinocchio on the URDF composed with the tool, the planning side of a scripted
expert; the firmware itself uses tao_kin):
    q0 --free--> q_above (tool centre 3 cm above the surface) --descend--> q_anchor (3 mm below the surface)
    press: F_d ramps 0 -> F1, holds, ramps -> F2, holds, ramps -> 0      (gate on from t_gate)
    retreat: q_anchor --> q_above --> q0                                  (gate off)
Everything is a function of time since the first state: same first state -> same chunks, bit for bit.

Sign convention (firmware/core ftcomp.h): a wrench is the one the ENVIRONMENT applies on the tool, in the base
frame (z up). Pressing down on a table with 10 N is F_z = +10 N, so F_d = (0, 0, +10, 0, 0, 0).
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import signal
import sys

import numpy as np

from tao import chunk_t
from taohil.env import LCM_URL

from .arm_ik import ArmIK
from .chunk_source import FRAME_PERIOD_US, Policy, Prediction, serve


@dataclasses.dataclass
class Script:
    """The episode's timing and force profile (all times from the first state) [s], [N], [m]."""

    surface_z: float | None = None  # top of the compliant surface in the base frame [m]; None: 5 cm below the tool
    above: float = 0.03             # approach waypoint above the surface [m]
    anchor_depth: float = 0.003     # anchor below the surface: the weak stiffness presses a little [m]
    t_free: float = 1.5             # q0 -> q_above
    t_descend: float = 2.0          # q_above -> q_anchor
    gate_lead: float = 0.6          # gate on this long before the scheduled touch: contact is entered compliant
    f1: float = 10.0                # first press level [N]
    f2: float = 15.0                # second press level [N]
    t_ramp: float = 0.8             # force ramps [s]
    t_hold1: float = 2.0
    t_hold2: float = 1.5
    t_back1: float = 1.5            # q_anchor -> q_above
    t_back2: float = 1.5            # q_above -> q0

    def scaled(self, k: float) -> "Script":
        """The same script with every duration multiplied by k (k < 1: a short episode, e.g. a test fixture)."""
        times = ("t_free", "t_descend", "gate_lead", "t_ramp", "t_hold1", "t_hold2", "t_back1", "t_back2")
        return dataclasses.replace(self, **{f: getattr(self, f) * k for f in times})

    # Derived phase boundaries (seconds since the first state).
    def times(self):
        t_touch = self.t_free + self.t_descend * 0.9  # the descent reaches the surface at ~90 % (3 mm of 33)
        t_gate = t_touch - self.gate_lead
        t_r1 = t_gate + self.t_ramp
        t_h1 = t_r1 + self.t_hold1
        t_r2 = t_h1 + self.t_ramp
        t_h2 = t_r2 + self.t_hold2
        t_rel = t_h2 + self.t_ramp      # force back to 0: gate off
        t_b1 = t_rel + self.t_back1
        t_end = t_b1 + self.t_back2
        return dict(t_gate=t_gate, t_touch=t_touch, t_r1=t_r1, t_h1=t_h1, t_r2=t_r2, t_h2=t_h2, t_rel=t_rel,
                    t_b1=t_b1, t_end=t_end)


def minjerk(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


class ScriptedPolicy(Policy):
    model_id = "scripted-press-v1"
    num_frames = 16

    def __init__(self, arm: int, tool: str, script: Script):
        self.arm, self.tool, self.s = arm, tool, script
        self.ik = ArmIK(arm, tool)
        self.t0_us = None
        self.T = script.times()

    def plan(self, state) -> None:
        self.t0_us = state.utime
        self.q0 = np.array(state.q, dtype=float)
        p0, R0 = self.ik.fk(self.q0)
        zs = self.s.surface_z if self.s.surface_z is not None else p0[2] - 0.05
        self.surface_z = zs
        self.q_above = self.ik.solve(self.q0, np.array([p0[0], p0[1], zs + self.s.above]), R0)
        self.q_anchor = self.ik.solve(self.q_above, np.array([p0[0], p0[1], zs - self.s.anchor_depth]), R0)

    def q_ref(self, t: float) -> np.ndarray:
        s, T = self.s, self.T
        if t < s.t_free:
            return self.q0 + minjerk(t / s.t_free) * (self.q_above - self.q0)
        if t < T["t_rel"]:
            return self.q_above + minjerk((t - s.t_free) / s.t_descend) * (self.q_anchor - self.q_above)
        if t < T["t_b1"]:
            return self.q_anchor + minjerk((t - T["t_rel"]) / s.t_back1) * (self.q_above - self.q_anchor)
        return self.q_above + minjerk((t - T["t_b1"]) / s.t_back2) * (self.q0 - self.q_above)

    def f_ref(self, t: float) -> float:
        """Desired normal force F_d,z(t) [N] (environment on tool, +z)."""
        s, T = self.s, self.T
        if t < T["t_gate"] or t >= T["t_rel"]:
            return 0.0
        if t < T["t_r1"]:
            return s.f1 * minjerk((t - T["t_gate"]) / s.t_ramp)
        if t < T["t_h1"]:
            return s.f1
        if t < T["t_r2"]:
            return s.f1 + (s.f2 - s.f1) * minjerk((t - T["t_h1"]) / s.t_ramp)
        if t < T["t_h2"]:
            return s.f2
        return s.f2 * (1.0 - minjerk((t - T["t_h2"]) / s.t_ramp))

    def p_contact(self, t: float) -> float:
        return 1.0 if self.T["t_gate"] <= t < self.T["t_rel"] else 0.0

    die_at: float | None = None  # fault injection: SIGKILL itself at this episode time [s]

    def predict(self, state) -> Prediction:
        if self.t0_us is None:
            self.plan(state)
        t_obs = (state.utime - self.t0_us) * 1e-6
        if self.die_at is not None and t_obs >= self.die_at:
            os.kill(os.getpid(), signal.SIGKILL)  # an abrupt death, as a crashed policy process
        k = np.arange(self.num_frames)
        ts = t_obs + k * FRAME_PERIOD_US * 1e-6
        q = np.stack([self.q_ref(t) for t in ts])
        w = np.zeros((self.num_frames, 6))
        w[:, 2] = [self.f_ref(t) for t in ts]
        return Prediction(q_target=q, wrench_d=w, p_contact=self.p_contact(t_obs))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--arm", choices=["right", "left"], default="right")
    ap.add_argument("--tool", default="eraser", help="tool mounted on the arm (urdf/tools/<tool>.urdf)")
    ap.add_argument("--surface-z", type=float, default=None,
                    help="top of the compliant surface in the base frame [m] (default: 5 cm below the tool)")
    ap.add_argument("--f1", type=float, default=Script.f1, help="first press force [N]")
    ap.add_argument("--f2", type=float, default=Script.f2, help="second press force [N]")
    ap.add_argument("--time-scale", type=float, default=1.0,
                    help="multiply every phase duration by this (a short episode; default 1 = as written)")
    ap.add_argument("--realtime", action="store_true", help="own 5 Hz clock (else: answer lockstep chunk requests)")
    ap.add_argument("--duration", type=float, default=None, help="stop after this many wall seconds")
    ap.add_argument("--lcm", default=LCM_URL)
    ap.add_argument("--die-at", type=float, default=None,
                    help="fault injection: kill this process (SIGKILL) at this episode time [s]")
    a = ap.parse_args(argv)
    arm = chunk_t.ARM_RIGHT if a.arm == "right" else chunk_t.ARM_LEFT
    script = Script(surface_z=a.surface_z, f1=a.f1, f2=a.f2)
    pol = ScriptedPolicy(arm, a.tool, script if a.time_scale == 1.0 else script.scaled(a.time_scale))
    pol.die_at = a.die_at
    print(f"[scripted_policy] {a.arm} arm, tool {a.tool}, episode {pol.T['t_end']:.1f} s "
          f"({'real time' if a.realtime else 'lockstep requests'})", flush=True)
    serve(pol, arm, a.lcm, realtime=a.realtime, duration_s=a.duration,
          log=lambda m: print(m, flush=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
