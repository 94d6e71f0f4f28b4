"""Cutting Cucumber end to end (issue 15): the expert through the firmware saws through the cucumber onto the board;
pressing without slicing, sawing too lightly and chopping at several places fail for those reasons; OOD mounts the
other knife (its edge 15 mm further out: the contact comes earlier; duller); the same seed repeats exactly."""
from task_harness import TaskSuite
from tao_experts.cut import CutExpert


class TestCut(TaskSuite):
    TASK = "cut"
    EXPERT = CutExpert
    # The saw's stroke reversals ask up to 70-90 rad/s^2 of joint 4 (limit 20) and 2.2 rad/s (limit 2): the
    # reference and the limiter shape them (measured 15-18 mrad off the raw stream), as they must.
    STREAM_BEYOND_LIMITS = True

    def check_ood(self, id_run, ood_run):
        assert any(c.startswith('robot.tool = "../../../urdf/tools/knife_ood.urdf"') for c in ood_run.outcome["conditions"])
        assert "task.sharpness = 0.6 (ood)" in ood_run.outcome["conditions"]
        # The same plan (seed) meets the cucumber sooner with the taller blade.
        assert ood_run.first_contact_cycle() < id_run.first_contact_cycle()

    def test_the_cut_deepens_only_while_the_edge_presses_and_ends_on_the_board(self, task_tmp, binaries):
        r = self.run(task_tmp, self.SEEDS[0])
        truths = r.truths()
        cuc = [r.object(t, "cucumber") for t in truths]
        area = [c.cut_area for c in cuc]
        assert area[0] == 0.0 and max(area) == 1.0
        assert all(b >= a for a, b in zip(area, area[1:])), "a cut never closes"
        for prev, t, a, b in zip(truths, truths[1:], area, area[1:]):
            if b > a:
                assert t.task_contact or prev.task_contact, f"cut at cycle {t.cycle} without contact"
        # Through: the cut's depth at the axis is the cucumber's diameter (the edge on the board); the middle
        # column is half a column (0.3 mm) off the axis: its chord is 2 r sqrt(1 - 1/4096) long.
        d = 2 * cuc[0].size[0]
        assert abs(max(c.cut_depth for c in cuc) - d * (1 - 1 / 4096) ** 0.5) < 1e-9
