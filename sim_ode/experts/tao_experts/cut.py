"""Expert of Cutting Cucumber: put the knife's edge across the cucumber, saw back and forth along the edge while
pressing down with a steady force until the edge stands on the board, lift off.

    python -m tao_experts.cut --seed 3                 (tools/hil_run.py --task cut runs it)

Plan (from the first truth: the cucumber's pose, radius and length):
  free     q0 -> a bowed waypoint -> above the place of the cut (within 4 cm of the middle), aiming a few mm off,
           then corrected; the knife turned about the vertical so that its blade (the tool's y-z plane) lies
           across the cucumber
  touch    gate on 1 cm above the skin; the reference sinks to the top while F_d ramps 0 -> 2 N (the edge rests on
           the skin)
  saw      strokes along the edge (+-20-28 mm at 1.3-1.7 Hz: 10-19 cm/s on average) while the reference descends
           to 5 mm under the board over 2-2.5 s and F_d ramps to F_cut (10-14 N: above the ~5 N the flesh holds
           a slicing edge with, below the 20 N of a push cut), plus the flesh's drag on the blade a person saws
           against (mu_hat 0.3 x F_cut along the motion); near the board (60-90 % through, the truth's cut depth)
           the press eases to half, and the admittance stops the edge on the board
  look     one more stroke pressing; then the truth's cut: saw again (at most twice) or
  release  F_d -> 0, lift out of the cut 6 cm above the board (gate still on), gate off, back up
Variation from --seed, drawn in this order: force, stroke amplitude and frequency, descent time, where along the
cucumber, the knife's turn, then the reach's speed, path bow, approach height, aim error
(cucumber.CucumberExpert.reach).
"""
from __future__ import annotations

import sys

import numpy as np

from .common import Plan, constant, main, minjerk, ramp
from .cucumber import CucumberExpert, align, cucumber

MU_HAT = 0.3      # the flesh's drag on the blade, per newton pressed, a person saws against [-]
F_TOUCH = 2.0     # [N] the edge resting on the skin before the saw
UNDER_BOARD = 0.005  # [m] the reference's depth under the board: the anchor adds ~0.5 N, the board holds the edge
MORE = 2          # extra rounds of strokes if not through
EASE = 0.5        # the press falls by this fraction near the board [-] (ease())


class CutExpert(CucumberExpert):
    """Scripted expert of the cut task (privileged: the cucumber's pose and the cut from TAO_SIM_TRUTH)."""

    task = "cut"
    MISTAKES = {
        "push": ("no_slicing", "presses 12 N straight down without sawing: a push cut needs 20 N"),
        "light": ("too_little_force", "saws with 2.5 N, under what the flesh holds a slicing edge with"),
        "chop": ("unstable_contact", "four short light chops at different places, lifting out of each"),
    }

    def plan(self, state, truth, p0, R0) -> Plan:
        rng = self.rng
        self.cuc = c = cucumber(truth)
        self.f_cut = rng.uniform(10.0, 14.0)
        self.amp = rng.uniform(0.02, 0.028)
        self.freq = rng.uniform(1.3, 1.7)
        self.t_down = rng.uniform(2.0, 2.5)
        self.s_cut = rng.uniform(-0.04, 0.04)
        turn = rng.uniform(-0.04, 0.04)
        if self.mistake == "light":
            self.f_cut = 2.5
        R, _ = align(R0, c.axis, 0)  # the blade's normal (the tool's x) along the cucumber
        self.R = R
        self.u = R[:, 1] - R[2, 1] * np.array([0.0, 0.0, 1.0])  # the slicing direction (the edge: the tool's y)
        self.u /= np.linalg.norm(self.u)
        self.more = 0
        self.depth_frac = 0.0  # the cut's depth / the diameter, from the latest truth
        self.phase = "saw"
        top = c.top(self.s_cut)
        pl = self.reach(p0, R0, R, top, self.u, c.axis, turn)
        speed, above = self.speed, self.above
        self.say(f"cucumber r {c.radius * 1e3:.1f} mm, cut at {self.s_cut * 1e3:+.0f} mm, top at "
                 f"{np.round(top, 4).tolist()}; saw {self.f_cut:.1f} N, +-{self.amp * 1e3:.0f} mm at "
                 f"{self.freq:.2f} Hz")
        if self.mistake == "chop":
            self.chops(pl)
            return pl
        pl.move(top + c.up * 0.01, (above - 0.01) / 0.04 / speed, label="approach")
        touch = np.concatenate([F_TOUCH * c.up, np.zeros(3)])
        pl.move(top, 0.6 / speed, wrench=ramp(np.zeros(6), touch), gate=True, label="touch")
        if self.mistake == "push":
            f = np.concatenate([12.0 * c.up, np.zeros(3)])
            pl.move(c.bottom(self.s_cut) - c.up * UNDER_BOARD, self.t_down, wrench=ramp(touch, f), gate=True,
                    label="push (mistake)")
            pl.hold(1.5, wrench=constant(f), gate=True, label="push (mistake)")
            self.stroke_end = pl.end
            return pl
        self.saw(pl, c.bottom(self.s_cut) - c.up * UNDER_BOARD, self.t_down, touch)
        return pl

    def press(self) -> np.ndarray:
        return np.concatenate([self.f_cut * self.cuc.up, np.zeros(3)])

    def saw(self, pl: Plan, p_end: np.ndarray, t_down: float, w_start: np.ndarray) -> None:
        """Whole strokes along the edge while the reference goes from the plan's end to p_end over t_down, then
        one stroke more at p_end; F_d from w_start to F_cut over the descent, plus the drag against the motion."""
        cycles = int(np.ceil(t_down * self.freq)) + 1
        duration = cycles / self.freq
        p_start = pl.end_pose[0]
        amp, freq, u, f = self.amp, self.freq, self.u, self.press()

        def path(s):
            tau = s * duration
            return p_start + min(1.0, tau / t_down) * (p_end - p_start) + amp * np.sin(2 * np.pi * freq * tau) * u

        def wrench(tau, s):
            w = (w_start + min(1.0, tau / (0.5 * t_down)) * (f - w_start)) * self.ease()
            v = np.cos(2 * np.pi * freq * tau)  # the stroke's velocity along u, / its peak
            out = w.copy()
            out[:3] -= MU_HAT * self.f_cut * np.tanh(4.0 * v) * u
            return out
        pl.move(path(1.0), duration, wrench=wrench, gate=True, label="saw", path=path)
        self.stroke_end = pl.end
        pl.hold(0.2, wrench=constant(f), gate=True, label="look")

    def ease(self) -> float:
        """A person eases off as the blade nears the board (the cut's depth from the truth of the latest state):
        the press falls to half between 60 and 90 % of the way through, so that the edge meets the board gently."""
        return 1.0 - EASE * minjerk((self.depth_frac - 0.6) / 0.3)

    def predict(self, state):
        if self.t0_us is not None:  # planned: watch the cut deepen (privileged) for ease()
            c = cucumber(self.truth(state))
            self.depth_frac = c.msg.cut_depth / (2.0 * c.radius)
        return super().predict(state)

    def chops(self, pl: Plan) -> None:
        """The unstable-contact mistake: four light chops 12 mm apart, each lifted out of its cut."""
        c = self.cuc
        f = np.concatenate([6.0 * c.up, np.zeros(3)])
        for k in range(4):
            s = self.s_cut + (k - 1.5) * 0.012
            top = c.top(s)
            pl.move(top + c.up * 0.01, 0.4, label="chop approach (mistake)")
            pl.move(top - c.up * 0.01, 0.35, wrench=ramp(np.zeros(6), f), gate=True, label="chop (mistake)")
            pl.move(top + c.up * 0.02, 0.4, wrench=constant(np.zeros(6)), gate=True, label="chop lift (mistake)")
        self.stroke_end = pl.end
        pl.move(pl.end_pose[0] + c.up * 0.03, 0.5, gate=False, label="retreat")
        pl.done = True

    def release(self, pl: Plan) -> None:
        self.phase = "release"
        c = self.cuc
        pl.hold(0.3, wrench=ramp(pl.end_wrench, np.zeros(6)), gate=True, label="release")
        out = c.top(self.s_cut) + c.up * 0.02  # up out of the cut, along the blade's plane
        pl.move(out, 0.8 / self.speed, wrench=constant(np.zeros(6)), gate=True, label="lift")
        pl.move(out + c.up * 0.03, 0.5 / self.speed, gate=False, label="retreat")
        pl.done = True

    def extend(self, state, truth, t) -> None:
        pl = self.plan_
        if self.phase != "saw":
            pl.done = True
            return
        if t < self.stroke_end + 0.1:  # this truth is from before the strokes ended: look again later
            pl.hold(0.2, wrench=constant(pl.end_wrench), gate=True, label="look")
            return
        c = cucumber(truth)
        through = truth.task_value >= 1.0
        if not through and self.more < MORE and self.mistake is None:
            self.more += 1
            self.say(f"t {t:.2f} s: {100 * c.msg.cut_area:.0f} % of the section cut: sawing on ({self.more})")
            self.saw(pl, pl.end_pose[0], 1.0 / self.freq, self.press())
            return
        self.say(f"t {t:.2f} s: {100 * c.msg.cut_area:.0f} % of the section cut: lifting off")
        self.release(pl)


if __name__ == "__main__":
    sys.exit(main(CutExpert))
