"""The divergence analysis (taohil.divergence, issue 19): an expert run compared with itself measures nothing
apart; the expert's working point is where its tool meets the pump head; a policy's figures agree with its own
trajectory. Real lockstep HIL episodes (the pump, one evaluation seed), the shipped TAO-Force weights."""
import os

import numpy as np
import pytest

from host_policy.runtime.arm_ik import ArmIK
from tao import chunk_t
from taohil import divergence as dv
from taohil.env import ROOT

SEED = 100002  # an evaluation seed (taohil.seeds.EVAL)


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    ik = ArmIK(chunk_t.ARM_RIGHT, dv.task_tool("pump"))
    work = str(tmp_path_factory.mktemp("divergence"))
    row = dv.run_seed(os.path.join(ROOT, "weights", "tao_force.taow"), "c", "pump", "id", SEED, work, ik)
    runs = {who: os.path.join(work, f"pump-id-{SEED}-{who}") for who in ("expert", "policy")}
    return ik, row, {who: dv.load_run(p, ik) for who, p in runs.items()}


def test_an_expert_run_against_itself_is_nowhere_apart(pair):
    ik, row, runs = pair
    m = dv.compare(runs["expert"], runs["expert"], ik)
    assert m["first_chunk_mm"] == 0.0 and m["closest_mm"] == 0.0
    assert m["drift_mm"] == m["drift_expert_mm"] > 0.0  # its own way to the head, from the start pose
    assert m["contact_expert"] == m["contact_policy"] > 0.1


def test_the_experts_working_point_is_on_top_of_the_pump_head(pair):
    """The expert centres the pad on the head from the truth and presses down: at its first task contact the TCP
    is over the head's origin (within 5 mm horizontally) and above it by the head's half height plus at most the
    felt's thickness (pump.toml: the head is 20 mm tall and its origin its centre, so 0 < z < 30 mm)."""
    _, row, _ = pair
    assert row["expert"] == "dispensed" and row["target"] == "pump"
    x, y, z = row["target_offset_mm"]
    assert np.hypot(x, y) < 5.0 and 0.0 < z < 30.0


def test_the_policys_figures_are_those_of_its_trajectory(pair):
    """closest_mm is the norm of the offset it reports, no farther than the policy's TCP ever got from the point,
    and the first chunks compared are those of cycle 0, where both saw the same observation."""
    ik, row, runs = pair
    assert row["first_chunk_cycle"] == 0
    assert row["closest_mm"] == pytest.approx(np.linalg.norm(row["closest_offset_mm"]), abs=0.1)
    e, p = runs["expert"], runs["policy"]
    k = int(np.argmax(e["contact"]))
    j = e["names"].index("pump")
    point = e["tcp"][k] - e["objects"][k, j]
    dist = 1e3 * np.linalg.norm(p["tcp"] - p["objects"][:, j] - point, axis=1)
    assert row["closest_mm"] == pytest.approx(dist.min()) and row["drift_mm"] <= dist.max() + 1e-9
    assert row["first_chunk_mm"] > 0.0  # a network is not the expert; 0 would mean the same chunk twice


@pytest.mark.parametrize("content", [None, b"", b"TAOW" + bytes(60), b"not a weight file at all"])
def test_a_missing_or_broken_weight_file_is_refused_before_any_episode_runs(tmp_path, capsys, content):
    w = tmp_path / "x.taow"
    if content is not None:
        w.write_bytes(content)
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as e:
        dv.main(["--weights", str(w), "--trials", "1", "--out", str(out)])
    assert e.value.code == 2 and "--weights" in capsys.readouterr().err
    assert not out.exists()  # nothing ran
