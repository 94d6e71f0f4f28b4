"""The trained weights committed in weights/ (issue 17): every variant of the suite is there with its stats and its
manifest, loads in the C engine and in torch, agrees between the two within 1e-4 on an observation, and says
where it came from (dataset hash, commit, command, seed, final validation metrics, the parity measured at export)."""
import hashlib
import json
import os

import numpy as np
import pytest

from host_policy.model.bundle import TrainedPolicy, side_paths
from host_policy.train.suite import SUITE

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
WEIGHTS = os.path.join(ROOT, "weights")


@pytest.mark.parametrize("name", SUITE)
def test_each_variant_ships_with_its_provenance(name):
    path = os.path.join(WEIGHTS, f"{name}.taow")
    stats, manifest = side_paths(path)
    assert all(os.path.exists(p) for p in (path, stats, manifest)), f"{name}: weights, stats and manifest"
    m = json.load(open(manifest))
    s = json.load(open(stats))
    sha = hashlib.sha256(open(path, "rb").read()).hexdigest()
    assert s["weights_sha256"] == sha and m["weights"]["sha256"] == sha
    assert m["name"] == s["name"] == name and m["control"] == s["control"]
    assert len(m["dataset"]["sha256"]) == 64 and m["dataset"]["train_episodes"] > 0 and m["dataset"]["val_episodes"] > 0
    assert m["commit"] and m["command"] and isinstance(m["seed"], int)
    assert np.isfinite(m["final_validation"]["val_act"]) and m["training"]["steps"] == m["config"]["optim"]["steps"]
    assert m["parity"] and max(m["parity"]["max_abs_err"].values()) <= 1e-4
    if m["stage"] == "adapt":  # initialised from the base run, on the same demonstrations
        base = json.load(open(side_paths(os.path.join(WEIGHTS, "base.taow"))[1]))
        assert m["init_from"]["sha256"] and m["dataset"]["sha256"] == base["dataset"]["sha256"]


@pytest.mark.parametrize("name", ("tao_force", "base"))
def test_the_c_engine_and_torch_agree_on_an_observation(name):
    path = os.path.join(WEIGHTS, f"{name}.taow")
    c, t = TrainedPolicy.load(path, backend="c"), TrainedPolicy.load(path, backend="torch")
    rng = np.random.default_rng(3)
    sp = c.spec
    obs = c.builder.build(state=rng.normal(0, 0.3, sp.state_dim).astype(np.float32),
                          wrench=rng.normal(0, 3, 6).astype(np.float32),
                          wrench_window=rng.normal(0, 3, (sp.window_samples, 6)).astype(np.float32),
                          images={cam: rng.integers(0, 256, (96, 128, 3), dtype=np.uint8) for cam in sp.cameras},
                          instruction="Press the soap pump head down to dispense soap, without pressing too hard.")
    a, b = c.predict_normalised(obs, 7), t.predict_normalised(obs, 7)
    for k in ("actions", "forces"):
        assert np.max(np.abs(np.asarray(a[k]) - np.asarray(b[k]))) <= 1e-4, k
    assert abs(float(a["p_contact"]) - float(b["p_contact"])) <= 1e-4
