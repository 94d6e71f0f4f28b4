"""The evaluation harness (issue 19) on tiny models trained on the tests' recorded demonstrations (`gen`):
Table III/IV cells count trials, the N/A rule follows the weight file, two sweeps on the same seeds give the same
table, a resumed sweep equals an uninterrupted one (real HIL trials through the policy node), and the offline
analyses (Tables I, II) feed the model what they claim to."""
import json
import os

import numpy as np
import pytest

from host_policy.model.bundle import TrainedPolicy
from host_policy.train.suite import run_suite
from taohil import eval_offline as off
from taohil import evaluate as ev


@pytest.fixture(scope="module")
def models(gen, tmp_path_factory):
    """base (no force input), tao_force (F-FiLM) and base_forcectl, a few steps of the tiny preset (for the
    offline tables: their inputs are the recorded frames)."""
    out = str(tmp_path_factory.mktemp("eval_train"))
    run_suite(gen["inline"]["out"], out, preset="tiny", overrides=["optim.steps=4", "run.eval_every=2",
                                                                   "run.ckpt_every=2"],
              only=["base", "tao_force", "base_forcectl"], progress=False, log=lambda *a: None)
    return os.path.join(out, "weights")


# ---------------------------------------------------------------------------------------------- unit
def rec(key, ok=True, success=True, code="done"):
    return {"key": key, "ok": ok, "result": {"success": success, "code": code} if ok else None}


def test_cells_count_successes_failures_and_errors_and_apply_the_n_a_rule():
    force = ev.Method("/x/tao.taow", "tao_force", "force", "FFILM", "a" * 64)
    blind = ev.Method("/x/base.taow", "base", "position", "NOFORCE", "b" * 64)
    records = [rec(f"{force.key}/pump/id/100000"), rec(f"{force.key}/pump/id/100001", success=False, code="too_hard"),
               rec(f"{force.key}/pump/id/100002", ok=False), rec(f"{force.key}/pump/ood/100000"),
               rec(f"{blind.key}/pump/id/100000", success=False, code="not_pressed"),
               rec(f"{blind.key}/blind_box/id/100000"),          # a stray record of an N/A cell is not counted
               rec("other-cccccccccccc/pump/id/100000")]          # nor one of a method outside the table
    cs = ev.cells([force, blind], ("pump", "blind_box"), ev.SETTINGS, records)
    c = cs[("tao_force", "pump", "id")]
    assert (c.successes, c.trials, c.errors, c.failures) == (1, 3, 1, {"too_hard": 1, "error": 1})
    assert cs[("tao_force", "pump", "ood")].rate == 100.0
    assert cs[("base", "pump", "id")].rate == 0.0 and cs[("base", "pump", "ood")].trials == 0
    assert cs[("base", "blind_box", "id")].na and ev.fmt_cell(cs[("base", "blind_box", "id")]) == "N/A"
    assert not cs[("tao_force", "blind_box", "id")].na
    # the specs never schedule an N/A cell
    keys = [s.key for s in ev.trial_specs([force, blind], ("pump", "blind_box"), ev.SETTINGS, 2)]
    assert len(keys) == 2 * 2 * 2 + 1 * 2 * 2 and not [k for k in keys if k.startswith(blind.key + "/blind_box")]
    assert all(int(k.split("/")[-1]) >= 100000 for k in keys)  # the evaluation seed range


def test_how_trials_ended_is_told_per_outcome_code_with_its_own_criterion():
    force = ev.Method("f.taow", "tao_force", "force", "FFILM", "a" * 64)
    def ended(seed, code, crit, value, peak, contact):
        r = rec(f"{force.key}/pump/id/{seed}", success=code == "done", code=code)
        r["result"].update(criterion=crit, value=value, force_peak_N=peak, contact_fraction=contact)
        return r
    records = [ended(100000, "too_hard", "head force [N]", 30.0, 40.0, 0.5),
               ended(100001, "too_hard", "head force [N]", 50.0, 60.0, 0.7),
               ended(100002, "too_hard", "head force [N]", 70.0, 65.0, 0.9),
               ended(100003, "not_pressed", "head travel [m]", 0.004, 3.0, 0.1),
               rec(f"{force.key}/pump/id/100004", ok=False)]  # did not run through: no measures
    md = ev.process_md(ev.cells([force], ("pump",), ("id",), records))
    rows = [[x.strip() for x in ln.strip("|").split("|")] for ln in md.splitlines()[2:]]
    assert rows == [["tao_force", "pump", "id", "not_pressed", "1", "head travel [m]", "0.004", "3", "0.1"],
                    ["tao_force", "pump", "id", "too_hard", "3", "head force [N]", "50", "60", "0.7"]]
    assert ev.median([4.0, 1.0, 3.0, 2.0]) == 2.5 and ev.median([]) != ev.median([])


def test_wilson_intervals_match_the_closed_form():
    lo, hi = ev.wilson(15, 30)
    assert abs(lo - 0.3315) < 5e-4 and abs(hi - 0.6685) < 5e-4
    lo, hi = ev.wilson(0, 30)
    assert lo == 0.0 and abs(hi - 0.1135) < 5e-4
    lo, hi = ev.wilson(30, 30)
    assert hi == 1.0 and abs(lo - 0.8865) < 5e-4
    # the interval holds its own rate at every size (4/4 gave hi = 1 - 1e-16 in floating point: a negative
    # error bar, which matplotlib refuses)
    assert all(ev.wilson(k, n)[0] <= k / n <= ev.wilson(k, n)[1] for n in range(1, 61) for k in range(n + 1))


def test_the_average_is_over_the_four_contact_rich_tasks_weighted_equally():
    m = ev.Method("/x/t.taow", "tao_force", "force", "FFILM", "a" * 64)
    records = [rec(f"{m.key}/{t}/id/{100000 + i}", success=(i < k)) for t, k in
               (("peel", 1), ("pump", 2), ("wipe", 0), ("cut", 2), ("blind_box", 0)) for i in range(2)]
    cs = ev.cells([m], ev.TASKS, ev.SETTINGS, records)
    assert ev.average(cs, "tao_force", "id") == pytest.approx((50 + 100 + 0 + 100) / 4)


# ------------------------------------------------------------------------------- real trials (HIL)
def table_of(cache, out, methods, tasks, first=0, trials=1):
    specs = ev.trial_specs(methods, tasks, ev.SETTINGS, trials, first)
    recs = ev.run_trials(specs, cache, workers=2, progress=False)
    os.makedirs(out, exist_ok=True)
    ev.success_table("table3", methods, tasks, recs, out, "test", trials, 0.0)
    with open(os.path.join(out, "table3.csv")) as f:
        table = f.read()
    return table, {r["key"]: (r["result"]["success"], r["result"]["digest"]) for r in recs}, recs


@pytest.fixture(scope="module")
def loop_models(tmp_path_factory):
    """For the HIL trials: untrained tiny bundles centred on the pump's start pose (host_policy.runtime.untrained),
    one with F-FiLM under force control, one without force input under position control. A few steps of training
    leave a network whose chunks lie beyond the joint limits: the firmware rejects every one (rej_range) and its
    lockstep chunk watchdog fires, so such trials are no function of their seed. The harness's counting, N/A rule
    and caching do not depend on what the network learned."""
    from host_policy.runtime.untrained import export_untrained, scene_q0
    from taohil.episode import task_scene
    out = str(tmp_path_factory.mktemp("eval_loop"))
    q0 = scene_q0(task_scene("pump"))
    export_untrained(out, "tiny", 0, "tao_force", q_centre=q0, variant="FFILM", control="force")
    export_untrained(out, "tiny", 1, "base", q_centre=q0, variant="NOFORCE", control="position")
    return out


def test_sweeps_on_the_same_seeds_give_the_same_table_and_a_resumed_one_equals_it(loop_models, tmp_path):
    methods = ev.find_methods([loop_models], ["tao_force", "base"])
    assert [(m.fusion, m.control, m.force_input) for m in methods] == [("FFILM", "force", True),
                                                                        ("NOFORCE", "position", False)]
    tasks = ("pump", "blind_box")
    table_a, digests_a, recs = table_of(str(tmp_path / "a"), str(tmp_path / "ra"), methods, tasks)
    assert len(recs) == 2 * 2 + 1 * 2 and all(r["ok"] for r in recs), [r.get("error") for r in recs]
    for r in recs:  # every trial ran the policy node on its weights, in lockstep throughout, decided by the emulator
        assert r["result"]["chunks"] > 0 and r["result"]["code"] and not r["result"]["watchdog"], r
    # interrupted after the pump's trials of one method, then resumed with the whole sweep
    table_of(str(tmp_path / "b"), str(tmp_path / "rb"), methods[1:], ("pump",))
    table_b, digests_b, recs_b = table_of(str(tmp_path / "b"), str(tmp_path / "rb"), methods, tasks)
    # every trial bit-identical (the firmware record's digest: the gripper's 100 Hz state and command too, on the
    # blind box), and so the table; the second sweep's trials also ran without the chunk watchdog (a wall-clock
    # event: after it, a trial is no function of its seed)
    assert all(not r["result"]["watchdog"] for r in recs_b if r["ok"]), [r["result"]["watchdog"] for r in recs_b]
    assert digests_b == digests_a
    assert table_b == table_a
    md = open(tmp_path / "ra" / "table3.md").read()
    assert "N/A" in md and "paper: TAO-Force" in md and "sha256" in md
    # a cell's count is its trials: one per setting
    rows = [ln.split(",") for ln in table_a.splitlines()[1:]]
    counted = {(r[0], r[1], r[2]): int(r[4]) for r in rows}
    assert counted[("tao_force", "pump", "id")] == 1 and counted[("base", "blind_box", "id")] == 0


# ------------------------------------------------------------------------------------ offline tables
def test_the_counterfactual_swaps_the_force_signature_and_nothing_else(gen, models, tmp_path):
    bundle = TrainedPolicy.load(os.path.join(models, "tao_force.taow"), backend="c")
    fr = off.Frames(os.path.join(gen["inline"]["out"], "blind_box"), bundle, str(tmp_path / "img"))
    trajs = off.trajectories(fr.demos, 2)
    assert [t.full for t in trajs] == [False, True]  # seed 2's can is empty, seed 3's full (demos_helpers)
    d, route = off.divergence(fr.demos, trajs, bundle.cfg.chunk_k)
    e, f = trajs
    r_e, r_f = e.start + e.close + d, f.start + f.close + d
    fed = []
    real_predict = fr.predict
    fr.predict = lambda obs, seed, row: fed.append((obs, row)) or real_predict(obs, seed, row)
    res = off.table1(bundle, fr, 2)
    own_e, own_f = fr.obs(r_e), fr.obs(r_f)
    assert not np.allclose(own_e["wrench"], own_f["wrench"])  # the two cans' signatures differ (the weight)
    # calls: (empty factual, empty swapped, full factual, full swapped)
    (o1, _), (o2, row2), (o3, _), (o4, row4) = fed
    for key in ("images", "text", "state"):
        assert np.array_equal(o2[key], own_e[key]) and np.array_equal(o4[key], own_f[key])
    for key in ("wrench", "wrench_hist"):
        assert np.array_equal(o1[key], own_e[key]) and np.array_equal(o2[key], own_f[key])
        assert np.array_equal(o3[key], own_f[key]) and np.array_equal(o4[key], own_e[key])
    assert (row2, row4) == (r_e, r_f)  # the noise of the swapped chunk is the factual one's
    assert res["empty"]["n"] == res["full"]["n"] == 1
    assert res["anchor_offset_frames"] == d and np.isfinite(res["empty"]["err_counterfactual"])
    md = off.table1_md([res])
    assert "Flip rate" in md and off.plot_table1([res], str(tmp_path / "fig3.png"))


def test_force_prediction_anchors_lie_where_the_f_film_model_predicts_contact_the_same_for_both(gen, models, tmp_path):
    preds = []
    for name in ev.TABLE2_METHODS:
        bundle = TrainedPolicy.load(os.path.join(models, f"{name}.taow"), backend="c")
        fr = off.Frames(os.path.join(gen["inline"]["out"], "peel"), bundle, str(tmp_path / "img"))
        preds.append(off.table2_predict(bundle, fr))
    res = off.table2(preds, seed=0, anchors=5)
    ref = next(r for r in res if r["fusion"] == "FFILM")
    for r in res:
        assert r["anchors_from"] == ref["method"]
        for ep, ep_ref in zip(r["episodes"], ref["episodes"]):
            p = np.array(ep_ref["p_contact"])
            assert ep["anchor_frames"] == ep_ref["anchor_frames"]          # the same frames for every method
            assert ep["anchors"] == min(5, int(np.sum(p >= off.P_CONTACT_ANCHOR)))
            assert np.all(p[ep["anchor_frames"]] >= off.P_CONTACT_ANCHOR)
        # the MSE is over the anchors' first chunk frames against the recorded wrench
        errs = [np.mean((np.array(ep["force_pred"])[ep["anchor_frames"], :3]
                         - np.array(ep["force_gt"])[ep["anchor_frames"], :3]) ** 2, axis=1) for ep in r["episodes"]]
        flat = np.concatenate(errs) if errs else np.array([])
        assert r["anchors"] == len(flat)
        if len(flat):
            assert r["force_mse"] == pytest.approx(float(np.mean(flat)), rel=1e-9)
    assert {r["fusion"] for r in res} == {"NOFORCE", "FFILM"}
    json.dumps(res)  # the results file is plain JSON
    assert "w/ F-FiLM" in off.table2_md(res)


def test_a_chunk_is_judged_by_where_it_heads_not_by_its_offset():
    t = np.arange(16) / 15.0
    route = {False: -0.77 + 0.15 * t, True: -0.79 - 0.15 * t}     # empty rises, full falls
    rising_low = -0.85 + 0.1 * t                                   # below both routes, but rising
    assert off.nearer_route(rising_low, route, False) and not off.nearer_route(rising_low, route, True)
    assert off.nearer_route(-0.70 - 0.1 * t, route, True)          # above both, falling: the full route
