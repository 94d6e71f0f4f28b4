"""The weight file seen from Python: round trip, and the C loader rejecting truncated, corrupted and mismatched
files with a clear message (the exhaustive mutation runs are the gtest and the libFuzzer target)."""
import struct
import zlib

import numpy as np
import pytest
import torch

from host_policy.model import Fusion, PolicyConfig, TaoForcePolicy, tiny_config
from host_policy.model.c_backend import Engine, EngineError
from host_policy.model.fixtures import randomize_weights
from host_policy.model.weights import from_bytes, load_into, to_bytes

E_FORMAT, E_CHECKSUM, E_VERSION, E_CONFIG, E_TENSOR = 2, 3, 4, 5, 6


@pytest.fixture(scope="module")
def good():
    torch.manual_seed(0)
    pol = randomize_weights(TaoForcePolicy(tiny_config(Fusion.FVLMOE)), seed=1)
    return pol, to_bytes(pol)


def _fix_crc(b: bytearray) -> bytes:
    b[-4:] = struct.pack("<I", zlib.crc32(bytes(b[:-4])))
    return bytes(b)


def test_round_trip_restores_every_tensor(good):
    pol, buf = good
    cfg, tensors = from_bytes(buf)
    assert cfg == pol.cfg
    sd = pol.state_dict()
    assert set(tensors) == set(sd)
    for k, v in sd.items():
        assert np.array_equal(tensors[k], v.numpy()), k
    other = TaoForcePolicy(pol.cfg)
    load_into(other, buf)
    assert all(torch.equal(a, b) for a, b in zip(other.state_dict().values(), sd.values()))
    assert Engine(buf, expect=pol.cfg).cfg["variant"] == int(Fusion.FVLMOE)


@pytest.mark.parametrize("n", [0, 10, 43, 200, 5000, -1])
def test_truncated_files_are_rejected(clib, good, n):
    buf = good[1][:n]
    with pytest.raises(EngineError, match="truncated") as e:
        Engine(buf)
    assert e.value.status == E_FORMAT


def test_a_corrupted_byte_fails_the_checksum(clib, good):
    b = bytearray(good[1])
    b[len(b) // 2] ^= 0x10
    with pytest.raises(EngineError, match="CRC") as e:
        Engine(bytes(b))
    assert e.value.status == E_CHECKSUM


def test_mismatched_files_are_rejected_with_the_reason(clib, good):
    pol, buf = good
    with pytest.raises(EngineError, match="d_model = 16, expected 32") as e:
        Engine(buf, expect=pol.cfg.replace(d_model=32))
    assert e.value.status == E_CONFIG
    b = bytearray(buf)
    b[8:12] = struct.pack("<I", 7)  # version
    with pytest.raises(EngineError, match="version 7") as e:
        Engine(_fix_crc(b))
    assert e.value.status == E_VERSION
    b = bytearray(buf)
    b[40:44] = struct.pack("<I", int(Fusion.FFILM))  # FVLMoE tensors, F-FiLM configuration
    with pytest.raises(EngineError) as e:
        Engine(_fix_crc(b))
    assert e.value.status == E_TENSOR
    b = bytearray(buf)
    b[40 + 4 * 13:44 + 4 * 13] = struct.pack("<I", 4)  # n_heads 2 -> 4: same shapes, different network
    assert Engine(_fix_crc(b)).cfg["n_heads"] == 4  # valid: nothing in the file contradicts it


def test_a_policy_with_another_backbone_cannot_be_exported():
    from host_policy.model.backbone import Backbone

    class Big(Backbone):
        n_tokens, d_model = 4, 16

        def forward(self, images, text):
            return torch.zeros(images.shape[0], 4, 16)

    pol = TaoForcePolicy(tiny_config(), backbone=Big())
    with pytest.raises(ValueError, match="SmallVLBackbone"):
        to_bytes(pol)
    # but the torch policy runs with it
    from host_policy.model import Runner
    from host_policy.model.fixtures import random_obs
    out = Runner(pol, "torch").predict(random_obs(pol.cfg, 0), 1)
    assert out["actions"].shape == (pol.cfg.chunk_k, pol.cfg.act_dim)


from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_the_python_reader_rejects_any_mutation_with_a_value_error(good, data):
    """Fuzz of the Python-side parser: bytes flipped in the header/table, the checksum made valid again."""
    buf = bytearray(good[1])
    for _ in range(data.draw(st.integers(1, 4))):
        at = data.draw(st.integers(0, 40 + 4 * 27 + 96 * 8))
        buf[at] = data.draw(st.integers(0, 255))
    if data.draw(st.booleans()):
        buf = bytearray(_fix_crc(buf))
    if data.draw(st.booleans()):
        buf = buf[: data.draw(st.integers(0, len(buf)))]
    try:
        cfg, tensors = from_bytes(bytes(buf))
    except ValueError:
        return
    # accepted: then it is a consistent file (e.g. a mutation of a float in the data, or of a word that does not
    # change any shape)
    assert isinstance(cfg, PolicyConfig)
    assert all(1 <= t.ndim <= 4 for t in tensors.values())
