"""The tasks' end-to-end test harness (issue 15), shared by every task's tests: episodes through the whole HIL
stack (tools/hil_run.py: emulator, firmware, the task's expert over CAN FD and LCM), cached per session so that
one episode serves several assertions, and a base class of the checks every task must pass:

    class TestPump(TaskSuite):
        TASK = "pump"
        EXPERT = PumpExpert          # its MISTAKES: the deliberately wrong motions and the failure each must give
        def check_ood(self, id_run, ood_run): ...   # the OOD variant changes what it says

Checks (each can fail): the expert succeeds on the ID seeds; each mistake fails with its failure code; the OOD
variant's conditions are the ID ones plus its perturbation (and check_ood's physical check); the same seed
gives the same outcome and a bit-identical firmware record. A module of its own (not conftest.py): several
test folders have one.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

import lcm
import pytest

from taohil import env

ROOT = str(env.ROOT)
HIL_RUN = os.path.join(ROOT, "tools", "hil_run.py")
_cache: dict[tuple, "Run"] = {}


class Run:
    """One finished episode: exit code, output, summary.json, where its logs are."""

    def __init__(self, out: str, rc: int, text: str):
        self.out, self.rc, self.text = out, rc, text
        path = os.path.join(out, "summary.json")
        self.summary = json.load(open(path)) if os.path.exists(path) else {}
        self.outcome = self.summary.get("outcome")

    def truths(self):
        """The emulator's TAO_SIM_TRUTH messages of the run (every 33 cycles), decoded."""
        from tao import sim_truth_t
        return [sim_truth_t.decode(ev.data) for ev in lcm.EventLog(os.path.join(self.out, "all.lcmlog"), "r")
                if ev.channel == "TAO_SIM_TRUTH"]

    def object(self, truth, name: str):
        return next(o for o in truth.objects if o.name == name)


def episode(tmp_root: str, task: str, seed: int, variant: str = "id", mistake: str | None = None,
            repeat: int = 0, timeout: float = 240.0) -> Run:
    """The episode (task, seed, variant, mistake), run once per session (`repeat` > 0: another run of it)."""
    key = (task, seed, variant, mistake, repeat)
    if key not in _cache:
        out = os.path.join(tmp_root, f"{task}-{variant}-{seed}-{mistake or 'expert'}-{repeat}")
        argv = [sys.executable, HIL_RUN, "--task", task, "--variant", variant, "--seed", str(seed), "--out", out]
        argv += ["--mistake", mistake] if mistake else []
        argv += ["--cameras", "off"]  # outcomes only (the physics does not depend on the cameras): faster CI
        p = subprocess.run(argv, capture_output=True, text=True, timeout=timeout, cwd=ROOT)
        _cache[key] = Run(out, p.returncode, p.stdout + p.stderr)
    return _cache[key]


@pytest.fixture(scope="session")
def task_tmp(tmp_path_factory) -> str:
    return str(tmp_path_factory.mktemp("tasks"))


def parametrize_mistakes(metafunc) -> None:
    """conftest.py hook body: parametrize `mistake` over the suite's expert's MISTAKES."""
    if "mistake" in metafunc.fixturenames and metafunc.cls is not None and getattr(metafunc.cls, "EXPERT", None):
        metafunc.parametrize("mistake", sorted(metafunc.cls.EXPERT.MISTAKES))


class TaskSuite:
    TASK: str = ""
    EXPERT = None
    SEEDS = (1, 2)   # CI: a few seeds; tools/expert_success.py measures the rate over many
    OOD_SEED = 1

    def run(self, task_tmp, seed, variant="id", mistake=None, repeat=0) -> Run:
        r = episode(task_tmp, self.TASK, seed, variant, mistake, repeat)
        assert r.rc == 0, r.text[-3000:]
        assert r.outcome is not None, f"no outcome in {r.out}/summary.json:\n{r.text[-2000:]}"
        assert r.outcome["task"] == self.TASK and r.outcome["variant"] == variant and r.outcome["seed"] == seed
        return r

    def test_the_expert_succeeds_through_the_firmware(self, task_tmp, binaries):
        for seed in self.SEEDS:
            o = self.run(task_tmp, seed).outcome
            assert o["success"], f"seed {seed}: {o['status']} {o['code']}: {o['reason']}"
            assert o["final"] and o["ended"]
            assert o["value"] >= o["threshold"] if o["criterion"] != "head force [N]" else o["value"] < o["threshold"]
            assert 0.05 < o["contact_fraction"] < 0.95, "c_t: in contact for part of the episode, not all or none"
            assert o["instruction"], "the task's instruction text"

    def test_a_deliberately_wrong_motion_fails_for_its_reason(self, task_tmp, binaries, mistake):
        expected, what = self.EXPERT.MISTAKES[mistake]
        o = self.run(task_tmp, self.SEEDS[0], mistake=mistake).outcome
        assert o["status"] == "failure" and o["code"] == expected, f"{mistake} ({what}): {o['code']}: {o['reason']}"
        assert o["final"]

    def test_the_same_seed_gives_the_same_outcome_and_record(self, task_tmp, binaries):
        a = self.run(task_tmp, self.SEEDS[0])
        b = self.run(task_tmp, self.SEEDS[0], repeat=1)
        assert a.outcome == b.outcome
        assert a.summary["digest"] == b.summary["digest"], "the firmware's records differ"
        c = self.run(task_tmp, self.SEEDS[1])
        assert c.outcome["conditions"] != a.outcome["conditions"], "another seed draws other conditions"

    def test_the_ood_variant_is_the_id_draw_plus_its_perturbation(self, task_tmp, binaries):
        i = self.run(task_tmp, self.OOD_SEED)
        o = self.run(task_tmp, self.OOD_SEED, "ood")
        ood_only = [c for c in o.outcome["conditions"] if c.endswith(" (ood)")]
        assert ood_only, o.outcome["conditions"]
        assert o.outcome["conditions"] == i.outcome["conditions"] + ood_only
        self.check_ood(i, o)

    def check_ood(self, id_run: Run, ood_run: Run) -> None:  # pragma: no cover - per task
        raise NotImplementedError
