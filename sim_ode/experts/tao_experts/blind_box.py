"""Expert of Blind Box Sorting: grasp the can, lift it, weigh it on the wrist F/T sensor, put it into the bin for
its mass, let go.

    python -m tao_experts.blind_box --tool gripper --seed 3     (tools/hil_run.py --task blind_box runs it)

Plan (from the first truth: the can's and the bins' poses and sizes), all times from the first state:
  free     q0 -> above the can (approach 5-6 cm over its top: the fingertips clear it by 1-2 cm), the gripper
           opening to 85-95 mm on the way, aiming a few mm off (a person's first estimate), then a correction
  descend  straight down until the grasp centre is 3-4 cm below the can's top
  close    the opening target 0: the fingers stop on the can and squeeze with the drive's force limit (20 N);
           the emulator's grasp engages (sim_ode/README.md "Gripper")
  lift     the can's bottom 10-12 cm above the table (4-6 cm above the bins' walls)
  weigh    hold still: the decision anchor. The can's weight is the only cue: the mean of the compensated wrist
           force -F_ext,z [N] over the states of the hold (from 0.3 s after the lift) against the midpoint of the
           two nominal weights (0.5 (m_empty + m_full) g = 2.2 N; full 3.5-4.3 N, empty 0.44-0.54 N in the ID
           range). The truth's can_full is only logged beside it (they must agree: the tests check it)
  transfer at that height over the chosen bin, lower the can to 2.5-3.5 cm above the bin's floor (never onto it: position
           control would press the held can into it), open, rise
Position control throughout (p_contact 0, F_d 0): the arm carries the can, it does not press on anything.
Everything that varies (speed, aim error, opening, grasp depth, lift, release height, yaw) is drawn from --seed
in that order.
"""
from __future__ import annotations

import sys

import numpy as np

from .common import Expert, Plan, body, main, rot_z

G = 9.81  # [m/s^2]
M_EMPTY, M_FULL = 0.05, 0.40  # nominal can masses [kg] (sim_ode/scenes/tasks/blind_box.toml)
TCP_TO_TIP = 0.037            # the fingertips below the grasp centre [m] (urdf/tools/gripper.urdf: 0.18 - 0.143)


class BlindBoxExpert(Expert):
    """Scripted expert of the blind-box task (privileged: the can's and bins' poses from TAO_SIM_TRUTH; the routing
    decision from the wrist force, as the policy must make it)."""

    task = "blind_box"
    MISTAKES = {
        "wrong_bin": ("wrong_bin", "puts the can into the bin for the other mass"),
        "drop": ("dropped", "opens the gripper halfway to the bin, over the table"),
    }
    settle_s = 0.3   # after the lift, before the force counts [s]: the can's swing and the arm's settling
    weigh_s = 0.6    # the force is averaged over at least this [s]

    def plan(self, state, truth, p0, R0) -> Plan:
        rng = self.rng
        can = body(truth, "can")
        self.bins = {"full": body(truth, "bin_full"), "empty": body(truth, "bin_empty")}
        radius, height = float(can.size[0]), float(can.size[1])
        top = can.p + np.array([0.0, 0.0, 0.5 * height])
        self.table_z = float(can.p[2] - 0.5 * height)
        speed = rng.uniform(0.8, 1.2)                                    # a person's pace (durations / speed)
        aim = np.clip(rng.normal(0.0, 0.003, size=2), -0.006, 0.006)     # first estimate of the can's axis [m]
        self.opening = rng.uniform(0.085, 0.095)                         # opened to [m] (the can: 66 mm)
        depth = rng.uniform(0.03, 0.04)                                  # grasp centre below the can's top [m]
        lift = rng.uniform(0.10, 0.12)                                   # the can's bottom over the table [m]
        self.release_above = rng.uniform(0.025, 0.035)                   # its bottom over the bin's floor [m]
        yaw = rng.uniform(-0.15, 0.15)                                   # the fingers' turn about the vertical
        self.speed = speed
        self.R = rot_z(yaw) @ R0
        self.tcp_above_bottom = height - depth                           # grasp centre over the can's bottom
        above = TCP_TO_TIP + rng.uniform(0.013, 0.023)
        self.lift_z = self.table_z + lift + self.tcp_above_bottom
        p_grasp = np.array([top[0], top[1], top[2] - depth])
        p_above = np.array([top[0], top[1], top[2] + above])
        self.say(f"can at {np.round(can.p, 4).tolist()} (r {radius * 1e3:.0f} mm, h {height * 1e3:.0f} mm), "
                 f"grasp {depth * 1e3:.0f} mm under its top, lift to {self.lift_z:.3f} m, speed x{speed:.2f}")
        pl = Plan(p0, R0)
        pl.move(p_above + np.array([aim[0], aim[1], 0.0]), 1.2 / speed, self.R, gripper=self.opening, label="free")
        pl.move(p_above, 0.4 / speed, label="correct")
        pl.move(p_grasp, (above + depth) / 0.06 / speed, label="descend")
        pl.hold(0.9, gripper=0.0, label="close")
        pl.move(np.array([p_grasp[0], p_grasp[1], self.lift_z]), 1.0 / speed, label="lift")
        self.weigh_t0 = pl.end + self.settle_s
        pl.hold(self.settle_s + self.weigh_s, label="weigh")
        self.samples: list[tuple[float, float]] = []  # (t [s], -F_ext,z [N]) of the states seen
        self.decided = False
        return pl

    def predict(self, state):
        if self.t0_us is not None:
            self.samples.append(((state.utime - self.t0_us) * 1e-6, -float(state.wrench_ext[2])))
        return super().predict(state)

    def extend(self, state, truth, t: float) -> None:
        if self.decided:
            self.plan_.done = True
            return
        window = [f for ts, f in self.samples if ts >= self.weigh_t0]
        if t < self.weigh_t0 + self.weigh_s or len(window) < 2:
            return  # still weighing: the plan holds the can where it is
        weight = float(np.mean(window))
        full = weight > 0.5 * (M_EMPTY + M_FULL) * G
        can = body(truth, "can")
        self.say(f"weighed {weight:.2f} N over {len(window)} states: {'full' if full else 'empty'} "
                 f"(truth: {'full' if can.msg.can_full == 1 else 'empty'})")
        self.weighed = (weight, full, can.msg.can_full == 1)
        if self.mistake == "wrong_bin":
            full = not full
        target = self.bins["full" if full else "empty"]
        floor_z = float(target.p[2] - 0.5 * target.size[2])  # the bin's outer bottom (its floor: + the wall)
        pl, speed = self.plan_, self.speed
        if pl.end < t:
            pl.hold(t - pl.end + 0.05, label="decide")  # new motion starts now, not in the frames already sent
        p_from, _ = pl.end_pose
        p_over = np.array([target.p[0], target.p[1], self.lift_z])
        if self.mistake == "drop":
            p_mid = 0.5 * (p_from + p_over)
            pl.move(p_mid, 0.7 / speed, label="transfer")
            pl.hold(0.8, gripper=self.opening, label="drop")
            pl.move(p_over, 0.7 / speed, label="transfer")
        else:
            pl.move(p_over, 1.4 / speed, label="transfer")
        p_release = np.array([p_over[0], p_over[1], floor_z + 0.008 + self.release_above + self.tcp_above_bottom])
        pl.move(p_release, 0.7 / speed, label="lower")
        pl.hold(0.7, gripper=self.opening, label="release")
        pl.move(p_release + np.array([0.0, 0.0, 0.09]), 0.8 / speed, label="rise")
        self.decided = True
        pl.done = True


if __name__ == "__main__":
    sys.exit(main(BlindBoxExpert))
