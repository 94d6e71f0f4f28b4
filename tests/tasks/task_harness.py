"""The tasks' end-to-end test harness (issue 15), shared by every task's tests: episodes through the whole HIL
stack (tools/hil_run.py: emulator, firmware, the task's expert over CAN FD and LCM), cached per session so that
one episode serves several assertions, and a base class of the checks every task must pass:

    class TestPump(TaskSuite):
        TASK = "pump"
        EXPERT = PumpExpert          # its MISTAKES: the deliberately wrong motions and the failure each must give
        def check_ood(self, id_run, ood_run): ...   # the OOD variant changes what it says

Checks (each can fail): the expert succeeds on the ID seeds; each mistake fails with its failure code; the OOD
variant's conditions are the ID ones plus its perturbation (and check_ood's physical check); the same seed
gives the same outcome and a bit-identical firmware record; the firmware's processed reference follows the
expert's chunk stream where that stream is within the joint limits (issue 13). A module of its own (not conftest.py): several
test folders have one.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

import lcm
import numpy as np
import pytest
import tomllib
from scipy.interpolate import CubicSpline

from taohil import env, hil_log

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

    def reference_vs_chunks(self) -> tuple[float, np.ndarray, np.ndarray]:
        """The firmware's processed reference q_pos (1 kHz telemetry) against the chunk stream it executed: at each
        cycle from the first chunk's consumption on, the chunk in execution (the newest consumed) as a cubic spline
        through its frames at their times (frame k of a chunk observed at cycle c belongs to c + k * frame period).
        Returns the largest |q_pos - spline| [rad] and the stream's own peak |velocity| and |acceleration| per joint
        [rad/s, rad/s^2] (the splines', sampled at 1 ms)."""
        log = hil_log.read(os.path.join(self.out, "firmware.lcmlog"))
        tel = log.telemetry["RIGHT"]
        recs = sorted(log.chunks, key=lambda r: r.cycle)
        err, v_pk, a_pk = 0.0, np.zeros(7), np.zeros(7)
        for i, r in enumerate(recs):
            ch = r.chunk
            t_ms = ch.obs_cycle + np.arange(ch.num_frames) * ch.frame_period_us / 1000.0   # lockstep: 1 ms cycles
            spline = CubicSpline(t_ms / 1000.0, np.array(ch.q_target), axis=0)
            ts = np.arange(t_ms[0], t_ms[-1] + 1e-9, 1.0) / 1000.0
            v_pk = np.maximum(v_pk, np.abs(spline(ts, 1)).max(axis=0))
            a_pk = np.maximum(a_pk, np.abs(spline(ts, 2)).max(axis=0))
            until = recs[i + 1].cycle if i + 1 < len(recs) else tel.cycle[-1] + 1
            m = (tel.cycle >= r.cycle) & (tel.cycle < until) & (tel.cycle <= t_ms[-1])
            if m.any():
                err = max(err, float(np.abs(tel.q_pos[m] - spline(tel.cycle[m] / 1000.0)).max()))
        return err, v_pk, a_pk

    def first_contact_cycle(self) -> int:
        """The first cycle whose truth has the task's contact c_t."""
        return next(t.cycle for t in self.truths() if t.task_contact)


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
    STREAM_BEYOND_LIMITS = False   # the expert's chunks ask more than the joint limits (the reference test says so)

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

    def test_the_reference_follows_the_expert_s_chunks(self, task_tmp, binaries):
        """Issue 13: refproc must not distort a legal chunk stream. For each seed whose chunk stream stays within
        the config's joint limits (qd_max, qdd_max, with a 5 % margin for the spline's own overshoot), the processed
        reference is within 3 mrad of it at every cycle, transitions included: what the degree-5 least-squares fit
        of a 16-frame chunk and the 267 Hz Hermite resampling leave against a cubic spline through the frames (as in
        test_refproc.cpp's fast sines; measured 0.3-1.4 mrad on the experts' streams). Streams beyond the limits are
        shaped by refproc and the limiter, as they must be; a task whose expert never stays within them says so."""
        safety = tomllib.load(open(os.path.join(ROOT, "config", "default.toml"), "rb"))["common"]["safety"]
        qd_max, qdd_max = np.array(safety["qd_max"]), np.array(safety["qdd_max"])
        within = []
        for seed in self.SEEDS:
            err, v_pk, a_pk = self.run(task_tmp, seed).reference_vs_chunks()
            legal = bool(np.all(v_pk <= 0.95 * qd_max) and np.all(a_pk <= 0.95 * qdd_max))
            within.append(legal)
            if legal:
                assert err <= 3e-3, f"seed {seed}: reference {err * 1e3:.2f} mrad off a legal chunk stream"
        assert any(within) or self.STREAM_BEYOND_LIMITS, f"no seed's stream within the limits: {within}"

    def test_the_ood_variant_is_the_id_draw_plus_its_perturbation(self, task_tmp, binaries):
        i = self.run(task_tmp, self.OOD_SEED)
        o = self.run(task_tmp, self.OOD_SEED, "ood")
        ood_only = [c for c in o.outcome["conditions"] if c.endswith(" (ood)")]
        assert ood_only, o.outcome["conditions"]
        assert o.outcome["conditions"] == i.outcome["conditions"] + ood_only
        self.check_ood(i, o)

    def check_ood(self, id_run: Run, ood_run: Run) -> None:  # pragma: no cover - per task
        raise NotImplementedError
