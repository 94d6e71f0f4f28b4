"""Peeling Cucumber end to end (issue 15): the expert through the firmware peels a continuous strip longer than half
the cucumber; the peeler held above the skin, pressed too hard, or drawn too short fails for that reason; OOD
lowers the table (and the cucumber on it) by 3 cm; the same seed repeats exactly."""
from task_harness import TaskSuite
from tao_experts.peel import PeelExpert


class TestPeel(TaskSuite):
    TASK = "peel"
    EXPERT = PeelExpert

    def check_ood(self, id_run, ood_run):
        # Cycle 0's truth: the same ID draw, the cucumber (and its board) 3 cm lower, nowhere else moved.
        for name in ("cucumber", "board"):
            ci, co = (r.object(r.truths()[0], name) for r in (id_run, ood_run))
            assert abs((co.p_world[2] - ci.p_world[2]) + 0.03) < 1e-9, name
            assert abs(co.p_world[0] - ci.p_world[0]) < 1e-12 and abs(co.p_world[1] - ci.p_world[1]) < 1e-12

    def test_the_strip_grows_only_while_the_blade_presses_the_skin(self, task_tmp, binaries):
        r = self.run(task_tmp, self.SEEDS[0])
        truths = r.truths()
        cuc = [r.object(t, "cucumber") for t in truths]
        longest = [c.peel_longest for c in cuc]
        assert longest[0] == 0.0 and longest[-1] > 0.5 * cuc[0].size[1]
        assert all(b >= a for a, b in zip(longest, longest[1:])), "the longest strip never shrinks"
        for prev, t, a, b in zip(truths, truths[1:], longest, longest[1:]):
            if b > a:
                assert t.task_contact or prev.task_contact, f"peeled at cycle {t.cycle} without contact"
        assert max(c.peel_removed for c in cuc) <= 1.0
