"""The cucumber of the peel and cut experts, from the emulator's truth (scene kind "cucumber": a cylinder lying
on the board, ``size`` = (radius, length, 0), its axis the pose's z): the lines on its skin the tools work on."""
from __future__ import annotations

import dataclasses

import numpy as np

from .common import Expert, Plan, body, rot_z


@dataclasses.dataclass
class Cucumber:
    centre: np.ndarray  # [m], world
    axis: np.ndarray    # unit, world (horizontal when it lies on the board)
    up: np.ndarray      # unit, perpendicular to the axis, most upward
    radius: float       # [m]
    length: float       # [m]
    msg: object         # its tao.sim_object_t (peel_longest, cut_area, ...)

    def top(self, s: float) -> np.ndarray:
        """The top line of the skin at axial position s [m from the centre]."""
        return self.centre + s * self.axis + self.radius * self.up

    def bottom(self, s: float) -> np.ndarray:
        """Where the cross-section at s meets the board [m]."""
        return self.centre + s * self.axis - self.radius * self.up


def cucumber(truth, name: str = "cucumber") -> Cucumber:
    b = body(truth, name)
    a = b.R[:, 2] / np.linalg.norm(b.R[:, 2])
    up = np.array([0.0, 0.0, 1.0]) - a[2] * a
    return Cucumber(b.p, a, up / np.linalg.norm(up), float(b.size[0]), float(b.size[1]), b.msg)


def align(R0: np.ndarray, direction: np.ndarray, column: int) -> tuple[np.ndarray, float]:
    """R0 turned about the vertical so that its axis `column` (0 x, 1 y) lies along +-direction (the sign nearer
    R0's own axis): the tool's new orientation and the sign (+1: the axis along +direction)."""
    z = np.array([0.0, 0.0, 1.0])
    y = R0[:, column] - R0[2, column] * z
    d = direction - direction[2] * z
    sign = 1.0 if y @ d >= 0 else -1.0
    d = sign * d
    turn = np.arctan2(y[0] * d[1] - y[1] * d[0], y @ d)
    return rot_z(turn) @ R0, sign


class CucumberExpert(Expert):
    """The peel and cut experts' common opening: a person's free reach to above a point on the skin."""

    cuc: Cucumber

    def reach(self, p0, R0, R, target, across, along, turn: float) -> Plan:
        """A plan from (p0, R0): via a bowed waypoint to above `target` (on the skin) at a drawn height, aiming a
        few mm off (along `across` and `along`), then the correction onto it; the tool turned to R on the way
        (by `turn` [rad] about its z until the correction). Draws, in this order: speed, path bow, approach
        height, aim error."""
        rng = self.rng
        self.speed = rng.uniform(0.8, 1.25)
        bow = rng.uniform(-0.015, 0.015, size=2)
        self.above = rng.uniform(0.025, 0.04)
        aim = np.clip(rng.normal(0.0, 0.004, size=2), -0.008, 0.008)
        hover = target + self.cuc.up * self.above
        mid = 0.5 * (p0 + hover) + np.array([bow[0], bow[1], 0.015])
        pl = Plan(p0, R0)
        pl.move(mid, 0.8 / self.speed, R @ rot_z(turn), label="free")
        pl.move(hover + aim[0] * across + aim[1] * along, 0.8 / self.speed, label="free")
        pl.move(hover, 0.4 / self.speed, R, label="correct")
        return pl
