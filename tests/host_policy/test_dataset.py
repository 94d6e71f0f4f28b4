"""Reading a §5 LeRobot dataset for training: the failed-episode filter, the split by episode, the image cache (the
frames a LeRobotDataset item holds, through the observation builder: no training/serving skew) and the chunks."""
import json
import os
import shutil

import numpy as np
import pytest

from host_policy.data import schema
from host_policy.data.dataset import DemoSet, TrainFrames, training_stats
from host_policy.data.observation import ObservationBuilder, ObservationSpec

from train_helpers import FAILED_EVERY, TINY_EPISODES_PER_TASK, TINY_FRAMES

SPEC = ObservationSpec(img_h=16, img_w=16, text_len=8, hist_h=12, hist_stride=2)
N_EPISODES = 5 * TINY_EPISODES_PER_TASK


def test_failed_episodes_are_excluded_and_counted(demo_root):
    d = DemoSet(demo_root, log=lambda *a: None)
    failed = [i for i in range(N_EPISODES) if i % FAILED_EVERY == FAILED_EVERY - 1]
    assert d.excluded == {"failed": len(failed)}
    assert sorted(e.index for e in d.episodes) == sorted(set(range(N_EPISODES)) - set(failed))
    assert all(e.length == TINY_FRAMES for e in d.episodes)


def test_the_filter_reads_flags_success_variant_and_missing_records(demo_root, tmp_path):
    root = str(tmp_path / "ds")
    shutil.copytree(demo_root, root)
    path = os.path.join(root, schema.EPISODES_FILE)
    recs = [json.loads(line) for line in open(path)]
    recs[0]["flagged"] = True
    recs[1]["success"] = False
    recs[2]["variant"] = "ood"
    del recs[3]  # no record at all
    with open(path, "w") as f:
        f.writelines(json.dumps(r) + "\n" for r in recs)
    d = DemoSet(root, log=lambda *a: None)
    assert d.excluded == {"failed": 2, "flagged": 1, "unsuccessful": 1, "variant ood": 1,
                          "no record in tao_episodes.jsonl": 1}
    assert {0, 1, 2, 3}.isdisjoint(e.index for e in d.episodes)
    os.remove(path)
    with pytest.warns(UserWarning, match="every episode is used"):
        assert len(DemoSet(root, log=lambda *a: None).episodes) == N_EPISODES


def test_the_split_is_by_episode_per_task_and_deterministic(demo_root):
    d = DemoSet(demo_root, log=lambda *a: None)
    train, val = d.split(0.1, split_seed=0)
    assert {e.index for e in train}.isdisjoint(e.index for e in val)
    assert len(train) + len(val) == len(d.episodes)
    by_task = {}
    for e in val:
        by_task[e.task] = by_task.get(e.task, 0) + 1
    assert sorted(by_task.values()) == [1] * 5  # every task holds one validation episode
    again, other = d.split(0.1, split_seed=0), d.split(0.1, split_seed=1)
    assert [e.index for e in again[1]] == [e.index for e in val]
    assert [e.index for e in other[1]] != [e.index for e in val]  # the seed matters (15 episodes: ~1/18 chance)


def test_cached_images_are_the_lerobot_items_frames_through_the_observation_builder(demo_root, tmp_path):
    d = DemoSet(demo_root, log=lambda *a: None)
    cache = d.image_cache(SPEC, str(tmp_path), progress=False)
    assert cache.shape == (d.n_frames, 3, 16, 16, 3) and cache.dtype == np.uint8
    b = ObservationBuilder(SPEC, training_stats(d, d.episodes))
    for row in (0, 5, d.n_frames - 1):
        item = d.lerobot[row]  # what LeRobot serves: float [3, H, W] in [0, 1]
        for c, key in enumerate(schema.IMAGE_KEYS):
            rgb = np.rint(item[key].numpy().transpose(1, 2, 0) * 255).astype(np.uint8)
            assert np.array_equal(cache[row, c], b.image(rgb)), (row, key)
    # the images carry the generator's structure (not a blank decode): the head camera differs between episodes
    starts = [e.start for e in d.episodes]
    assert np.abs(cache[starts[0], 0].astype(int) - cache[starts[5], 0].astype(int)).max() > 50
    # a second call opens the same file instead of decoding again
    assert np.array_equal(d.image_cache(SPEC, str(tmp_path), build=False)[3], cache[3])


def test_chunks_hold_the_next_k_actions_and_wrenches_padded_at_the_episode_end(demo_root, tmp_path):
    d = DemoSet(demo_root, log=lambda *a: None)
    train, _ = d.split(0.1)
    b = ObservationBuilder(SPEC, training_stats(d, train))
    k = 5
    frames = TrainFrames(d, train, b, d.image_cache(SPEC, str(tmp_path), progress=False), k)
    ep = train[0]
    first, last = 0, ep.length - 2  # sample ids of this episode (the first training episode starts at id 0)
    batch = frames.batch(np.array([first, last]))
    f = d.frames
    s = ep.start
    np.testing.assert_array_equal(batch["actions"][0], b.actions(f[schema.ACTION][s:s + k]))
    np.testing.assert_array_equal(batch["forces"][0], b.wrench(f[schema.WRENCH][s:s + k]))
    end = s + ep.length - 1
    want_rows = [end - 1, end, end, end, end]  # past the end: the last row again
    np.testing.assert_array_equal(batch["actions"][1], b.actions(f[schema.ACTION][want_rows]))
    assert batch["contact"][0] == 0.0 and batch["images"].shape == (2, 3, 3, 16, 16)


def test_statistics_come_from_the_training_split_only(demo_root):
    d = DemoSet(demo_root, log=lambda *a: None)
    train, val = d.split(0.1)
    st = training_stats(d, train)
    rows = np.concatenate([np.arange(e.start, e.start + e.length) for e in train])
    np.testing.assert_allclose(st.state_mean, d.frames[schema.STATE][rows].mean(0), rtol=1e-5, atol=1e-6)
    assert st.n_episodes == len(train) and st.n_frames == len(rows)
    assert not np.allclose(st.state_mean, training_stats(d, val).state_mean)


def test_a_dataset_off_the_schema_is_refused_naming_the_key():
    feats = schema.lerobot_features((24, 32))
    feats["observation.state"] = {"dtype": "float32", "shape": (14,), "names": None}
    del feats["contact"]
    with pytest.raises(ValueError, match=r"observation.state: float32 \(14,\).*contact: missing"):
        schema.check_features(feats)


def test_a_folder_of_datasets_is_read_as_one_with_its_parts_rows_and_instructions_merged(demo_root, tmp_path):
    """make demos writes one dataset per task under out/demos (beside its cache/): training reads the folder."""
    one = DemoSet(demo_root, log=lambda *a: None)
    folder = tmp_path / "demos"
    for part in ("pump", "wipe"):
        shutil.copytree(demo_root, folder / part)
    (folder / "cache" / "pump").mkdir(parents=True)  # the demo pipeline's episode cache: not a dataset
    shutil.copytree(demo_root, folder / "cut.partial")  # a dataset being written: not read
    d = DemoSet(str(folder), log=lambda *a: None)
    assert [n for n, _ in d.parts] == ["pump", "wipe"] and d.lerobot is None
    assert d.n_frames == 2 * one.n_frames and len(d.episodes) == 2 * len(one.episodes)
    assert d.excluded == {k: 2 * v for k, v in one.excluded.items()}
    assert sorted(d.task_strings.values()) == sorted(one.task_strings.values())  # the same instructions: merged
    second = [e for e in d.episodes if e.part == "wipe"]
    assert [(e.index, e.start - one.n_frames, e.task) for e in second] == [(e.index, e.start, e.task) for e in one.episodes]
    for k in (schema.STATE, schema.ACTION, schema.CONTACT):
        np.testing.assert_array_equal(d.frames[k][one.n_frames:], one.frames[k])
    train, val = d.split(0.1, split_seed=0)
    keys = [e.key for e in train + val]
    assert len(set(keys)) == len(keys) == len(d.episodes) and {k.split(":")[0] for k in keys} == {"pump", "wipe"}
    cache = d.image_cache(SPEC, str(tmp_path / "cache"), progress=False)
    np.testing.assert_array_equal(cache[one.n_frames:], one.image_cache(SPEC, str(tmp_path / "cache1"), progress=False))
    assert d.content_hash() != one.content_hash()
