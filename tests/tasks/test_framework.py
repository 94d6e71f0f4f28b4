"""The tasks framework's plumbing (issue 15): tao_sim's --task/--variant, the truth of cycle 0 and the START event
with the drawn conditions over LCM, hil_run's firmware config for a task's tool, the expert's plan helpers."""
import os
import subprocess
import time
import tomllib

import numpy as np
import pytest

from taohil import env
from taohil.env import LCM_URL, build_dir
from taohil.episode import DEFAULT_CONFIG, config_with_tool

TAO_SIM = os.path.join(build_dir(), "sim_ode", "tao_sim")


def sim(*args, timeout=20):
    return subprocess.run([TAO_SIM, *args], capture_output=True, text=True, timeout=timeout)


def test_tao_sim_names_its_tasks_and_refuses_unknown_tasks_variants_and_mismatched_scenes(binaries):
    h = sim("--help")
    assert h.returncode == 0 and "--task NAME" in h.stdout and "pump, wipe" in h.stdout and "--variant" in h.stdout
    bad = sim("--task", "juggle")
    assert bad.returncode == 2 and "--task juggle: one of" in bad.stderr
    bad = sim("--task", "pump", "--variant", "sideways")
    assert bad.returncode == 2 and "--variant sideways" in bad.stderr
    wipe = os.path.join(env.ROOT, "sim_ode", "scenes", "tasks", "wipe.toml")
    bad = sim("--task", "pump", "--scene", wipe)
    assert bad.returncode == 2 and "is task 'wipe'" in bad.stderr


def test_the_start_event_and_cycle_0s_truth_carry_the_task_before_any_command(binaries):
    """No firmware on the bus: the emulator still publishes the truth of cycle 0 and its START event (the task,
    variant, instruction, conditions) before it waits for the first command, then gives up (peer dead)."""
    import lcm
    from tao import sim_episode_t, sim_truth_t
    lc = lcm.LCM(LCM_URL)
    truths, events = [], []
    lc.subscribe("TAO_SIM_TRUTH", lambda c, d: truths.append(sim_truth_t.decode(d)))
    lc.subscribe("TAO_SIM_EPISODE", lambda c, d: events.append(sim_episode_t.decode(d)))
    p = subprocess.Popen([TAO_SIM, "--task", "pump", "--variant", "ood", "--seed", "4", "--can", "udp:tasktest",
                          "--lockstep-timeout-ms", "50", "--max-timeouts", "1", "--quiet"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t_end = time.monotonic() + 10
    while time.monotonic() < t_end and (not truths or not events):
        lc.handle_timeout(100)
    _, err = p.communicate(timeout=20)
    assert p.returncode == 3, err  # peer dead: nobody answered
    assert truths and truths[0].cycle == 0
    head = next(o for o in truths[0].objects if o.name == "pump")
    assert head.size[2] == pytest.approx(0.02) and head.mass == pytest.approx(0.05)
    start = events[0]
    assert start.kind == sim_episode_t.KIND_START and start.task == "pump" and start.variant == "ood"
    assert start.status == sim_episode_t.STATUS_PENDING and start.criterion == "head travel [m]"
    assert "soap pump" in start.instruction
    conds = start.conditions.split("; ")
    assert conds[0].startswith("object.pump.x += ") and conds[-1] == "object.pump.z += 0.0125 (ood)"
    assert "outcome: pump pending" in err


def test_the_firmware_config_names_the_tasks_tool(tmp_path):
    assert config_with_tool(DEFAULT_CONFIG, "right", "eraser", str(tmp_path)) == DEFAULT_CONFIG  # already so
    path = config_with_tool(DEFAULT_CONFIG, "right", "knife", str(tmp_path))
    assert path == str(tmp_path / "firmware.toml")
    with open(path, "rb") as f:
        cfg = tomllib.load(f)
    with open(DEFAULT_CONFIG, "rb") as f:
        ref = tomllib.load(f)
    assert cfg["arm"]["right"]["tool"] == "knife" and cfg["arm"]["left"]["tool"] == ref["arm"]["left"]["tool"]
    cfg["arm"]["right"]["tool"] = ref["arm"]["right"]["tool"]
    assert cfg == ref  # nothing else changed


def test_a_plan_is_continuous_and_holds_its_end():
    from tao_experts.common import Plan, constant, ramp
    pl = Plan(np.zeros(3), np.eye(3))
    pl.move([0.1, 0, 0], 1.0, label="a")
    pl.move([0.1, 0.1, 0], 0.5, wrench=ramp(np.zeros(6), [0, 0, 10, 0, 0, 0]), gate=True, label="b")
    pl.hold(0.5, wrench=constant([0, 0, 10, 0, 0, 0]), gate=True)
    ts = np.linspace(0, 2.5, 2501)
    ps = np.array([pl.sample(t)[0] for t in ts])
    # No jump anywhere: each 1 ms step within the faster segment's peak min-jerk speed (1.875 x 0.1 m / 0.5 s).
    assert np.max(np.linalg.norm(np.diff(ps, axis=0), axis=1)) < 1.875 * 0.1 / 0.5 * 1e-3 + 1e-9
    p, R, w, gate = pl.sample(1.25)
    assert gate and 0 < w[2] < 10
    assert np.allclose(pl.sample(10.0)[0], [0.1, 0.1, 0]) and pl.sample(10.0)[2][2] == 10 and pl.sample(10.0)[3]
    assert not pl.sample(0.5)[3] and pl.end == pytest.approx(2.0)
