"""Fixtures of the demonstration tests: the HIL ones need the private network namespace (make test runs pytest
in scripts/netns.sh)."""
import os

import pytest

from taohil.env import build_dir, in_netns


@pytest.fixture(scope="session")
def hil():
    if not in_netns():
        pytest.fail("run the demonstration tests inside scripts/netns.sh (make test does)")
    missing = [p for p in (os.path.join(build_dir(), "firmware", "tao_firmware"),
                           os.path.join(build_dir(), "sim_ode", "tao_sim")) if not os.path.exists(p)]
    assert not missing, f"not built: {missing}"
