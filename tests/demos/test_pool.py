"""taohil.pool without Ray (workers=0; the Ray path runs in test_make_demos.py): results cached on disk, an
interrupted sweep resumed, changed specs re-run, failures retried and recorded, never dropped."""
import json
import os

import pytest

from taohil import pool, seeds


def square(params, workdir):
    """A stand-in episode: leaves a file in its workdir and counts its runs there."""
    path = os.path.join(workdir, "runs")
    n = int(open(path).read()) + 1 if os.path.exists(path) else 1
    open(path, "w").write(str(n))
    if params.get("fail_times", 0) >= n:
        raise RuntimeError(f"attempt {n} fails")
    return {"y": params["x"] ** 2, "runs": n}


def runs(cache, key):
    return int(open(os.path.join(cache, key, "runs")).read())


def specs(n, **extra):
    return [pool.Spec(f"t/{i:03d}", {"x": i, **extra}) for i in range(n)]


def test_results_come_back_in_spec_order_and_are_cached(tmp_path):
    recs = pool.run(specs(4), square, tmp_path, workers=0, progress=None)
    assert [r["result"]["y"] for r in recs] == [0, 1, 4, 9]
    on_disk = json.load(open(tmp_path / "t" / "002" / "result.json"))
    assert on_disk["ok"] and on_disk["result"]["y"] == 4 and on_disk["params"] == {"x": 2}


def test_a_resumed_sweep_runs_only_what_is_missing_and_equals_an_uninterrupted_one(tmp_path):
    pool.run(specs(4)[:2], square, tmp_path / "a", workers=0, progress=None)  # "interrupted" after two
    resumed = pool.run(specs(4), square, tmp_path / "a", workers=0, progress=None)
    whole = pool.run(specs(4), square, tmp_path / "b", workers=0, progress=None)
    assert [r["result"] for r in resumed] == [r["result"] for r in whole]
    assert [runs(tmp_path / "a", s.key) for s in specs(4)] == [1, 1, 1, 1], "nothing ran twice"


def test_a_changed_spec_runs_again_and_resume_false_reruns_everything(tmp_path):
    pool.run(specs(2), square, tmp_path, workers=0, progress=None)
    pool.run(specs(2, version=2), square, tmp_path, workers=0, progress=None)
    assert runs(tmp_path, "t/000") == 2
    pool.run(specs(2, version=2), square, tmp_path, workers=0, progress=None, resume=False)
    assert runs(tmp_path, "t/000") == 3


def test_a_failing_episode_is_retried_then_recorded_with_its_error(tmp_path):
    ok_after_retry = pool.run([pool.Spec("a", {"x": 3, "fail_times": 1})], square, tmp_path, workers=0,
                              progress=None, retries=1)[0]
    assert ok_after_retry["ok"] and ok_after_retry["attempts"] == 2 and ok_after_retry["result"]["y"] == 9
    failed = pool.run([pool.Spec("b", {"x": 3, "fail_times": 5})], square, tmp_path, workers=0, progress=None,
                      retries=1)[0]
    assert not failed["ok"] and failed["attempts"] == 2 and "attempt 2 fails" in failed["error"]
    assert not json.load(open(tmp_path / "b" / "result.json"))["ok"], "the failure is on disk"
    # A failed record is not a cache hit: the next sweep tries it again.
    pool.run([pool.Spec("b", {"x": 3, "fail_times": 5})], square, tmp_path, workers=0, progress=None, retries=0)
    assert runs(tmp_path, "b") == 3


def test_duplicate_keys_are_refused(tmp_path):
    with pytest.raises(ValueError):
        pool.run([pool.Spec("a", {"x": 1}), pool.Spec("a", {"x": 2})], square, tmp_path, workers=0)


def test_demo_and_eval_seed_ranges_are_disjoint():
    assert not set(seeds.DEMO) & set(seeds.EVAL)
    assert seeds.seeds(seeds.EVAL, 3) == [100000, 100001, 100002]
    assert seeds.range_of(17) == "demo" and seeds.range_of(100017) == "eval" and seeds.range_of(50000) is None
    with pytest.raises(ValueError):
        seeds.seeds(seeds.DEMO, 2, first=len(seeds.DEMO) - 1)


def test_an_errored_episode_counts_as_a_failed_attempt_in_the_demo_summary():
    from taohil import demos
    ok = {"seed": 1, "frames": 10, "success": True, "failed": False, "contact_fraction": 0.5,
          "force_critical_fraction": 0.1}
    recs = [{"ok": True, "key": "t/id/000001", "result": ok},
            {"ok": True, "key": "t/id/000002", "result": dict(ok, seed=2, success=False, failed=True)},
            {"ok": False, "key": "t/id/000003", "result": None}]
    row = demos.task_summary("t", recs)
    assert (row["episodes"], row["errors"], row["attempted"], row["expert_success"]) == (2, 1, 3, 1)
    assert abs(row["expert_success_rate"] - 1 / 3) < 1e-12
    table = demos.render_summary([row], 1.0, "in-process")
    assert "| 1/3 (33.3 %) |" in table
