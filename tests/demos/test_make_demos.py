"""make demos end to end on the five tasks with their scripted experts (tao_experts), recorded with the three
cameras through emulator, CAN bus, firmware and LCM into one LeRobot dataset per task;
the pump twice (Ray with two parallel episodes, each in its own network namespace, and in-process one after the
other), plus one deliberately wrong expert (the pump pressed too hard).

The run logs of the in-process generation are kept: the tests check the dataset against them."""
import os

import lcm
import numpy as np
import pytest

from host_policy.data import record, schema
from taohil import demos, hil_log, seeds

from demos_helpers import FORCE_TASKS, GRIPPER_TASKS, SEEDS, TASK, TASKS


def root(gen, which="inline", task=TASK):
    return os.path.join(gen[which]["out"], task)


def run_dir(gen, seed, task=TASK):
    return os.path.join(gen["inline"]["out"], "cache", task, "id", f"{seed:06d}", "run")


@pytest.fixture(scope="module", params=TASKS)
def task(request):
    return request.param


@pytest.fixture(scope="module")
def ds(gen, task):
    return record.load(root(gen, task=task))


def episode_frames(ds, e):
    """The frames of episode e as numpy arrays, keyed like the dataset (through lerobot's hf_dataset)."""
    a, b = ds.meta.episodes[e]["dataset_from_index"], ds.meta.episodes[e]["dataset_to_index"]
    rows = ds.hf_dataset.with_format("numpy")[a:b]
    return {k: np.asarray(v) for k, v in rows.items()}


def raw_log(gen, seed, task=TASK):
    log = hil_log.read(os.path.join(run_dir(gen, seed, task), "firmware.lcmlog"))
    end = [ev for ev in lcm.EventLog(os.path.join(run_dir(gen, seed, task), "all.lcmlog"), "r")
           if ev.channel == "TAO_SIM_EPISODE"]
    from tao import sim_episode_t
    end_cycle = next(m.cycle for m in map(sim_episode_t.decode, (e.data for e in end)) if m.kind == 4)
    return log, end_cycle


def raw_truth(gen, seed, task):
    """cycle -> the emulator's task contact flag (TAO_SIM_TRUTH), and cycle -> head camera image (H, W, 3)."""
    from tao import image_t, sim_truth_t
    truth, head = {}, {}
    for ev in lcm.EventLog(os.path.join(run_dir(gen, seed, task), "all.lcmlog"), "r"):
        if ev.channel == "TAO_SIM_TRUTH":
            m = sim_truth_t.decode(ev.data)
            truth[m.cycle] = bool(m.task_contact)
        elif ev.channel == "TAO_CAMERA_HEAD":
            m = image_t.decode(ev.data)
            head[m.cycle] = np.frombuffer(bytes(m.data), np.uint8).reshape(m.height, m.width, 3)
    return truth, head


# ----------------------------------------------------------------------------------------------- the tests
def test_two_generations_with_the_same_seeds_are_byte_identical_ray_or_not(gen):
    a, b = record.file_digests(root(gen, "ray")), record.file_digests(root(gen, "inline"))
    assert a == b, sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))


def test_the_dataset_loads_back_with_lerobot_in_the_contract_schema(gen, ds, task):
    assert ds.num_episodes == 2 and ds.fps == 30
    eps = record.read_episodes(root(gen, task=task))
    assert len(ds) == sum(e["frames"] for e in eps)
    shapes = {k: tuple(v["shape"]) for k, v in ds.meta.features.items()}
    want = {"observation.state": (15,), "observation.wrench": (6,), "observation.wrench_window": (64, 6),
            "action": (8,), "action.wrench_desired": (6,), "contact": (1,), "force_critical": (1,),
            "observation.cycle": (1,)}
    assert {k: shapes[k] for k in want} == want
    assert ds.meta.features["observation.cycle"]["dtype"] == "int64"
    schema.check_features(ds.meta.features)  # what the training reads (the three cameras as videos)
    assert sorted(ds.meta.video_keys) == sorted(schema.IMAGE_KEYS)
    item = ds[len(ds) - 1]
    assert tuple(item["observation.wrench_window"].shape) == (64, 6) and item["task"] == eps[1]["instruction"]
    assert tuple(item["observation.images.head"].shape) == (3, 96, 96)
    assert eps[1]["instruction"] == demos.load_config()["tasks"][task]["instruction"] != ""


def test_frames_are_the_30_hz_states_without_gaps_and_their_timestamps(gen, ds, task):
    for e, seed in enumerate(SEEDS):
        f = episode_frames(ds, e)
        n = len(f["frame_index"])
        assert f["frame_index"].tolist() == list(range(n))
        np.testing.assert_allclose(f["timestamp"], np.arange(n) / 30.0, atol=1e-6)
        assert f["observation.cycle"].reshape(-1).tolist() == [33 * i for i in range(n)]
        log, end_cycle = raw_log(gen, seed, task)
        # One frame per state cycle the emulator ran (lockstep re-publishes a state whose chunk is late).
        states = list({s.cycle: s for s in log.states["RIGHT"] if s.cycle <= end_cycle}.values())
        assert n == len(states)
        np.testing.assert_array_equal(f["observation.state"][:, :7], np.array([s.q for s in states], np.float32))
        grip = np.array([s.gripper_opening for s in states], np.float32)
        np.testing.assert_array_equal(f["observation.state"][:, 14], grip)
        # Only the blind box's tool is a gripper: its fingers open around the can (66 mm) and close on it.
        assert (grip.max() > 0.07) if task in GRIPPER_TASKS else not grip.any(), grip.max()


def test_the_wrench_window_is_the_1khz_stream_up_to_the_frame(gen, ds, task):
    f = episode_frames(ds, 1)
    log, _ = raw_log(gen, SEEDS[1], task)
    tel = log.telemetry["RIGHT"]
    by_cycle = dict(zip(tel.cycle.tolist(), tel.wrench_ext.astype(np.float32)))
    for i in (0, 1, 2, 40, len(f["frame_index"]) - 1):
        c = int(f["observation.cycle"].reshape(-1)[i])
        want = np.stack([by_cycle[max(k, 0)] for k in range(c - 63, c + 1)])
        np.testing.assert_array_equal(f["observation.wrench_window"][i], want)
        np.testing.assert_array_equal(f["observation.wrench"][i], by_cycle[c])
    full = np.load(os.path.join(root(gen, task=task), record.WRENCH_DIR, "episode_000001.npy"))
    assert full["cycle"].tolist() == list(range(len(full))) and np.array_equal(full["wrench"][-1], by_cycle[len(full) - 1])


def test_each_action_is_the_chunk_frame_commanded_for_that_frame(gen, ds, task):
    f = episode_frames(ds, 0)
    log, _ = raw_log(gen, SEEDS[0], task)
    cyc = f["observation.cycle"].reshape(-1)
    checked = 0
    last = max(r.chunk.obs_cycle for r in log.chunks)
    for r in log.chunks:
        ch = r.chunk
        for j in range(ch.num_frames if ch.obs_cycle == last else 6):  # the next chunk comes 6 frames later
            i = np.searchsorted(cyc, ch.obs_cycle + 33 * j)
            if i < len(cyc) and cyc[i] == ch.obs_cycle + 33 * j:
                np.testing.assert_array_equal(f["action"][i, :7], np.float32(ch.q_target[j]))
                np.testing.assert_array_equal(f["action"][i, 7], np.float32(ch.gripper[j]))
                np.testing.assert_array_equal(f["action.wrench_desired"][i], np.float32(ch.wrench_d[j]))
                checked += 1
    assert checked == len(cyc)
    assert f["action"][:, 7].any() == (task in GRIPPER_TASKS)


def runs_of(mask):
    """(start, stop) of the runs of True."""
    d = np.diff(np.r_[0, mask.astype(int), 0])
    return list(zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]))


def test_contact_labels_are_the_task_s_truth_and_agree_with_the_recorded_wrench(gen, ds, task):
    """c_t is the emulator's task contact flag of the frame's own cycle (truth on the states' cycles). And it
    agrees with what the robot measured: a sustained stretch (>= 10 frames, 0.33 s) labelled free has no force on
    the tool, |F| < 0.5 N (filtered sensor noise ~0.03 N; the tool's inertial reaction at these accelerations
    < 0.1 N); a labelled stretch has no sustained stretch (3 frames, 100 ms) of |F| < 0.5 N after its first 3
    frames (the tool settles onto the head, the board, the skin within 100 ms) and before its last 6 (the tool is
    lifted off over them: the peeler over ~200 ms), and its median |F| is above 2 N: the pump's spring preload alone
    is 4 N, the wipe presses 6-12 N, the peeler 4-6 N, the knife 5-14 N (a saw's stroke reversal in the kerf can
    dip below 1 N for a frame). The blind box's grasp squeezes inside the gripper (an empty can weighs 0.5 N), so
    only its free stretches are checked here (its weighing test below). The label rises within 3 frames of the
    force first crossing 1 N."""
    for e, seed in enumerate(SEEDS):
        f = episode_frames(ds, e)
        cyc = f["observation.cycle"].reshape(-1)
        c = f["contact"].reshape(-1) > 0.5
        truth, _ = raw_truth(gen, seed, task)
        assert c.tolist() == [k > 0 and truth[int(k)] for k in cyc]
        fn = np.linalg.norm(f["observation.wrench"][:, :3], axis=1)
        valid = cyc >= 233   # after the F/T bias capture
        assert 0.1 < c.mean() < 0.95
        for a, b in runs_of(~c & valid):
            if b - a >= 10:
                assert np.all(fn[a:b - 1] < 0.5), (e, a, b, fn[a:b].max())
        if task not in FORCE_TASKS:
            continue   # a grasp squeezes inside the gripper: its wrench is the can's weight (the weighing test)
        for a, b in runs_of(c):
            if b - a >= 10:
                inner = fn[a + 3:b - 6]
                assert max((y - x for x, y in runs_of(inner < 0.5)), default=0) < 3, (e, a, b, inner.min())
                assert np.median(fn[a:b]) > 2.0, (e, a, b, np.median(fn[a:b]))
        onset = runs_of(c)[0][0]
        first_force = int(np.nonzero(valid & (fn > 1.0))[0][0])
        assert abs(first_force - onset) <= 3


def test_force_critical_marks_the_contact_onset_and_not_the_whole_episode(gen, ds, task):
    for e in range(2):
        f = episode_frames(ds, e)
        c = f["contact"].reshape(-1) > 0.5
        fc = f["force_critical"].reshape(-1) > 0.5
        onset = runs_of(c)[0][0]
        assert fc[onset - 3:onset + 10].all()
        assert 0.03 < fc.mean() < 0.6
        assert not fc[:6].any(), "the start-up bias capture is no load change"


def test_the_camera_frames_are_the_images_rendered_on_the_frames_cycles(gen, ds, task):
    """The head camera's video frames (AV1, lossy) against the rgb8 images of the same cycles in the run's log:
    closer to their own cycle's image than to one 2 s away, within a mean error of 8 levels of 255; the scene
    moves (the arm), so the images of the episode differ."""
    f = episode_frames(ds, 0)
    cyc = f["observation.cycle"].reshape(-1)
    _, head = raw_truth(gen, SEEDS[0], task)
    a, b = ds.meta.episodes[0]["dataset_from_index"], ds.meta.episodes[0]["dataset_to_index"]
    assert b - a == len(cyc)
    picks = [0, len(cyc) // 3, 2 * len(cyc) // 3, len(cyc) - 1]
    got = {i: np.rint(ds[a + i]["observation.images.head"].numpy().transpose(1, 2, 0) * 255) for i in picks}
    for i in picks:
        own = np.abs(got[i] - head[int(cyc[i])]).mean()
        far = np.abs(got[i] - head[int(cyc[(i + 60) % len(cyc)])]).mean()
        assert own < 8.0 and own < far, (i, own, far)
    assert np.abs(got[picks[0]] - got[picks[2]]).mean() > 1.0


def test_seeds_outcomes_conditions_and_the_summary_are_recorded(gen, task):
    eps = record.read_episodes(root(gen, task=task))
    assert [e["seed"] for e in eps] == list(SEEDS) and all(seeds.range_of(e["seed"]) == "demo" for e in eps)
    assert all(e["success"] and not e["failed"] for e in eps), [e["outcome"]["reason"] for e in eps]
    code = {"pump": "dispensed", "wipe": "wiped", "peel": "peeled", "cut": "cut_through", "blind_box": "sorted"}[task]
    assert all(e["outcome"]["code"] == code and e["expert"] == f"expert-{task}-v1" for e in eps)
    assert all(e["task"] == task and e["variant"] == "id" == e["outcome"]["variant"] for e in eps)
    assert eps[0]["outcome"]["conditions"] != eps[1]["outcome"]["conditions"], "the seed draws the ID conditions"
    assert eps[0]["frames"] != eps[1]["frames"], "the seeded expert varies its timing"
    assert record.training_episodes(root(gen, task=task)) == [0, 1]
    row = next(r for r in gen["inline"]["tasks"] if r["task"] == task)
    assert (row["episodes"], row["expert_success"], row["frames"]) == (2, 2, sum(e["frames"] for e in eps))
    assert os.path.getsize(row["contact_sheet"]) > 10_000
    assert f"| {task} | 2 |" in open(os.path.join(gen["inline"]["out"], "summary.md")).read()


def test_a_failed_expert_episode_is_kept_flagged_and_excluded_from_training(gen):
    r = root(gen, "wrong", "pump_too_hard")
    (e,) = record.read_episodes(r)
    assert e["failed"] and not e["success"] and e["outcome"]["code"] == "too_hard", e["outcome"]
    assert e["expert"] == "expert-pump-v1-mistake-too_hard"
    assert record.load(r).num_episodes == 1 and record.training_episodes(r) == []
    row = gen["wrong"]["tasks"][0]
    assert (row["episodes"], row["expert_success"], row["failed_kept"]) == (1, 0, 1)


def test_a_configured_camera_without_images_refuses_the_recording(gen):
    cfg = demos.record_config(demos.episode_params(TASK, demos.load_config()["tasks"][TASK], "id", SEEDS[0]))
    cfg.cameras = ("head", "belly")
    with pytest.raises(record.RecordingIncomplete, match="camera belly"):
        record.episode_from_logs(run_dir(gen, SEEDS[0]), cfg)


def can_truth(gen, seed):
    """cycle -> the blind box's can in the emulator's truth (TAO_SIM_TRUTH of the run): grasped, height [m], speed
    [m/s], mass [kg], full."""
    from tao import sim_truth_t
    out = {}
    for ev in lcm.EventLog(os.path.join(run_dir(gen, seed, "blind_box"), "all.lcmlog"), "r"):
        if ev.channel == "TAO_SIM_TRUTH":
            m = sim_truth_t.decode(ev.data)
            (can,) = [o for o in m.objects if o.can_full >= 0]
            out[m.cycle] = (bool(can.grasped), can.p_world[2], float(np.linalg.norm(can.v_world)), can.mass,
                            int(can.can_full))
    return out


@pytest.mark.skipif("blind_box" not in TASKS, reason="no blind-box task")
def test_the_blind_box_wrist_force_after_the_lift_is_the_can_s_weight(gen):
    """The one cue that tells a full can from an empty one (they look the same). Over the frames where the emulator
    says the can is held, lifted more than 2 cm above where it stood and moving slower than 5 cm/s, the recorded
    base-frame force (bias re-zeroed before the grasp, the gripper's own weight compensated) is the can's weight,
    F_z = -m g: within 0.2 N (sensor noise 0.1 N per sample averaged over the frames; drift 0.01 N/sqrt(s) over the
    ~10 s since the re-zero, 0.03 N; the inertial force of a 0.4 kg can at the carry's accelerations, < 0.1 N), and
    F_x, F_y within 0.2 N of zero. The two seeds (SEEDS) draw one empty and one full can: their forces differ by the
    weight difference, (m_full - m_empty) g ~ 3.4 N, within the same 0.2 N."""
    ds = record.load(root(gen, task="blind_box"))
    fz, weight = {}, {}
    for e, seed in enumerate(SEEDS):
        f = episode_frames(ds, e)
        cyc = f["observation.cycle"].reshape(-1)
        can = can_truth(gen, seed)
        z0 = can[0][1]
        held = [i for i, k in enumerate(cyc)
                if int(k) in can and can[int(k)][0] and can[int(k)][1] > z0 + 0.02 and can[int(k)][2] < 0.05]
        assert len(held) >= 5, f"seed {seed}: {len(held)} frames with the can lifted and slow"
        mass, full = can[int(cyc[held[0]])][3], can[int(cyc[held[0]])][4]
        w = f["observation.wrench"][held, :3].astype(float).mean(axis=0)
        np.testing.assert_allclose(w, [0.0, 0.0, -mass * 9.81], atol=0.2, err_msg=f"seed {seed}, m {mass} kg")
        fz[full], weight[full] = w[2], mass * 9.81
    assert sorted(fz) == [0, 1], f"seeds {SEEDS} should draw one empty and one full can"
    assert abs((fz[0] - fz[1]) - (weight[1] - weight[0])) < 0.2, (fz, weight)


def test_a_rerun_from_the_cache_writes_nothing_again_until_an_episode_is_recorded_anew(gen):
    out = gen["ray"]["out"]
    ds = root(gen, "ray")
    before = record.file_digests(ds)
    info = os.path.join(ds, "meta", "info.json")
    t0 = os.stat(info).st_mtime_ns
    demos.make_demos([TASK], 2, out, first_seed=SEEDS[0], workers=0, progress=False)
    assert os.stat(info).st_mtime_ns == t0          # every episode from the cache, unchanged: not encoded again
    ep = os.path.join(out, "cache", TASK, "id", f"{SEEDS[0]:06d}", "episode.npz")
    os.utime(ep)                                     # as if re-recorded
    demos.make_demos([TASK], 2, out, first_seed=SEEDS[0], workers=0, progress=False)
    assert os.stat(info).st_mtime_ns != t0          # written again ...
    assert record.file_digests(ds) == before         # ... to the same bytes


def test_tasks_are_recorded_longest_episode_first_and_reported_in_the_given_order():
    """record_order hands the longest episodes out first (their datasets are the biggest; each is encoded beside
    the later tasks' recording), from the scenes' own limits; a config's duration_s overrides the scene's."""
    cfg = demos.load_config()
    limits = {t: demos.episode_limit_s(cfg["tasks"][t]) for t in ("pump", "wipe", "blind_box", "cut")}
    assert all(v > 0 for v in limits.values()), limits
    order = demos.record_order(cfg, ["pump", "wipe", "blind_box", "cut"])
    assert [limits[t] for t in order] == sorted(limits.values(), reverse=True)
    assert order[-1] == "pump"  # the scenes: pump 9 s, the shortest
    cfg["tasks"]["pump"] = dict(cfg["tasks"]["pump"], duration_s=60.0)
    assert demos.record_order(cfg, ["wipe", "pump"]) == ["pump", "wipe"]
