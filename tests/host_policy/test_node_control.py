"""How the node executes a bundle's `control` (the ablation rows of Tables III/IV depend on it)."""
import pytest

from host_policy.runtime.policy_node import executed_p_contact


def test_a_position_controlled_bundle_never_closes_the_gate_whatever_its_head_says():
    assert [executed_p_contact("position", p) for p in (0.0, 0.6, 1.0, 7.0)] == [0.0] * 4


def test_a_force_controlled_bundle_passes_its_contact_estimate_clamped():
    assert [executed_p_contact("force", p) for p in (-0.5, 0.3, 0.9, 1.5)] == [0.0, 0.3, 0.9, 1.0]


def test_an_unknown_control_is_refused():
    with pytest.raises(ValueError, match="control"):
        executed_p_contact("impedance", 0.5)


def test_a_bundle_whose_chunk_ends_before_the_next_one_arrives_is_refused():
    import types

    from host_policy.runtime.policy_node import LearnedPolicy
    def bundle(k):
        return types.SimpleNamespace(name="tiny", backend="c", manifest={}, cfg=types.SimpleNamespace(chunk_k=k))
    with pytest.raises(ValueError, match="4 frames spans 133 ms"):
        LearnedPolicy(bundle(4), None, "", 0)
    assert LearnedPolicy(bundle(8), None, "", 0).num_frames == 8   # 267 ms: outlasts the 248 ms
