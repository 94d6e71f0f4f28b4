"""Pressing Pump Head end to end (issue 15): the expert through the firmware dispenses; pressing too hard and
not far enough fail for those reasons; OOD puts the head 2.5 cm higher; the same seed repeats exactly."""
from task_harness import TaskSuite
from tao_experts.pump import PumpExpert


class TestPump(TaskSuite):
    TASK = "pump"
    EXPERT = PumpExpert

    def check_ood(self, id_run, ood_run):
        # Cycle 0's truth: the head's pose and size. Same seed: the same ID draw, the head 25 mm higher.
        hi, ho = (r.object(r.truths()[0], "pump") for r in (id_run, ood_run))
        assert abs((ho.p_world[2] - hi.p_world[2]) - 0.025) < 1e-9
        assert abs(ho.p_world[0] - hi.p_world[0]) < 1e-12 and abs(ho.p_world[1] - hi.p_world[1]) < 1e-12

    def test_the_press_never_exceeds_the_limit_and_the_travel_passes_the_dispensing_point(self, task_tmp, binaries):
        r = self.run(task_tmp, self.SEEDS[0])
        heads = [r.object(t, "pump") for t in r.truths()]
        travel = max(h.pump_travel for h in heads)
        assert travel >= 0.010, "the dispensing travel (the liquid proxy)"
        assert max(h.pump_force for h in heads) < 25.0  # sampled at 30 Hz; the emulator checks every 1 ms
        assert r.outcome["code"] == "dispensed" and r.outcome["value"] >= 0.010
