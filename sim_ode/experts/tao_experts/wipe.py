"""Expert of Wiping Whiteboard Marks: put the eraser on the board, wipe over the marks in strokes with a steady
pressing force, look, wipe again where ink is left, lift off.

    python -m tao_experts.wipe --seed 3                (tools/hil_run.py --task wipe runs it)

Plan (from the first truth: the board's pose and size, the box of its dirty target cells, ``ink_box``):
  free     q0 -> a bowed waypoint -> above the first stroke's start, aiming a few mm off, then corrected
  touch    gate on 1 cm above the board; the reference sinks to the felt's expected compression below the
           surface while F_d,z ramps 0 -> F_wipe (12-18 N over the 150 x 50 mm felt: 1.6-2.4 kPa)
  strokes  back and forth along the eraser's short side (its long side sweeps the marks), 4 passes per column
           of the marks' extent, at 0.12-0.18 m/s; the desired wrench adds the friction a person pushes
           against (F_d,t = -mu_hat F_wipe along the motion, mu_hat = 0.32): with the admittance's weak anchor
           (100 N/m) an uncompensated 4-6 N of friction would drag the pad 4-6 cm behind its reference
  look     a short pause pressing in place; then the truth's ink box: wipe it again (at most twice) or
  release  F_d -> 0, lift 3 cm (gate still on), gate off, back up
Variation from --seed, drawn in this order: speed, path bow, approach height, aim error, force, stroke speed,
overshoot, the eraser's turn, the column's offset.
"""
from __future__ import annotations

import sys

import numpy as np

from .common import Expert, Plan, body, constant, main, ramp, rot_z, tool_pad

FELT_K_NOMINAL = 5000.0  # [N/m] the expert's idea of its pad: the reference sinks F/k below the surface
MU_HAT = 0.32            # the friction a person learned to push against [-]
PASSES = 4               # per column
CORRECTIONS = 2          # rounds of wiping what is left


class WipeExpert(Expert):
    """Scripted expert of the wipe task (privileged: the board's pose and the dirty cells from TAO_SIM_TRUTH)."""

    task = "wipe"
    MISTAKES = {
        "light": ("insufficient_pressure", "wipes with 3 N, under the felt's threshold pressure over its area"),
        "lift_off": ("lost_contact", "touches the board, then makes its strokes 1.5 cm above it"),
    }

    def plan(self, state, truth, p0, R0) -> Plan:
        rng = self.rng
        self.board = body(truth, "board")
        pad = tool_pad(self.tool)
        self.pad_long, self.pad_short = float(pad[0]), float(pad[1])
        speed = rng.uniform(0.8, 1.25)
        bow = rng.uniform(-0.015, 0.015, size=2)
        above = rng.uniform(0.025, 0.04)
        aim = np.clip(rng.normal(0.0, 0.004, size=2), -0.008, 0.008)
        self.f_wipe = rng.uniform(12.0, 18.0)
        self.v_stroke = rng.uniform(0.12, 0.18)
        self.over = rng.uniform(0.01, 0.02)
        yaw = rng.uniform(-0.08, 0.08)
        if self.mistake == "light":
            self.f_wipe = 3.0
        self.R = rot_z(yaw) @ R0
        n = self.board.R[:, 2]
        # Strokes along the eraser's short side (u), columns along its long side (v), both in the board's plane.
        self.u = self.R[:, 1] - n * (self.R[:, 1] @ n)
        self.u /= np.linalg.norm(self.u)
        self.v = np.cross(n, self.u)
        self.n = n
        self.depth = self.f_wipe / FELT_K_NOMINAL
        self.speed = speed
        self.corrections = 0
        self.phase = "strokes"
        passes = self.coverage(self.board.msg.ink_box, PASSES)
        start = passes[0][0]
        self.say(f"board top at {np.round(self.board.top(), 4).tolist()}, wipe {self.f_wipe:.1f} N at "
                 f"{self.v_stroke:.2f} m/s, {len(passes)} passes")
        pl = Plan(p0, R0)
        hover = start + n * (self.depth + above)
        mid = 0.5 * (p0 + hover) + np.array([bow[0], bow[1], 0.015])
        pl.move(mid, 0.8 / speed, self.R, label="free")
        pl.move(hover + aim[0] * self.u + aim[1] * self.v, 0.8 / speed, label="free")
        pl.move(hover, 0.4 / speed, label="correct")
        p_gate = start + n * (self.depth + 0.01)
        pl.move(p_gate, (above - 0.01) / 0.04 / speed, label="approach")
        f = self.press()
        pl.move(start, 0.8 / speed, wrench=ramp(np.zeros(6), f), gate=True, label="touch")
        pl.hold(0.3, wrench=constant(f), gate=True, label="settle")
        self.strokes(pl, passes)
        return pl

    def press(self) -> np.ndarray:
        """The pressing wrench: F_wipe into the board (environment on tool: along the board's normal)."""
        return np.concatenate([self.f_wipe * self.n, np.zeros(3)])

    def coverage(self, ink_box, passes: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """Passes (start, end) at contact depth that sweep the board-frame box ink_box = (x0, y0, x1, y1)."""
        b = self.board
        top = b.top()
        corners = [b.p + b.R @ np.array([x, y, 0.5 * b.size[2]]) for x in (ink_box[0], ink_box[2])
                   for y in (ink_box[1], ink_box[3])]
        us = [(c - top) @ self.u for c in corners]
        vs = [(c - top) @ self.v for c in corners]
        reach = self.pad_long - 0.02  # a column's useful width: 1 cm of overlap at either end
        ncol = max(1, int(np.ceil((max(vs) - min(vs)) / reach)))
        if ncol == 1:
            cols = [0.5 * (max(vs) + min(vs)) + self.rng.normal(0.0, 0.003)]
        else:
            cols = list(np.linspace(min(vs) + 0.5 * reach, max(vs) - 0.5 * reach, ncol))
        ua = min(us) - 0.5 * self.pad_short - self.over
        ub = max(us) + 0.5 * self.pad_short + self.over
        out = []
        base = top - self.n * self.depth
        for c in cols:
            a, e = base + ua * self.u + c * self.v, base + ub * self.u + c * self.v
            for k in range(passes):
                out.append((a, e) if k % 2 == 0 else (e, a))
        return out

    def strokes(self, pl: Plan, passes) -> None:
        f = self.press()
        for k, (a, e) in enumerate(passes):
            p_now = pl.end_pose[0]
            if np.linalg.norm(p_now - a) > 1e-6:  # to the next column's start, pressing
                pl.move(a, max(0.4, np.linalg.norm(p_now - a) / self.v_stroke), wrench=constant(f), gate=True,
                        label="shift")
            if self.mistake == "lift_off":
                lift = self.n * (self.depth + 0.015)
                if k == 0:  # let go of the board compliantly (gate on, F_d -> 0 while rising), then in the air
                    pl.move(a + lift, 0.5, wrench=ramp(f, np.zeros(6)), gate=True, label="lift (mistake)")
                pl.move(e + lift, np.linalg.norm(e - a) / self.v_stroke, wrench=constant(np.zeros(6)), gate=False,
                        label="air pass (mistake)")
                continue
            pl.move(e, np.linalg.norm(e - a) / self.v_stroke, wrench=self.stroke_wrench(a, e), gate=True,
                    label="stroke")
        self.strokes_end = pl.end
        self.look(pl)

    def look(self, pl: Plan) -> None:
        """Stay where the strokes ended (pressing, unless the mistake lifted off) while looking at the board."""
        lifted = self.mistake == "lift_off"
        pl.hold(0.3, wrench=constant(np.zeros(6) if lifted else self.press()), gate=not lifted, label="look")

    def stroke_wrench(self, a, e):
        """F_wipe into the board plus the friction it meets, against the motion (smooth through the reversals:
        full once the pass moves at a quarter of its peak speed)."""
        f = self.press()
        d = (e - a) / np.linalg.norm(e - a)

        def w(tau, s):
            shape = min(1.0, 4.0 * 16.0 * s * s * (1.0 - s) * (1.0 - s))  # min-jerk speed / peak, x4, clipped
            out = f.copy()
            out[:3] -= MU_HAT * self.f_wipe * shape * d
            return out
        return w

    def extend(self, state, truth, t) -> None:
        pl = self.plan_
        if self.phase == "strokes":
            if t < self.strokes_end + 0.1:  # this truth is from before the last stroke ended: look again later
                self.look(pl)
                return
            b = body(truth, "board")
            dirty = bool(np.any(np.asarray(b.msg.ink_box) != 0.0))
            if dirty and self.corrections < CORRECTIONS and self.mistake is None:
                self.corrections += 1
                self.say(f"t {t:.2f} s: ink left {b.msg.ink_left:.3f} in {np.round(b.msg.ink_box, 3).tolist()}: "
                         f"wiping again ({self.corrections})")
                self.strokes(pl, self.coverage(b.msg.ink_box, 2))
                return
            self.say(f"t {t:.2f} s: ink left {b.msg.ink_left:.3f}, clean {truth.task_value:.3f}: lifting off")
            self.phase = "release"
            gate = not self.mistake == "lift_off"
            pl.hold(0.4, wrench=ramp(pl.end_wrench, np.zeros(6)), gate=gate, label="release")
            p = pl.end_pose[0]
            pl.move(p + self.n * 0.03, 0.6 / self.speed, wrench=constant(np.zeros(6)), gate=gate, label="lift")
            pl.move(p + self.n * 0.06, 0.6 / self.speed, gate=False, label="retreat")
            pl.done = True


if __name__ == "__main__":
    sys.exit(main(WipeExpert))
