"""C engine vs torch on the same random weights and inputs, for every fusion of Table I."""
import numpy as np
import pytest
import torch

from host_policy.model import Fusion, PolicyConfig, Runner, TaoForcePolicy, tiny_config
from host_policy.model import c_backend as cengine, noise
from host_policy.model.fixtures import randomize_weights, random_obs

# float32 agreement: both sides round every op once, but sum in different orders (torch's GEMMs block the
# reductions, the engine sums in index order, possibly with FMA); relative error per op is ~1e-7 and a chunk is
# ~40 ops deep with O(1) activations, so differences stay near 1e-6. 1e-4 is the bound.
TOL = 1e-4


@pytest.mark.parametrize("variant", list(Fusion), ids=lambda v: v.name)
def test_c_engine_matches_torch_for_random_weights_and_inputs(clib, variant):
    pol = randomize_weights(TaoForcePolicy(tiny_config(variant)), seed=100 + int(variant)).eval()
    torch_runner, c_runner = Runner(pol, "torch"), Runner(pol, "c")
    worst = 0.0
    for i in range(3):
        obs = random_obs(pol.cfg, seed=i)
        t, c = torch_runner.predict(obs, seed=1000 + i), c_runner.predict(obs, seed=1000 + i)
        for key in ("actions", "forces"):
            err = float(np.max(np.abs(t[key] - c[key])))
            worst = max(worst, err)
            assert err <= TOL, f"{variant.name} {key} max abs error {err:.3g}"
            # not trivially equal: the chunk moved away from the noise and depends on the input
            assert float(np.max(np.abs(t[key]))) > 0.1
        assert abs(t["p_contact"] - c["p_contact"]) <= TOL
        assert 0.0 < c["p_contact"] < 1.0
    print(f"{variant.name}: worst |C - torch| = {worst:.2e}")


@pytest.mark.parametrize("variant", list(Fusion), ids=lambda v: v.name)
def test_outputs_depend_on_force_exactly_when_the_variant_reads_force(clib, variant):
    pol = randomize_weights(TaoForcePolicy(tiny_config(variant)), seed=7).eval()
    eng = Runner(pol, "c")
    obs = random_obs(pol.cfg, seed=3)
    pushed = dict(obs, wrench=obs["wrench"] + 5.0, wrench_hist=obs["wrench_hist"] + 5.0)
    a, b = eng.predict(obs, 9), eng.predict(pushed, 9)
    moved = float(np.max(np.abs(a["actions"] - b["actions"])))
    if variant == Fusion.NOFORCE:
        assert moved == 0.0
    else:
        assert moved > 1e-3


def test_noise_is_the_same_stream_in_python_and_c(clib):
    for seed in (0, 1, 2**63 + 12345, 2**64 - 1):
        py, c = noise.standard_normal(seed, 1001), cengine.noise(seed, 1001)
        # Box-Muller runs in float64 on both sides and is rounded once; libm and numpy may differ by 1 ulp in
        # float64, which survives the rounding to float32 at most as 1 float32 ulp (~1e-7 relative).
        np.testing.assert_allclose(c, py, rtol=0, atol=1e-6)
        assert np.mean(c == py) > 0.99


def test_crc32_is_zlibs(clib):
    import zlib
    for data in (b"", b"123456789", bytes(range(256)) * 7):
        assert cengine.crc32(data) == zlib.crc32(data)


@pytest.mark.parametrize("backend", ["torch", "c"])
def test_the_same_seed_gives_the_same_chunk_twice(clib, backend):
    pol = randomize_weights(TaoForcePolicy(tiny_config(Fusion.FFILM)), seed=5).eval()
    r = Runner(pol, backend)
    obs = random_obs(pol.cfg, seed=4)
    a, b, c = r.predict(obs, 77), r.predict(obs, 77), r.predict(obs, 78)
    assert np.array_equal(a["actions"], b["actions"]) and np.array_equal(a["forces"], b["forces"])
    assert a["p_contact"] == b["p_contact"]
    assert not np.array_equal(a["actions"], c["actions"])


def test_c_engine_matches_torch_at_the_default_sizes(clib):
    pol = randomize_weights(TaoForcePolicy(PolicyConfig()), seed=1).eval()
    obs = random_obs(pol.cfg, seed=2)
    t, c = Runner(pol, "torch").predict(obs, 3), Runner(pol, "c").predict(obs, 3)
    for key in ("actions", "forces"):
        assert float(np.max(np.abs(t[key] - c[key]))) <= TOL
    assert abs(t["p_contact"] - c["p_contact"]) <= TOL


def test_the_default_policy_sees_the_g1s_three_cameras_and_refuses_two(clib):
    """Head and two wrist cameras: the third camera's image changes the chunk in both backends, and an
    observation with only two images is refused, not silently read short."""
    pol = randomize_weights(TaoForcePolicy(PolicyConfig()), seed=3).eval()
    assert pol.cfg.n_cams == 3
    obs = random_obs(pol.cfg, seed=5)
    other = dict(obs, images=obs["images"].copy())
    other["images"][2] = 1.0 - other["images"][2]  # only the last camera's image differs
    for backend in ("torch", "c"):
        r = Runner(pol, backend)
        a, b = r.predict(obs, 1), r.predict(other, 1)
        assert float(np.max(np.abs(a["actions"] - b["actions"]))) > 1e-3, backend
    two = dict(obs, images=obs["images"][:2])
    with pytest.raises(cengine.EngineError) as e:
        Runner(pol, "c").predict(two, 1)
    assert e.value.status == 1  # TAO_INFER_E_ARG: wrong buffer length
    with pytest.raises(RuntimeError):
        Runner(pol, "torch").predict(two, 1)


def test_the_c_engine_rejects_a_bad_observation_with_the_safe_state(clib):
    pol = randomize_weights(TaoForcePolicy(tiny_config(Fusion.FFILM)), seed=5).eval()
    r = Runner(pol, "c")
    obs = random_obs(pol.cfg, seed=4)
    obs["wrench"][0] = np.nan
    with pytest.raises(cengine.EngineError, match="non-finite") as e:
        r.predict(obs, 1)
    assert e.value.status == 8
