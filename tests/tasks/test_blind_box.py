"""Blind Box Sorting end to end (issue 15): the expert through the firmware weighs the can on the wrist sensor and
puts it into the bin for its mass (a full and an empty can); the other bin and a drop on the way fail for those
reasons; OOD flickers the key light and changes nothing of the physics; the same seed repeats exactly."""
import os

import lcm
import numpy as np

from task_harness import TaskSuite
from tao import state_t
from tao_experts.blind_box import BlindBoxExpert

G = 9.81


def states(run):
    return [state_t.decode(e.data) for e in lcm.EventLog(os.path.join(run.out, "firmware.lcmlog"), "r")
            if e.channel == "TAO_STATE_RIGHT"]


class TestBlindBox(TaskSuite):
    TASK = "blind_box"
    EXPERT = BlindBoxExpert
    SEEDS = (1, 2)  # seed 1 draws a full can, seed 2 an empty one (checked below)

    def check_ood(self, id_run, ood_run):
        assert any(c.startswith("light[0].flicker_hz[0] = ") and c.endswith(" (ood)")
                   for c in ood_run.outcome["conditions"])
        assert any(c.startswith("light[0].flicker_depth[1] = ") for c in ood_run.outcome["conditions"])
        # The light is the cameras' only: the same physics, the same firmware record, the same outcome.
        assert ood_run.summary["digest"] == id_run.summary["digest"]
        assert ood_run.outcome["code"] == id_run.outcome["code"]

    def test_the_ci_seeds_sort_a_full_and_an_empty_can(self, task_tmp, binaries):
        kinds = [self.run(task_tmp, s).object(self.run(task_tmp, s).truths()[0], "can").can_full for s in self.SEEDS]
        assert sorted(kinds) == [0, 1], kinds

    def test_the_held_can_weighs_on_the_compensated_wrist_force(self, task_tmp, binaries):
        """The cue the policy must use: while the can hangs still in the grasp, -F_ext,z of the firmware's 30 Hz
        state is its weight (the emulator's truth mass); the state's gripper opening is the truth's."""
        for seed in self.SEEDS:
            r = self.run(task_tmp, seed)
            truths = {t.cycle: t for t in r.truths()}
            z0 = r.object(r.truths()[0], "can").p_world[2]  # standing on the table
            held = []
            for s in states(r):
                t = truths.get(s.cycle)
                if t is None:
                    continue
                can = r.object(t, "can")
                assert abs(s.gripper_opening - t.gripper_opening) < 2e-3  # 100 Hz feedback, <= 10 ms old
                if can.grasped and np.linalg.norm(can.v_world) < 2e-3 and can.p_world[2] > z0 + 0.05:  # lifted
                    held.append((-s.wrench_ext[2], can.mass))
            assert len(held) >= 10, f"seed {seed}: the can hung still in the grasp for {len(held)} states"
            f, m = np.mean([h[0] for h in held]), held[0][1]
            # Tolerance: sensor noise 0.1 N (averaged), drift 0.01 N/sqrt(s), the arm's residual motion.
            assert abs(f - m * G) < 0.1 * m * G + 0.15, f"seed {seed}: {f:.2f} N for {m:.3f} kg"
