"""End-to-end HIL episodes: emulator + firmware + scripted policy over CAN FD (udp bus) and LCM.

One lockstep episode (the embedded default of `make run`) is run twice with the same seed, and one short
real-time episode; the tests read the firmware's logs."""
import os
import tomllib

import numpy as np
import pytest

from hil_helpers import config, run_episode
from host_policy.runtime.scripted import Script
from taohil import hil_log, replay
from taohil.episode import DEFAULT_SCENE


@pytest.fixture(scope="module")
def lockstep(tmp_path_factory, binaries):
    runs = []
    for i in range(2):
        out = tmp_path_factory.mktemp(f"lockstep{i}")
        rc, text, summary = run_episode(out, "--seed", "3")
        assert rc == 0, text
        runs.append((str(out), summary))
    return runs


@pytest.fixture(scope="module")
def realtime(tmp_path_factory, binaries):
    out = tmp_path_factory.mktemp("realtime")
    rc, text, summary = run_episode(out, "--realtime", "--duration", "4.5")
    assert rc == 0, text
    return str(out), summary


def telemetry(run):
    return hil_log.read(os.path.join(run[0], "firmware.lcmlog")).telemetry["RIGHT"]


def scene():
    with open(DEFAULT_SCENE, "rb") as f:
        return tomllib.load(f)


def test_the_episode_has_free_motion_contact_and_return(lockstep):
    m = lockstep[0][1]["metrics"]["RIGHT"]
    assert m["contact_entries"] == 1 and m["contact_exits"] == 1
    assert 4.0 < m["contact_s"] < 8.0, "the script presses for about 5.9 s"
    assert "RUN" in m["modes_seen"] and "FAULT" not in m["modes_seen"]
    tel = telemetry(lockstep[0])
    on, off = hil_log.transitions(tel.gate)
    # Before contact and after the return the tool is free: no force beyond the filtered sensor noise.
    free = (tel.t < tel.t[on[0]] - 0.2) & (tel.t > 0.5) | (tel.t > tel.t[off[0]] + 1.0)
    assert np.max(np.abs(tel.wrench_ext[free, 2])) < 0.5


def test_contact_force_tracks_the_desired_force_within_the_admittance_bound(lockstep):
    """In a plateau of F_d the admittance M e'' + D e' + K e = F_ext - F_d settles to F_ext - F_d = K e, with
    e = x - x_d along z: the tool rests on the pad, which has sunk F/k_s, while the anchor x_d = FK(q_pos) lies
    `anchor_depth` below the pad's surface, so e_z = anchor_depth - F/k_s and the steady error is
    K_z (anchor_depth - F/k_s): -0.20 N at 10 N, -0.45 N at 15 N with K_z = 100 N/m, k_s = 2000 N/m, 3 mm.
    Tolerance on the plateau mean: 0.1 N (ODE's soft contact is ERP/CFM-approximated, the servo tracks with a
    cycle of latency); on every sample: that plus 0.15 N (sensor noise 0.1 N per sample through the 30 Hz
    2nd-order low-pass: ~0.03 N rms, 5 sigma)."""
    cfg = config()
    k_adm = cfg["common"]["admittance"]["K"][2]
    k_s = next(m["stiffness"] for m in scene()["material"] if m["name"] == "foam")
    depth = Script.anchor_depth
    tel = telemetry(lockstep[0])
    windows = hil_log.hold_windows(tel.t, tel.wrench_d[:, 2], tel.gate)
    assert len(windows) == 2, "two force plateaus (10 N, 15 N)"
    for a, b in windows:
        f_d = tel.wrench_d[a, 2]
        err = tel.wrench_ext[a:b, 2] - tel.wrench_d[a:b, 2]
        predicted = k_adm * (depth - f_d / k_s)
        assert abs(np.mean(err) - predicted) < 0.1, (f_d, np.mean(err), predicted)
        assert np.max(np.abs(err)) < abs(predicted) + 0.25, (f_d, np.max(np.abs(err)))


def test_no_command_step_exceeds_the_velocity_limit_at_contact_entry_or_exit(lockstep):
    qd_max = np.array(config()["common"]["safety"]["qd_max"])
    dt = config()["global"]["dt"]
    tel = telemetry(lockstep[0])
    step = np.abs(np.diff(tel.q_cmd, axis=0))
    on, off = hil_log.transitions(tel.gate)
    for i in list(on) + list(off):
        window = step[i - 200:i + 200]  # +-0.2 s around the transition
        assert np.all(window <= qd_max * dt + 1e-12), np.max(window / (qd_max * dt))
    # and q_cmd is continuous there, not merely within the limit: at most a tenth of it here
    assert np.max(step[on[0] - 5:on[0] + 5]) < 0.1 * np.min(qd_max) * dt


def test_two_lockstep_runs_with_the_same_seed_give_identical_logs(lockstep):
    a, b = (os.path.join(r[0], "firmware.lcmlog") for r in lockstep)
    assert hil_log.first_difference(a, b) is None
    assert hil_log.record_digest(a) == hil_log.record_digest(b)


def test_the_batched_telemetry_carries_every_cycle_once_in_order_and_the_network_saw_the_log(lockstep):
    """TAO_TELEMETRY_RIGHT goes out in batches (--telemetry-batch, default 10, cut short before each state):
    the samples of the firmware's log must be every cycle of the episode exactly once, in order, with seq +1 per
    sample; every state must come after the sample of its own cycle (the policy's wrench history); and what
    the LCM recorder received over LCM must be the same messages."""
    import lcm
    from tao import state_t, telemetry_batch_t
    tel = telemetry(lockstep[0])
    assert np.array_equal(tel.cycle, np.arange(12500)), "the default episode is 12.5 s at 1 kHz"
    events = [e for e in lcm.EventLog(os.path.join(lockstep[0][0], "firmware.lcmlog"), "r")
              if e.channel in ("TAO_TELEMETRY_RIGHT", "TAO_STATE_RIGHT")]
    fw_msgs = [e.data for e in events if e.channel == "TAO_TELEMETRY_RIGHT"]
    net_msgs = [e.data for e in lcm.EventLog(os.path.join(lockstep[0][0], "all.lcmlog"), "r")
                if e.channel == "TAO_TELEMETRY_RIGHT"]
    assert net_msgs == fw_msgs
    batches = [telemetry_batch_t.decode(d) for d in fw_msgs]
    assert [b.seq for b in batches] == list(range(len(batches)))
    seqs = [m.seq for b in batches for m in b.samples]
    assert seqs == list(range(12500))
    assert all(b.utime == b.samples[-1].utime and 1 <= b.num_samples <= 10 for b in batches)
    # 10 per batch, plus one short cut per state (k % 33 == 0) that does not fall on a batch boundary
    assert len(batches) < 1250 + 12500 // 33 + 2
    last_sample = -1
    for e in events:
        if e.channel == "TAO_TELEMETRY_RIGHT":
            last_sample = telemetry_batch_t.decode(e.data).samples[-1].cycle
        else:
            assert state_t.decode(e.data).cycle == last_sample, "a state went out before its cycle's telemetry"


def test_a_lockstep_run_replays_bit_exactly(lockstep):
    rc, text = replay.replay(os.path.join(lockstep[0][0], "firmware.lcmlog"))
    assert rc == 0, text
    assert "bit-exact: 12500 outputs" in text


def test_in_real_time_the_robot_takes_the_firmwares_commands(realtime):
    """Two independent 1 kHz clocks: each command must answer the robot's newest period (its cycle byte), or the
    robot drops it as stale. Most must land in time; a loaded shared machine without SCHED_FIFO misses some."""
    import re
    text = open(os.path.join(realtime[0], "sim.out")).read()
    m = re.search(r"after (\d+) periods.*commands ok (\d+)", text)
    assert m, text
    periods, ok = int(m.group(1)), int(m.group(2))
    assert ok > 0.8 * periods, text


def test_a_real_time_run_replays_bit_exactly(realtime):
    rc, text = replay.replay(os.path.join(realtime[0], "firmware.lcmlog"))
    assert rc == 0, text
    assert "real-time run" in text


def test_replay_reports_the_first_divergence_by_cycle_and_field(lockstep, tmp_path):
    """Tamper with one recorded input (joint 3's position at one cycle): the replayed core diverges there."""
    import lcm
    from tao import rec_input_t
    src = os.path.join(lockstep[0][0], "firmware.lcmlog")
    dst = str(tmp_path / "tampered.lcmlog")
    out = lcm.EventLog(dst, "w", overwrite=True)
    target = 5000
    for ev in lcm.EventLog(src, "r"):
        data = ev.data
        if ev.channel == "TAO_REC_INPUT":
            m = rec_input_t.decode(data)
            if m.cycle == target:
                m.q = list(m.q)
                m.q[2] += 1e-3
                data = m.encode()
        out.write_event(ev.timestamp, ev.channel, data)
    out.close()
    rc, text = replay.replay(dst)
    assert rc == 3, text
    assert f"DIVERGENCE at cycle {target} arm RIGHT" in text, text
    assert "recorded" in text and "replayed" in text
