"""Fixtures of the demonstration tests: the HIL ones need the private network namespace (make test runs pytest
in scripts/netns.sh); `gen`, the generations every HIL test of this folder reads (one per session)."""
import os

import pytest

from demos_helpers import SEEDS, TASK, TASKS, TOO_HARD
from taohil.env import build_dir, in_netns


@pytest.fixture(scope="session")
def hil():
    if not in_netns():
        pytest.fail("run the demonstration tests inside scripts/netns.sh (make test does)")
    missing = [p for p in (os.path.join(build_dir(), "firmware", "tao_firmware"),
                           os.path.join(build_dir(), "sim_ode", "tao_sim")) if not os.path.exists(p)]
    assert not missing, f"not built: {missing}"


@pytest.fixture(scope="session")
def gen(tmp_path_factory, hil):
    """make demos three times, on the demo seeds SEEDS: the pump on Ray (two parallel episodes, each in its own
    namespace), every task in-process with its run logs kept, and one episode of a deliberately wrong expert."""
    from taohil import demos
    d = tmp_path_factory.mktemp("demos")
    cfg = d / "demos.toml"
    cfg.write_text(open(demos.CONFIG).read() + TOO_HARD)
    first = SEEDS[0]
    ray = demos.make_demos([TASK], 2, str(d / "ray"), first_seed=first, workers=2, config=str(cfg), progress=False)
    inline = demos.make_demos(list(TASKS), 2, str(d / "inline"), first_seed=first, workers=0, keep_logs=True, config=str(cfg),
                              progress=False)
    wrong = demos.make_demos(["pump_too_hard"], 1, str(d / "wrong"), first_seed=first, workers=0, config=str(cfg), progress=False)
    for s in (ray, inline, wrong):
        assert not s["errors"], s["errors"]
    return {"ray": ray, "inline": inline, "wrong": wrong, "dir": d}
