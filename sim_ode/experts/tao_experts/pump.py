"""Expert of Pressing Pump Head: reach over the pump head, press it down with a regulated force, hold, let go.

    python -m tao_experts.pump --seed 3                (tools/hil_run.py --task pump runs it)

Plan (from the first truth: the head's pose and size), all times from the first state:
  free     q0 -> via a bowed waypoint -> above the head (2.5-4.5 cm), aiming a few mm off (a person's first
           estimate), then a short correction onto the head's centre
  descend  gate on a little above the head; the tool centre's reference sinks to `anchor_depth` below the head's
           top while F_d,z ramps 0 -> F_press (16.5-19 N: above the 15.4 N the stiffest ID spring needs at the
           dispensing travel, 6 N under the 25 N limit) over 1.3-1.8 s (slowly enough that the head meets its
           stop with ~2-3 N of overshoot); the admittance finds the head wherever it is
  hold     F_press for 0.4-0.9 s: the head sits on its stop or just above it
  release  F_d -> 0, the reference rises above the head (gate still on: the spring pushes the pad up), gate off
Everything that varies (speed, waypoints, aim error, force, ramp, hold) is drawn from --seed in that order.
"""
from __future__ import annotations

import sys

import numpy as np

from .common import Expert, Plan, body, constant, main, ramp, rot_z


class PumpExpert(Expert):
    """Scripted expert of the pump task (privileged: the head's pose from TAO_SIM_TRUTH)."""

    task = "pump"
    MISTAKES = {
        "too_hard": ("too_hard", "presses with 35 N, beyond the 25 N limit"),
        "not_far_enough": ("not_pressed", "presses with 6 N, short of the spring's force at the dispensing travel"),
    }
    anchor_depth = 0.012  # reference below the head's top [m]: within the 15 mm travel, the weak anchor adds ~0.3 N

    def plan(self, state, truth, p0, R0) -> Plan:
        rng = self.rng
        head = body(truth, "pump")
        top = head.top()
        speed = rng.uniform(0.8, 1.25)                     # a person's pace (durations / speed)
        bow = rng.uniform(-0.015, 0.015, size=2)           # the free motion's path: a bowed waypoint
        above = rng.uniform(0.025, 0.045)                  # approach height over the head [m]
        aim = np.clip(rng.normal(0.0, 0.004, size=2), -0.008, 0.008)  # first estimate of the head's centre [m]
        f_press = rng.uniform(16.5, 19.0)                  # press force [N]
        t_ramp = rng.uniform(1.3, 1.8)                     # force ramp [s]: the head meets its stop gently
        hold = rng.uniform(0.4, 0.9)                       # [s]
        yaw = rng.uniform(-0.14, 0.14)                     # the pad's turn about the vertical [rad]
        if self.mistake == "too_hard":
            f_press = 35.0
        elif self.mistake == "not_far_enough":
            f_press = 6.0
        R = rot_z(yaw) @ R0
        p_above_aim = np.array([top[0] + aim[0], top[1] + aim[1], top[2] + above])
        p_above = np.array([top[0], top[1], top[2] + above])
        mid = 0.5 * (p0 + p_above_aim) + np.array([bow[0], bow[1], 0.01])
        self.say(f"head top at {np.round(top, 4).tolist()}, press {f_press:.1f} N for {hold:.2f} s, speed x{speed:.2f}")
        pl = Plan(p0, R0)
        pl.move(mid, 0.8 / speed, R, label="free")
        pl.move(p_above_aim, 0.8 / speed, label="free")
        pl.move(p_above, 0.4 / speed, label="correct")
        # Gate on 1 cm above the head (the admittance then meets it compliantly), the reference on to the anchor.
        p_gate = np.array([top[0], top[1], top[2] + 0.01])
        pl.move(p_gate, (above - 0.01) / 0.04 / speed, label="approach")
        f = np.array([0, 0, f_press, 0, 0, 0.0])
        pl.move(np.array([top[0], top[1], top[2] - self.anchor_depth]), t_ramp, wrench=ramp(np.zeros(6), f),
                gate=True, label="press")
        pl.hold(hold, wrench=constant(f), gate=True, label="hold")
        pl.hold(0.4, wrench=ramp(f, np.zeros(6)), gate=True, label="release")
        pl.move(p_gate + np.array([0, 0, 0.015]), 0.6 / speed, wrench=constant(np.zeros(6)), gate=True, label="lift")
        pl.move(p_above + np.array([0, 0, 0.01]), 0.6 / speed, label="retreat")
        pl.done = True
        return pl


if __name__ == "__main__":
    sys.exit(main(PumpExpert))
