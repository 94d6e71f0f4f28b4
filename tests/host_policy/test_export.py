"""The export command writes a file the C engine loads, from a fresh network or from a torch checkpoint."""
import numpy as np
import torch

from host_policy.model import Fusion, PolicyConfig, Runner, TaoForcePolicy
from host_policy.model.c_backend import Engine
from host_policy.model.export import main
from host_policy.model.fixtures import random_obs, randomize_weights


def test_export_of_a_checkpoint_runs_the_same_network_in_c(clib, tmp_path):
    pol = randomize_weights(TaoForcePolicy(PolicyConfig(variant=Fusion.DEPOST)), seed=4).eval()
    ckpt, out = tmp_path / "sd.pt", tmp_path / "p.taow"
    torch.save(pol.state_dict(), ckpt)
    assert main([str(out), "--variant", "DEPOST", "--checkpoint", str(ckpt)]) == 0
    eng = Engine(out.read_bytes(), expect=pol.cfg)
    obs = random_obs(pol.cfg, 1)
    c, t = eng.run(obs, 5), Runner(pol, "torch").predict(obs, 5)
    assert float(np.max(np.abs(c["actions"] - t["actions"]))) <= 1e-4  # same bound as test_equivalence


def test_export_of_a_fresh_network_is_checked_by_the_c_loader(clib, tmp_path, capsys):
    out = tmp_path / "fresh.taow"
    assert main([str(out)]) == 0
    assert "C engine accepted it" in capsys.readouterr().out
