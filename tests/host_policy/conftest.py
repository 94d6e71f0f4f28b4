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



# -- training: one tiny synthetic dataset shared by the data and training tests (helpers: train_helpers.py) -------
@pytest.fixture(scope="session")
def demo_root(tmp_path_factory):
    """A §5 LeRobot dataset written by lerobot's LeRobotDataset (host_policy.data.synthetic)."""
    from train_helpers import write_tiny_dataset
    return write_tiny_dataset(str(tmp_path_factory.mktemp("demos") / "ds"))


@pytest.fixture(scope="session")
def train_out(tmp_path_factory):
    """Output root shared by the training tests (one image cache for all of them)."""
    return str(tmp_path_factory.mktemp("train"))
