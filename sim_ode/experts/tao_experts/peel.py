"""Expert of Peeling Cucumber: put the peeler on one end of the cucumber, draw it along the top of the skin to the
other end pressing with a steady force inside the skin's band, look, peel again if the strip broke, lift off.

    python -m tao_experts.peel --seed 3                (tools/hil_run.py --task peel runs it)

Plan (from the first truth: the cucumber's pose, radius and length):
  free     q0 -> a bowed waypoint -> above the stroke's start, aiming a few mm off, then corrected; the peeler
           turned about the vertical so that its stroke direction (the tool's y) lies along the cucumber
  touch    gate on 1 cm above the skin; the reference sinks to the skin's expected compression below the top
           while F_d ramps 0 -> F_peel (4-6 N: the middle of the 2-9 N band the strip needs)
  stroke   along the axis from 12-25 mm inside one end to 12-25 mm inside the other (150-175 mm of the 200 mm
           cucumber) at 5-8 cm/s, F_d = F_peel on the skin plus the friction a person pulls against (mu_hat 0.3
           along the motion: with the admittance's 100 N/m anchor, 1.5 N of drag would leave the blade 15 mm
           behind its reference)
  look     pressing in place; then the truth's longest strip: stroke again (at most once) or
  release  F_d -> 0, lift 3 cm (gate still on), gate off, back up
Variation from --seed, drawn in this order: force, stroke speed, the two end margins, the peeler's turn, then the
reach's speed, path bow, approach height, aim error (cucumber.CucumberExpert.reach).
"""
from __future__ import annotations

import sys

import numpy as np

from .common import Plan, constant, main, ramp
from .cucumber import CucumberExpert, align, cucumber

SKIN_K_NOMINAL = 6000.0  # [N/m] the expert's idea of the skin under the blade: the reference sinks F/k below it
MU_HAT = 0.3             # the friction of the blade on the skin a person learned to pull against [-]
CORRECTIONS = 1          # strokes again if the strip broke
PEEL_FRACTION = 0.5      # the paper's criterion (the expert checks its strip against it)


class PeelExpert(CucumberExpert):
    """Scripted expert of the peel task (privileged: the cucumber's pose and the strips from TAO_SIM_TRUTH)."""

    task = "peel"
    MISTAKES = {
        "hover": ("missed_surface", "draws the peeler along 1 cm above the skin, by position (gate off)"),
        "dig": ("dug_in", "presses with 20 N, far above the 9 N the strip survives"),
        "short": ("short_peel", "one stroke of 40 mm, inside the force band"),
    }

    def plan(self, state, truth, p0, R0) -> Plan:
        rng = self.rng
        self.cuc = c = cucumber(truth)
        self.f_peel = rng.uniform(4.0, 6.0)
        self.v_stroke = rng.uniform(0.05, 0.08)
        m0, m1 = rng.uniform(0.012, 0.025, size=2)
        turn = rng.uniform(-0.05, 0.05)
        if self.mistake == "dig":
            self.f_peel = 20.0
        R, sign = align(R0, c.axis, 1)
        self.R = R
        self.d = sign * c.axis  # the stroke direction (the peeler's y)
        self.s0 = -sign * (0.5 * c.length - m0)
        self.s1 = sign * (0.5 * c.length - m1)
        if self.mistake == "short":
            self.s1 = self.s0 + sign * 0.04
        self.depth = self.f_peel / SKIN_K_NOMINAL
        self.corrections = 0
        self.phase = "stroke"
        start = c.top(self.s0)
        pl = self.reach(p0, R0, R, start, np.cross(c.up, self.d), self.d, turn)
        speed, above = self.speed, self.above
        self.say(f"cucumber r {c.radius * 1e3:.1f} mm x {c.length * 1e3:.0f} mm, top at "
                 f"{np.round(c.top(0.0), 4).tolist()}; peel {self.f_peel:.1f} N at {self.v_stroke:.3f} m/s over "
                 f"{abs(self.s1 - self.s0) * 1e3:.0f} mm")
        if self.mistake == "hover":  # by position, the blade 1 cm above the skin all along
            pl.move(start + c.up * 0.01, 0.6 / speed, label="approach (mistake)")
            pl.move(c.top(self.s1) + c.up * 0.01, abs(self.s1 - self.s0) / self.v_stroke, label="air stroke (mistake)")
            self.release(pl, gate=False)
            return pl
        pl.move(start + c.up * (self.depth + 0.01), (above - 0.01) / 0.04 / speed, label="approach")
        f = self.press()
        pl.move(start - c.up * self.depth, 0.8 / speed, wrench=ramp(np.zeros(6), f), gate=True, label="touch")
        pl.hold(0.3, wrench=constant(f), gate=True, label="settle")
        self.stroke(pl)
        return pl

    def press(self) -> np.ndarray:
        """F_peel on the skin (environment on tool: along the cucumber's up)."""
        return np.concatenate([self.f_peel * self.cuc.up, np.zeros(3)])

    def stroke(self, pl: Plan) -> None:
        c, f = self.cuc, self.press()
        a, e = c.top(self.s0) - c.up * self.depth, c.top(self.s1) - c.up * self.depth

        def w(tau, s):  # plus the drag against the motion, full once it moves at a quarter of its peak speed
            shape = min(1.0, 4.0 * 16.0 * s * s * (1.0 - s) * (1.0 - s))
            out = f.copy()
            out[:3] -= MU_HAT * self.f_peel * shape * self.d
            return out
        pl.move(e, np.linalg.norm(e - a) / self.v_stroke, wrench=w, gate=True, label="stroke")
        self.stroke_end = pl.end
        pl.hold(0.3, wrench=constant(f), gate=True, label="look")

    def release(self, pl: Plan, gate: bool = True) -> None:
        self.phase = "release"
        pl.hold(0.4, wrench=ramp(pl.end_wrench, np.zeros(6)), gate=gate, label="release")
        p = pl.end_pose[0]
        pl.move(p + self.cuc.up * 0.03, 0.6 / self.speed, wrench=constant(np.zeros(6)), gate=gate, label="lift")
        pl.move(p + self.cuc.up * 0.06, 0.6 / self.speed, gate=False, label="retreat")
        pl.done = True

    def extend(self, state, truth, t) -> None:
        pl = self.plan_
        if self.phase != "stroke":
            pl.done = True
            return
        if t < self.stroke_end + 0.1:  # this truth is from before the stroke ended: look again later
            pl.hold(0.3, wrench=constant(self.press()), gate=True, label="look")
            return
        c = cucumber(truth)
        longest = c.msg.peel_longest
        if longest <= PEEL_FRACTION * c.length and self.corrections < CORRECTIONS and self.mistake is None:
            self.corrections += 1
            self.say(f"t {t:.2f} s: longest strip {longest * 1e3:.0f} mm: peeling again")
            p = pl.end_pose[0]
            pl.hold(0.3, wrench=ramp(self.press(), np.zeros(6)), gate=True, label="ease off")
            pl.move(p + c.up * 0.015, 0.5, wrench=constant(np.zeros(6)), gate=True, label="lift")
            back = c.top(self.s0) + c.up * 0.015
            pl.move(back, np.linalg.norm(back - pl.end_pose[0]) / 0.1, gate=False, label="back")
            pl.move(c.top(self.s0) - c.up * self.depth, 0.8, wrench=ramp(np.zeros(6), self.press()), gate=True,
                    label="touch")
            self.stroke(pl)
            return
        self.say(f"t {t:.2f} s: longest strip {longest * 1e3:.0f} mm: lifting off")
        self.release(pl)


if __name__ == "__main__":
    sys.exit(main(PeelExpert))
