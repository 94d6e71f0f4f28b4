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
