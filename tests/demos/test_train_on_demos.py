"""The demonstrations feed the training (issues 16 -> 17) unchanged: the folder `make demos` wrote (one LeRobot
dataset per task beside its episode cache) is the training's data root; the tiny base and TAO-Force runs train a
few steps on it, export, and the C engine loads the bundle and answers a recorded frame through the observation
builder (the path the policy node takes). The generation is test_make_demos.py's (`gen` fixture, in-process)."""
import os

import numpy as np

from host_policy.data import record, schema
from host_policy.data.dataset import DemoSet
from host_policy.model.bundle import TrainedPolicy
from host_policy.train.suite import run_suite

from demos_helpers import TASKS


def test_the_recorded_demos_train_export_and_load_in_the_c_engine(gen, tmp_path):
    data = gen["inline"]["out"]
    d = DemoSet(data, log=lambda *a: None)
    assert [n for n, _ in d.parts] == sorted(TASKS)   # parts in name order
    n_frames = sum(e["frames"] for t in TASKS for e in record.read_episodes(os.path.join(data, t)))
    assert d.n_frames == n_frames and len(d.episodes) == 2 * len(TASKS) and not d.excluded
    instr = {demos_row["task"]: record.read_episodes(demos_row["dataset"])[0]["instruction"]
             for demos_row in gen["inline"]["tasks"]}
    assert sorted(d.task_strings.values()) == sorted(instr.values())

    out = str(tmp_path / "train")
    s = run_suite(data, out, preset="tiny", overrides=["optim.steps=6", "run.eval_every=3", "run.ckpt_every=3"],
                  only=["base", "tao_force"], progress=False, log=lambda *a: None)
    for name in ("base", "tao_force"):
        r = s["runs"][name]
        assert r["steps"] == 6 and r["bundle"] and np.isfinite(r["final"]["val_act"]), (name, r)
    bundle = os.path.join(out, "weights", "tao_force.taow")
    pol = TrainedPolicy.load(bundle, backend="c")
    assert pol.manifest["dataset"]["parts"] == sorted(TASKS)
    assert pol.manifest["parity"] is not None and max(pol.manifest["parity"]["max_abs_err"].values()) <= 1e-4

    # One recorded frame (the last episode's contact onset) as the policy node would see it live.
    ds = record.load(os.path.join(data, TASKS[-1]))
    row = int(np.flatnonzero(np.asarray(ds.hf_dataset.with_format("numpy")["contact"]).reshape(-1) > 0.5)[0])
    item = ds[row]
    images = {c: np.rint(item[f"observation.images.{c}"].numpy().transpose(1, 2, 0) * 255).astype(np.uint8)
              for c in schema.CAMERAS}
    obs = pol.builder.build(item[schema.STATE].numpy(), item[schema.WRENCH].numpy(), item[schema.WINDOW].numpy(),
                            images, item["task"])
    chunk = pol.predict(obs, seed=0)
    k = pol.cfg.chunk_k
    assert chunk.q_target.shape == (k, 7) and chunk.wrench_d.shape == (k, 6) and chunk.gripper.shape == (k,)
    assert np.all(np.isfinite(chunk.q_target)) and 0.0 <= chunk.p_contact <= 1.0
    # denormalised into the demonstrations' range: the joint targets lie within the recorded actions' span + 1 rad
    acts = np.asarray(ds.hf_dataset.with_format("numpy")["action"])[:, :7]
    assert np.all(chunk.q_target > acts.min(0) - 1.0) and np.all(chunk.q_target < acts.max(0) + 1.0)
