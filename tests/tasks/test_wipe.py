"""Wiping Whiteboard Marks end to end (issue 15): the expert through the firmware wipes >= 95 % of the mark
area; wiping too lightly and lifting off fail for those reasons; OOD mounts the other eraser (its face 25 mm
further out: the contact comes earlier); the same seed repeats exactly."""
from task_harness import TaskSuite
from tao_experts.wipe import WipeExpert


def first_contact_cycle(run):
    return next(t.cycle for t in run.truths() if t.task_contact)


class TestWipe(TaskSuite):
    TASK = "wipe"
    EXPERT = WipeExpert

    def check_ood(self, id_run, ood_run):
        assert any(c.startswith('robot.tool = "../../../urdf/tools/eraser_foam.urdf"') for c in ood_run.outcome["conditions"])
        assert 'robot.tool_material = "foam_pad" (ood)' in ood_run.outcome["conditions"]
        # The same plan (seed) meets the board sooner with the longer eraser.
        assert first_contact_cycle(ood_run) < first_contact_cycle(id_run)

    def test_the_ink_goes_down_only_while_the_eraser_is_on_the_board(self, task_tmp, binaries):
        r = self.run(task_tmp, self.SEEDS[0])
        truths = r.truths()
        ink = [r.object(t, "board").ink_left for t in truths]
        assert ink[0] == 1.0 and ink[-1] < 0.05
        assert all(b <= a for a, b in zip(ink, ink[1:])), "ink never comes back"
        for prev, t, i0, i1 in zip(truths, truths[1:], ink, ink[1:]):
            if i1 < i0:
                assert t.task_contact or prev.task_contact, f"ink wiped at cycle {t.cycle} without contact"
