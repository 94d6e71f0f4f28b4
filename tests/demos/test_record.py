"""host_policy.data.record on synthetic inputs: the contact label from truth samples, the force-critical rule, and
the LeRobot writer (video features included) loaded back and byte-identical across interpreters."""
import os
import subprocess
import sys
import types

import numpy as np
import pytest

from host_policy.data import record

FPS = record.FPS


# ------------------------------------------------------------------------------------------- contact label
def test_contact_is_any_truth_sample_of_the_frame_period():
    frames = np.arange(0, 33 * 6, 33)
    truth = np.arange(11, 33 * 6, 11)
    flags = np.zeros(len(truth), bool)
    flags[truth == 44] = True          # only in frame 2's period (33, 66]
    c = record.frame_contact(frames, truth, flags, truth_every=11)
    assert c.tolist() == [0, 0, 1, 0, 0, 0]


def test_a_missing_truth_sample_refuses_the_recording():
    frames = np.arange(0, 33 * 4, 33)
    truth = np.array([k for k in range(11, 33 * 4, 11) if k != 55])
    with pytest.raises(record.RecordingIncomplete, match="55"):
        record.frame_contact(frames, truth, np.zeros(len(truth), bool), truth_every=11)
    with pytest.raises(ValueError):
        record.frame_contact(frames, truth, np.zeros(len(truth), bool), truth_every=10)


def test_contact_from_named_object_or_truth_field():
    obj = lambda name, c: types.SimpleNamespace(name=name, robot_contact=c)  # noqa: E731
    truths = [types.SimpleNamespace(objects=[obj("table", True), obj("pump", c)], task_contact=not c)
              for c in (False, True, True)]
    assert record.contact_from_truth(truths, "object:pump").tolist() == [False, True, True]
    assert record.contact_from_truth(truths, "field:task_contact").tolist() == [True, False, False]
    for bad in ("object:cup", "field:nope", "pump"):
        with pytest.raises(ValueError):
            record.contact_from_truth(truths, bad)


def ev(kind, reason="", cycle=0, status=0, code="", task="pump"):
    """A tao.sim_episode_t event as the emulator sends it (kind, the outcome's status at that event)."""
    from tao import sim_episode_t
    m = sim_episode_t()
    m.cycle, m.kind, m.reason, m.task, m.variant, m.seed, m.status, m.code = cycle, kind, reason, task, "id", 3, status, code
    m.instruction, m.conditions, m.criterion, m.value, m.threshold = "press it", "object.pump.x = 0.01", "travel", 0.01, 0.01
    m.final = kind == 4
    return m


def test_expert_success_is_the_emulator_s_final_task_outcome_without_a_robot_fault():
    start = ev(0, "scene task_pump")
    ok = ev(1, "pump: dispensed", 4000, status=1, code="dispensed")
    success, out = record.outcome([start, ok, ev(4, "outcome reached", 9000, status=1, code="dispensed")], [0, 1, 1])
    assert success and out["code"] == "dispensed" and out["reason"] == "pump: dispensed"
    assert out["conditions"] == ["object.pump.x = 0.01"] and out["contact_fraction"] == pytest.approx(2 / 3)
    assert [e["kind"] for e in out["events"]] == ["START", "SUCCESS", "END"]
    # a later failure decides: END carries the final status
    bad = ev(2, "pump: too hard (26 N)", 5000, status=2, code="too_hard")
    success, out = record.outcome([start, ok, bad, ev(4, "", 9000, status=2, code="too_hard")], [])
    assert not success and out["code"] == "too_hard" and "too hard" in out["reason"]
    assert not record.outcome([start, ev(4, "duration limit", 9000, status=0)], [])[0], "pending at the end: failed"
    # a robot fault fails it even where the task's criterion was met
    fault = ev(3, "robot fault CMD_TIMEOUT", 6000, status=1)
    success, out = record.outcome([start, ok, fault, ev(4, "", 9000, status=1, code="dispensed")], [])
    assert not success and "CMD_TIMEOUT" in out["reason"]
    assert not record.outcome([start, ok], [])[0], "no END: the run did not finish"
    with pytest.raises(record.RecordingIncomplete, match="no task"):
        record.outcome([ev(0, "scene press_pad", task=""), ev(4, "", 9000, task="")], [])


# ------------------------------------------------------------------------------------------- force-critical
def rule_on(force_1khz, contact=None):
    n_cycles = len(force_1khz)
    cycles = np.arange(0, n_cycles, 33)
    contact = np.zeros(len(cycles)) if contact is None else contact
    return cycles, record.ForceCriticalRule()(contact, cycles, force_1khz, valid_from_cycle=233)


def test_a_load_step_is_force_critical_around_it_and_nowhere_else():
    f = np.zeros((6000, 3))
    f[3000:, 2] = 3.9   # a full can (0.4 kg) lifted at cycle 3000
    cycles, flag = rule_on(f)
    hit = cycles[flag]
    assert hit.min() >= 3000 - 0.2 * 1000 - 33 and hit.max() <= 3000 + 0.3 * 1000 + 33, hit
    assert flag[np.searchsorted(cycles, 3000)]
    assert 5 <= flag.sum() <= 20


def test_contact_onsets_are_force_critical_from_100_ms_before_to_300_ms_after():
    n = 200
    contact = np.zeros(n)
    contact[100:150] = 1
    _, flag = rule_on(np.zeros((n * 33, 3)), contact)
    assert np.nonzero(flag)[0].tolist() == list(range(100 - 3, 100 + 9 + 1))


def test_stick_slip_at_10_hz_and_the_start_up_bias_are_not_load_changes():
    t = np.arange(8000) * 1e-3
    f = np.zeros((8000, 3))
    f[:, 2] = 10.0
    f[:, 0] = 4.0 * np.sign(np.sin(2 * np.pi * 10.0 * t))  # the lateral limit cycle of a tool at mu F_n
    f[:200] = [0.0, 0.0, 2.5]                               # before the F/T bias capture ends
    _, flag = rule_on(f)
    assert not flag.any()


# ------------------------------------------------------------------------------------------- the writer
def synthetic_episode(seed, n=40, cams=("head", "wrist_right")):
    rng = np.random.default_rng(seed)
    cycles = np.arange(n) * 33
    frames = {
        "observation.state": rng.standard_normal((n, 15)).astype(np.float32),
        "observation.wrench": rng.standard_normal((n, 6)).astype(np.float32),
        "observation.wrench_window": rng.standard_normal((n, 64, 6)).astype(np.float32),
        "action": rng.standard_normal((n, 8)).astype(np.float32),
        "action.wrench_desired": rng.standard_normal((n, 6)).astype(np.float32),
        "contact": (np.arange(n) > n // 2).astype(np.float32)[:, None],
        "force_critical": np.zeros((n, 1), np.float32),
        "observation.cycle": cycles[:, None],
    }
    yy, xx = np.mgrid[0:48, 0:64]
    for k, cam in enumerate(cams):
        # A moving bright square on a gradient: what an encoder must keep apart frame to frame.
        img = np.zeros((n, 48, 64, 3), np.uint8)
        img[..., 0] = (xx * 4)[None]
        img[..., 1] = (yy * 5)[None]
        for i in range(n):
            img[i, 10:22, (i + 7 * k) % 50:(i + 7 * k) % 50 + 12, 2] = 250
        frames[f"observation.images.{cam}"] = img
    w = np.zeros(n * 33, dtype=[("cycle", np.int64), ("wrench", np.float32, (6,))])
    w["cycle"] = np.arange(n * 33)
    meta = {"task": "synthetic", "variant": "id", "seed": seed, "instruction": "do the synthetic thing",
            "success": seed != 1, "failed": seed == 1, "frames": n}
    return record.Episode(frames, w, meta)


WRITE = """
import sys
from host_policy.data import record
eps = [record.Episode.load(p) for p in sys.argv[2:]]
record.write_dataset(sys.argv[1], "tao-force/synthetic", eps)
"""


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """The same two episodes written here and in another interpreter with another string-hash seed (lerobot
    orders its stats by a set of strings: that must not reach the bytes)."""
    d = tmp_path_factory.mktemp("synthetic")
    paths = []
    for s in (0, 1):
        p = str(d / f"ep{s}.npz")
        synthetic_episode(s).save(p)
        paths.append(p)
    here, there = str(d / "here"), str(d / "there")
    record.write_dataset(here, "tao-force/synthetic", [record.Episode.load(p) for p in paths])
    subprocess.run([sys.executable, "-c", WRITE, there, *paths], check=True, capture_output=True,
                   env=dict(os.environ, PYTHONHASHSEED="0"))
    return here, there


def test_the_written_dataset_loads_with_video_features_and_the_schema(written):
    ds = record.load(written[0])
    assert ds.num_episodes == 2 and len(ds) == 80 and ds.fps == FPS
    assert set(ds.meta.video_keys) == {"observation.images.head", "observation.images.wrist_right"}
    item = ds[45]
    assert tuple(item["observation.images.head"].shape) == (3, 48, 64)   # lerobot returns CHW float in [0, 1]
    assert tuple(item["observation.wrench_window"].shape) == (64, 6)
    assert tuple(item["observation.state"].shape) == (15,) and tuple(item["action"].shape) == (8,)
    src = synthetic_episode(1)
    np.testing.assert_array_equal(item["observation.state"].numpy(), src.frames["observation.state"][5])
    # AV1 is lossy: the decoded image is close to what was written (mean abs error a few levels of 255).
    img = (item["observation.images.head"].permute(1, 2, 0).numpy() * 255.0)
    err = np.abs(img - src.frames["observation.images.head"][5].astype(float)).mean()
    assert err < 8.0, err
    assert item["task"] == "do the synthetic thing"


def test_failed_episodes_are_kept_flagged_and_filtered(written):
    eps = record.read_episodes(written[0])
    assert [e["seed"] for e in eps] == [0, 1] and [e["failed"] for e in eps] == [False, True]
    assert record.training_episodes(written[0]) == [0]
    assert record.load(written[0]).num_episodes == 2


def test_two_writes_in_two_interpreters_are_byte_identical_videos_included(written):
    a, b = record.file_digests(written[0]), record.file_digests(written[1])
    assert any(k.endswith(".mp4") for k in a)
    assert a == b, {k for k in a if a[k] != b.get(k)}


def test_an_episode_with_other_features_is_refused(tmp_path):
    eps = [synthetic_episode(0), synthetic_episode(1, cams=("head",))]
    with pytest.raises(ValueError, match="features"):
        record.write_dataset(str(tmp_path / "ds"), "tao-force/x", eps)


def test_the_image_statistics_by_byte_value_are_lerobots_own():
    """write_dataset gives lerobot's RunningQuantileStats (fed every camera frame by its encoder threads) an update
    computed from byte-value counts. It must give the same numbers: a stream of uint8 frames whose range grows
    (lerobot re-bins its histograms then) through both updates -> equal statistics and histograms, bit for bit.
    A float batch goes to lerobot's own update."""
    from lerobot.datasets.compute_stats import RunningQuantileStats
    record._patch_running_stats()
    rng = np.random.default_rng(3)
    frames = [np.clip(rng.normal(120 + 30 * np.sin(k / 7), 25 + k, (48 * 48, 3)), 0, 255).astype(np.uint8)
              for k in range(40)]
    frames[25][7] = [0, 255, 3]  # a late range change
    ours, theirs = RunningQuantileStats(), RunningQuantileStats()
    for f in frames:
        record._running_stats_update_by_value(ours, f)
        record._RUNNING_STATS_UPDATE(theirs, f)
    a, b = ours.get_statistics(), theirs.get_statistics()
    assert a.keys() == b.keys()
    for k in a:
        assert a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k]), k
    assert all(np.array_equal(x, y) for x, y in zip(ours._histograms, theirs._histograms))
    assert all(np.array_equal(x, y) for x, y in zip(ours._bin_edges, theirs._bin_edges))
    f32 = RunningQuantileStats()
    record._running_stats_update_by_value(f32, frames[0].astype(np.float32) / 255)
    assert f32._mean.dtype == np.float32  # lerobot's path: np.mean of float32 stays float32
