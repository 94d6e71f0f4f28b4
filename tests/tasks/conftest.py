"""Fixtures of the task tests (the harness: task_harness.py)."""
import os

import pytest

from task_harness import parametrize_mistakes, task_tmp  # noqa: F401 (fixture)
from taohil.env import build_dir, in_netns


@pytest.fixture(scope="session", autouse=True)
def _tasks_need_netns():
    if not in_netns():
        pytest.fail("run the task tests inside scripts/netns.sh (make test does)")


@pytest.fixture(scope="session")
def binaries():
    missing = [p for p in (os.path.join(build_dir(), "firmware", "tao_firmware"),
                           os.path.join(build_dir(), "sim_ode", "tao_sim")) if not os.path.exists(p)]
    assert not missing, f"not built: {missing}"


def pytest_generate_tests(metafunc):
    parametrize_mistakes(metafunc)
