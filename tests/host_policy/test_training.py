"""Training (host_policy.train) on the tiny preset and the tiny synthetic dataset: the base policy learns, the
adaptation keeps the backbone bit for bit and starts as the base, the force target is contact-causal, modality
dropout stays inside force-critical segments at its rate, a resumed run equals an uninterrupted one, DDP ranks
hold the same weights, and every trained variant runs in the C engine as in torch."""
import json
import os
import socket
import subprocess
import sys

import numpy as np
import pytest
import torch

from host_policy.data.dataset import DemoSet
from host_policy.model import Fusion
from host_policy.model.bundle import TrainedPolicy, side_paths
from host_policy.model.policy import contact_causal_target
from host_policy.train import config as C
from host_policy.train.config import DropoutConfig
from host_policy.train.dropout import modality_masks
from host_policy.train.metrics import read_csv
from host_policy.train.suite import SUITE
from host_policy.train.trainer import build_policy, load_base, train

BASE_STEPS = 100  # tiny preset, batch 16, lr 3e-3: measured act loss 2.0 -> 0.8 over 100 steps (see below)
ADAPT_STEPS = 100  # enough for the force-conditioned contact head to beat the majority class (measured 0.64 -> 0.84)
LOSS_FALL = 1.8  # the base's action loss over its last 10 steps is below 1/1.8 of its first 5 steps
QUIET = dict(progress=False, log=lambda *a, **k: None)


def tiny(name, *overrides):
    return C.load(name, "tiny", list(overrides))


@pytest.fixture(scope="module")
def demos(demo_root):
    return DemoSet(demo_root, log=lambda *a: None)


@pytest.fixture(scope="module")
def base_run(demo_root, demos, train_out, clib):
    return train(tiny("base", f"optim.steps={BASE_STEPS}", "run.eval_every=50"), demo_root, train_out,
                 demos=demos, **QUIET)


@pytest.fixture(scope="module")
def ffilm_run(demo_root, demos, train_out, base_run):
    return train(tiny("tao_force", f"optim.steps={ADAPT_STEPS}"), demo_root, train_out, demos=demos, plots=False,
                 **QUIET)


def test_the_base_policys_action_loss_falls_by_the_stated_factor(base_run):
    rows = read_csv(os.path.join(base_run.run_dir, "steps.csv"))
    assert len(rows) == BASE_STEPS
    act = np.array([r["act"] for r in rows])
    first, last = act[:5].mean(), act[-10:].mean()
    assert last < first / LOSS_FALL, f"action loss {first:.3f} -> {last:.3f}"
    # validation falls too, and the records are complete
    ev = read_csv(os.path.join(base_run.run_dir, "eval.csv"))
    assert ev[-1]["step"] == BASE_STEPS and ev[-1]["val_act"] < ev[0]["val_act"]
    assert os.path.getsize(os.path.join(base_run.run_dir, "loss.png")) > 10_000
    assert read_csv(os.path.join(base_run.run_dir, "epochs.csv"))  # an epoch of 300 frames is ~18 steps


def test_adaptation_leaves_the_frozen_backbone_bit_identical(base_run, ffilm_run):
    base = torch.load(os.path.join(base_run.run_dir, "final.pt"), weights_only=False)["model"]
    adapted = torch.load(os.path.join(ffilm_run.run_dir, "final.pt"), weights_only=False)["model"]
    keys = [k for k in base if k.startswith("backbone.")]
    assert keys
    for k in keys:
        assert torch.equal(base[k], adapted[k]), k
    # ...while what adaptation trains did move
    assert not torch.equal(base["dit.head_a.weight"], adapted["dit.head_a.weight"])
    assert float(adapted["fusion.fc2.weight"].abs().max()) > 0  # F-FiLM left its zero initialisation


def test_at_initialisation_the_ffilm_policy_outputs_the_base_policys_chunks(base_run, ffilm_run, demos):
    state, _, _ = load_base("base", os.path.dirname(base_run.run_dir))
    cfg = tiny("tao_force")
    ffilm = build_policy(cfg, state).eval()
    base = build_policy(tiny("base"), None).eval()
    base.load_state_dict(state)
    # Inference flags on both: torch's CPU linear takes another kernel (1 ulp apart) when a weight requires grad,
    # and the two stages freeze different heads.
    for m in (ffilm, base):
        m.requires_grad_(False)
    batch = _val_batch(ffilm_run, demos)
    seeds = list(range(len(batch["state"])))
    a, b = ffilm.predict_chunk(batch, seeds), base.predict_chunk(batch, seeds)
    for k in ("actions", "forces"):
        assert torch.equal(a[k], b[k]), k  # bit for bit: (1 + 0) z + 0 == z
    # not vacuous: the trained F-FiLM policy does differ from the base
    trained = ffilm_run.policy.eval().predict_chunk(batch, seeds)
    assert not torch.equal(trained["actions"], b["actions"])


def _val_batch(run, demos):
    from host_policy.data.dataset import TrainFrames
    from host_policy.data.normalize import Stats
    from host_policy.data.observation import ObservationBuilder, ObservationSpec
    ck = torch.load(os.path.join(run.run_dir, "final.pt"), weights_only=False)
    spec, stats = ObservationSpec.from_dict(ck["spec"]), Stats.from_dict(ck["stats"])
    _, val = demos.split(0.1)
    cache = demos.image_cache(spec, os.path.join(os.path.dirname(run.run_dir), "cache"), build=False)
    frames = TrainFrames(demos, val, ObservationBuilder(spec, stats), cache, ck["config"]["model"]["chunk_k"])
    b = frames.batch(np.arange(0, len(frames), 7))
    return {k: torch.from_numpy(v) for k, v in b.items() if k != "row"}


def test_force_conditioning_lets_the_contact_head_learn_what_vision_alone_cannot(ffilm_run, demo_root, demos,
                                                                            train_out, base_run):
    """Same base, data, steps and contact loss: with F-FiLM (force input) the contact BCE falls well below the
    no-force-input ablation's, which stays at the majority class (measured 0.41 vs 0.65, accuracy 0.84 vs 0.64)."""
    ctl = train(tiny("base_forcectl", f"optim.steps={ADAPT_STEPS}"), demo_root, os.path.join(train_out, "cmp"),
                init=os.path.join(base_run.run_dir, "final.pt"), cache_dir=os.path.join(train_out, "cache"),
                demos=demos, export=False, plots=False, **QUIET)
    f, c = ffilm_run.final, ctl.final
    assert f["val_contact_bce"] < 0.85 * c["val_contact_bce"], (f, c)
    assert f["val_contact_acc"] > c["val_contact_acc"] + 0.1, (f, c)


def test_the_force_target_is_zero_wherever_the_frame_is_out_of_contact():
    forces = torch.randn(6, 4, 6) * 10
    contact = torch.tensor([0.0, 1.0, 0.0, 1.0, 1.0, 0.0])
    t = contact_causal_target(forces, contact)
    assert torch.equal(t[contact == 0], torch.zeros(3, 4, 6))
    assert torch.equal(t[contact == 1], forces[contact == 1])
    forces[0] = float("nan")  # a gated-out frame cannot leak anything, not even a NaN
    assert torch.equal(contact_causal_target(forces, contact)[0], torch.zeros(4, 6))


def test_the_loss_feeds_the_dit_the_contact_causal_target(monkeypatch):
    """The force stream at flow time tau is (1 - tau) noise + tau c_t F*: with tau -> 1 it is the target."""
    from host_policy.model import TaoForcePolicy, tiny_config
    cfg = tiny_config(Fusion.FFILM, act_dim=8, state_dim=15)
    pol = TaoForcePolicy(cfg)
    from host_policy.model.fixtures import random_obs
    obs = [random_obs(cfg, i) for i in range(4)]
    b = {k: torch.stack([torch.as_tensor(o[k]) for o in obs]) for k in obs[0]}
    b["actions"] = torch.randn(4, cfg.chunk_k, 8)
    b["forces"] = torch.randn(4, cfg.chunk_k, 6) + 5.0
    b["contact"] = torch.tensor([1.0, 0.0, 1.0, 0.0])
    seen = {}
    real = pol.dit.velocity

    def spy(x_a, x_f, tau, prep, extra=None):
        seen["x_f"], seen["tau"] = x_f.detach().clone(), tau.detach().clone()
        return real(x_a, x_f, tau, prep, extra)

    monkeypatch.setattr(pol.dit, "velocity", spy)
    monkeypatch.setattr(torch, "rand", lambda *a, **k: torch.ones(4) * (1 - 1e-7))  # tau ~ 1
    pol.loss_terms(b, generator=torch.Generator().manual_seed(0))
    x_f = seen["x_f"]
    assert float(x_f[[1, 3]].abs().max()) < 1e-5  # out of contact: the target is 0
    torch.testing.assert_close(x_f[[0, 2]], b["forces"][[0, 2]], atol=1e-5, rtol=1e-5)


def test_modality_dropout_masks_only_force_critical_frames_at_the_configured_rates():
    n, tokens, dims = 4000, 48, 15
    fc = (torch.arange(n) % 3 == 0).float()  # a third of the frames are force-critical
    cfg = DropoutConfig(apply_prob=0.5, visual_rate=0.3, state_rate=0.6)
    m = modality_masks(fc, tokens, dims, cfg, torch.Generator().manual_seed(1))
    crit = fc > 0.5
    assert torch.all(m["visual"][~crit] == 1) and torch.all(m["state"][~crit] == 1)  # nothing outside
    dropped_v = 1 - m["visual"][crit]
    dropped_s = 1 - m["state"][crit]
    applied = dropped_v.sum(1) + dropped_s.sum(1) > 0
    # share of masked force-critical frames ~ apply_prob; binomial std over 1334 frames is 0.014: 4 sigma
    assert abs(applied.float().mean().item() - 0.5) < 0.055
    # inside the masked frames each token / dimension is dropped at its rate (std ~0.003 and ~0.005: 4 sigma)
    assert abs(dropped_v[applied].mean().item() - 0.3) < 0.015
    assert abs(dropped_s[applied].mean().item() - 0.6) < 0.02
    assert modality_masks(fc, tokens, dims, DropoutConfig(), None) is None  # the base stage masks nothing


def test_modality_dropout_reaches_the_network_inside_force_critical_frames(demos, ffilm_run):
    """The masks are applied: masked frames change the loss, unmasked frames are computed as without dropout."""
    pol = ffilm_run.policy.train()
    b = _val_batch(ffilm_run, demos)
    b["force_critical"] = torch.zeros_like(b["force_critical"])
    b["force_critical"][0] = 1.0
    cfg = DropoutConfig(apply_prob=1.0, visual_rate=0.5, state_rate=0.5)
    keep = modality_masks(b["force_critical"], pol.backbone.n_image_tokens, 15, cfg,
                          torch.Generator().manual_seed(0))
    with torch.no_grad():
        a = pol.loss_terms(b, torch.Generator().manual_seed(5), keep)
        n = pol.loss_terms(b, torch.Generator().manual_seed(5), None)
    assert a["act"][0] != n["act"][0]
    torch.testing.assert_close(a["act"][1:], n["act"][1:], rtol=1e-6, atol=1e-7)


def test_a_resumed_run_continues_the_same_loss_curve_as_an_uninterrupted_one(demo_root, demos, train_out, clib):
    cache = os.path.join(train_out, "cache")
    kw = dict(demos=demos, cache_dir=cache, export=False, plots=False, **QUIET)
    cfg = tiny("base", "optim.steps=24", "run.ckpt_every=4", "run.eval_every=6")
    whole = train(cfg, demo_root, os.path.join(train_out, "whole"), **kw)
    part = train(cfg, demo_root, os.path.join(train_out, "parts"), stop_after=10, **kw)
    assert part.steps_done == 10
    resumed = train(cfg, demo_root, os.path.join(train_out, "parts"), **kw)
    for name in ("steps.csv", "eval.csv"):
        a = read_csv(os.path.join(whole.run_dir, name))
        b = read_csv(os.path.join(resumed.run_dir, name))
        assert len(a) == len(b) > 0
        for ra, rb in zip(a, b):
            for k in ra:
                if k != "samples_per_s":
                    assert ra[k] == rb[k] or (np.isnan(ra[k]) and np.isnan(rb[k])), (name, ra["step"], k)
    for k, v in whole.policy.state_dict().items():
        assert torch.equal(v, resumed.policy.state_dict()[k]), k


def test_two_ddp_ranks_on_cpu_hold_identical_weights(demo_root, train_out, base_run, tmp_path):
    """torchrun, 2 processes, gloo on loopback: after a few adaptation steps both ranks' weights are equal."""
    out = tmp_path / "ddp"
    worker = os.path.join(os.path.dirname(__file__), "ddp_worker.py")
    env = dict(os.environ, OMP_NUM_THREADS="1")
    with socket.socket() as sock:  # a free loopback port for the rendezvous
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    cmd = [sys.executable, "-m", "torch.distributed.run", "--nproc-per-node", "2", "--master-addr", "127.0.0.1",
           "--master-port", str(port), worker, demo_root, str(out), os.path.join(base_run.run_dir, "final.pt"),
           os.path.join(train_out, "cache")]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    w0 = torch.load(out / "rank0.pt", weights_only=True)
    w1 = torch.load(out / "rank1.pt", weights_only=True)
    assert w0.keys() == w1.keys()
    for k in w0:
        assert torch.equal(w0[k], w1[k]), k
    start = torch.load(os.path.join(base_run.run_dir, "final.pt"), weights_only=False)["model"]
    assert not torch.equal(w0["dit.head_a.weight"], start["dit.head_a.weight"])  # they did train
    info = json.loads((out / "rank0.json").read_text())
    assert info["world"] == 2 and info["steps"] == 4


def test_the_exported_bundle_runs_in_c_as_in_torch_on_held_out_frames(ffilm_run, demos):
    path = ffilm_run.bundle
    stats_path, manifest_path = side_paths(path)
    manifest = json.load(open(manifest_path))
    assert manifest["parity"]["max_abs_err"]["actions"] <= 1e-4
    assert manifest["dataset"]["sha256"] and manifest["seed"] == 0 and manifest["control"] == "force"
    assert manifest["final_validation"]["val_frames"] > 0 and manifest["commit"]
    c, t = TrainedPolicy.load(path, "c"), TrainedPolicy.load(path, "torch")
    assert c.name == "tao_force" and c.cfg.variant == Fusion.FFILM
    # held-out frames through the live entry point of the builder (what the policy node calls)
    _, val = demos.split(0.1)
    f = demos.frames
    for ep in val[:3]:
        row = ep.start + ep.length // 2
        images = {cam: _frame_rgb(demos, row, cam) for cam in c.spec.cameras}
        obs = c.builder.build(f["observation.state"][row], f["observation.wrench"][row],
                              f["observation.wrench_window"][row], images, ep.task)
        a, b = c.predict(obs, seed=row), t.predict(obs, seed=row)
        assert a.q_target.shape == (c.cfg.chunk_k, 7) and a.gripper.shape == (c.cfg.chunk_k,)
        assert np.max(np.abs(a.q_target - b.q_target)) <= 1e-4 * float(np.max(c.stats.action_std))
        assert np.max(np.abs(a.wrench_d - b.wrench_d)) <= 1e-4 * float(np.max(c.stats.wrench_scale))
        assert abs(a.p_contact - b.p_contact) <= 1e-4
    # a stats file of another weight file is refused
    with open(stats_path) as fh:
        side = json.load(fh)
    side["weights_sha256"] = "0" * 64
    with pytest.raises(ValueError, match="another weight file"):
        TrainedPolicy(open(path, "rb").read(), side)


def test_loading_a_bundle_for_the_c_engine_imports_no_torch(ffilm_run):
    code = ("import sys; from host_policy.model.bundle import TrainedPolicy; "
            f"p = TrainedPolicy.load({ffilm_run.bundle!r}, 'c'); assert 'torch' not in sys.modules, 'torch loaded'; "
            "print(p.name, p.control)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.split() == ["tao_force", "force"], r.stderr[-2000:]


def _frame_rgb(demos, row, cam):
    item = demos.lerobot[row]
    return np.rint(item[f"observation.images.{cam}"].numpy().transpose(1, 2, 0) * 255).astype(np.uint8)


@pytest.mark.parametrize("name", [n for n in SUITE if n not in ("base", "tao_force")])
def test_every_other_variant_trains_from_the_base_and_exports_with_parity(name, demo_root, demos, train_out,
                                                                        base_run):
    r = train(tiny(name, "optim.steps=4", "run.eval_every=4"), demo_root, train_out, demos=demos, plots=False,
              **QUIET)
    m = json.load(open(side_paths(r.bundle)[1]))
    assert all(v <= 1e-4 for v in m["parity"]["max_abs_err"].values())
    cfg = tiny(name)
    assert m["variant"] == cfg.model.variant.name and m["control"] == cfg.control
    if cfg.loss.lambda_force == 0:  # a head without its loss is not trained: still the base's
        base = torch.load(os.path.join(base_run.run_dir, "final.pt"), weights_only=False)["model"]
        assert torch.equal(r.policy.state_dict()["dit.head_f.weight"], base["dit.head_f.weight"])


def test_every_shipped_config_loads_with_every_preset():
    for name in SUITE:
        for preset in (None, "tiny", "gpu"):
            cfg = C.load(name, preset)
            assert cfg.name == name
    assert C.load("base").optim.total_steps == 2400 and C.load("base", "gpu").optim.total_steps == 24000


@pytest.mark.parametrize("override, message", [
    ("optim.stepz=3", r"unknown \[optim\] keys \['stepz'\]"),
    ("model.variant='FFILM'", "the base stage trains the no-force network"),
    ("optim.lr=-1", "optim.lr = -1 is outside"),
    ("data.hist_stride=4", "exceeds the dataset's 64-sample wrench window"),
    ("model.variant='NOPE'", "is not one of"),
])
def test_a_broken_config_is_refused_naming_the_key(override, message):
    with pytest.raises(ValueError, match=message):
        C.load("base", None, [override])


def test_the_command_line_reports_a_broken_config_and_a_missing_dataset(tmp_path, capsys):
    from host_policy.train.__main__ import main
    assert main(["--config", "base", "--data", str(tmp_path / "none"), "--out", str(tmp_path)]) == 2
    assert "not a LeRobot dataset" in capsys.readouterr().err
    assert main(["--config", "base", "--set", "loss.lambda=1", "--data", ".", "--out", str(tmp_path)]) == 2
    assert "unknown [loss] keys" in capsys.readouterr().err
