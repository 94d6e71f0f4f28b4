"""The chunk-source side: observations are checked before use, chunks are well formed, and the scripted
episode is smooth enough for the firmware's limits (no process is started here)."""
import math

import numpy as np
import pytest

from hil_helpers import config
from host_policy.runtime import FRAME_PERIOD_US, Prediction, check_state, make_chunk, stamp_utime
from host_policy.runtime.scripted import Script, ScriptedPolicy, minjerk
from tao import chunk_t, state_t

Q0 = [0.8376, -0.6519, -0.2373, 1.1103, 0.8930, 1.6900, 0.0]  # the HIL scene's start (tools/hil_scenes)


def state(utime=0, cycle=0, q=Q0):
    s = state_t()
    s.utime, s.cycle, s.arm, s.num_joints = utime, cycle, chunk_t.ARM_RIGHT, 7
    s.q, s.qd, s.q_cmd = list(q), [0.0] * 7, list(q)
    return s


def test_unusable_observations_are_named():
    assert check_state(state(), None) is None
    assert check_state(state(utime=5), 10) == "time"
    bad = state()
    bad.qd[3] = math.inf
    assert check_state(bad, None) == "nonfinite"
    short = state()
    short.num_joints = 6
    assert check_state(short, None) == "size"


def test_a_chunk_carries_the_observation_it_answers():
    p = Prediction(q_target=np.zeros((16, 7)), wrench_d=np.zeros((16, 6)), p_contact=0.25)
    m = chunk_t.decode(make_chunk(p, state(utime=123000, cycle=123), 9, 124000, "t").encode())
    assert (m.obs_utime, m.obs_cycle, m.seq, m.num_frames, m.frame_period_us) == (123000, 123, 9, 16, FRAME_PERIOD_US)
    with pytest.raises(ValueError):
        make_chunk(Prediction(np.zeros((16, 6)), np.zeros((16, 6)), 0.0), state(), 1, 0, "t")


def test_the_publish_stamp_replaces_utime_and_nothing_else():
    p = Prediction(q_target=np.full((16, 7), 0.5), wrench_d=np.full((16, 6), -2.0), p_contact=0.75)
    data = make_chunk(p, state(utime=123000, cycle=123), 9, 124000, "t").encode()
    stamped = stamp_utime(data, 987654321)
    a, b = chunk_t.decode(data), chunk_t.decode(stamped)
    assert (a.utime, b.utime) == (124000, 987654321)
    b.utime = a.utime
    assert b.encode() == data  # every other field bit-identical


@pytest.fixture(scope="module")
def policy():
    pol = ScriptedPolicy(chunk_t.ARM_RIGHT, "eraser", Script(surface_z=0.455))
    pol.predict(state())
    return pol


def test_the_plan_reaches_its_waypoints_by_ik(policy):
    p_above, _ = policy.ik.fk(policy.q_above)
    p_anchor, _ = policy.ik.fk(policy.q_anchor)
    assert abs(p_above[2] - (0.455 + Script.above)) < 1e-6  # position IK tolerance 1e-7 m
    assert abs(p_anchor[2] - (0.455 - Script.anchor_depth)) < 1e-6


def test_the_scripted_reference_stays_far_below_the_joint_velocity_limit(policy):
    dt = 1e-3
    ts = np.arange(0.0, policy.T["t_end"] + 1.0, dt)
    q = np.stack([policy.q_ref(t) for t in ts])
    qd = np.abs(np.diff(q, axis=0)) / dt
    qd_max = np.array(config()["common"]["safety"]["qd_max"])
    assert np.all(qd.max(axis=0) < 0.5 * qd_max), qd.max(axis=0)


def test_the_force_profile_is_continuous_and_zero_outside_contact(policy):
    ts = np.arange(0.0, policy.T["t_end"], 1e-3)
    f = np.array([policy.f_ref(t) for t in ts])
    gate = np.array([policy.p_contact(t) for t in ts])
    assert np.all(f[gate == 0.0] == 0.0)
    assert np.max(np.abs(np.diff(f))) < 0.1  # N per ms: min-jerk ramps of 10 N over 0.8 s peak at ~0.023
    assert f.max() == Script.f2
    assert minjerk(0.0) == 0.0 and minjerk(1.0) == 1.0
