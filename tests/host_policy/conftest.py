"""Shared fixtures: the C engine library must be built (TAO_BUILD_DIR) for the C-backend tests."""
import pytest
import torch

torch.set_num_threads(1)  # tiny networks: threads only add noise to the timing of the suite


@pytest.fixture(scope="session")
def clib():
    from host_policy.model import c_backend as cengine
    try:
        return cengine._lib()
    except FileNotFoundError as e:
        pytest.fail(str(e))
