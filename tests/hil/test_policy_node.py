"""The learned policy in the loop (issue 18): tools/hil_run.py --task pump --policy WEIGHTS runs the policy node
(host_policy.runtime.policy_node) as the arm's chunk source in lockstep HIL with the cameras on.

The network is an untrained bundle (random weights of a fixed seed, synthetic-data normalisation:
host_policy.runtime.untrained): what is tested is the plumbing (observation, noise seeding, chunks, replay,
faults), not the skill: its normalisation is centred on the scene's start pose, so its chunks are about that
pose +- 0.1 rad."""
import json
import os

import lcm
import numpy as np
import pytest

from hil_helpers import ROOT, run_episode
from host_policy.model.bundle import TrainedPolicy
from host_policy.runtime.chunk_source import make_chunk
from host_policy.runtime.policy_node import LearnedPolicy, lockstep_observations, task_instruction
from host_policy.runtime.untrained import export_untrained, scene_q0
from tao import chunk_t, event_t
from taohil import hil_log, replay

SEED = 3
DURATION = "3.0"  # [s] simulated: 15 chunk requests
EV_MODE, MODE_HOLD, MODE_RUN = 2, 1, 2
LATENCY_CYCLES = 50  # the firmware's --policy-latency-ms default


@pytest.fixture(scope="module")
def weights(tmp_path_factory):
    # joint statistics centred on the pump scene's start pose: the untrained chunks stay near it, inside the
    # joint limits, so the core takes them (host_policy/runtime/untrained.py)
    return export_untrained(str(tmp_path_factory.mktemp("untrained")), "tiny", seed=0,
                            q_centre=scene_q0(os.path.join(ROOT, "sim_ode", "scenes", "tasks", "pump.toml")))


def episode(out, weights, *args):
    rc, text, summary = run_episode(out, "--task", "pump", "--seed", str(SEED), "--policy", weights,
                                    "--duration", DURATION, *args, timeout=300)
    return rc, text, summary


@pytest.fixture(scope="module")
def runs(tmp_path_factory, binaries, weights):
    outs = []
    for name in ("a", "b"):
        out = tmp_path_factory.mktemp(f"node_{name}")
        rc, text, summary = episode(out, weights)
        assert rc == 0, text
        outs.append((str(out), summary))
    return outs


def log_chunks(path):
    """The chunks on TAO_CHUNK_RIGHT of an LCM log, first answer per observation cycle."""
    out = {}
    for ev in lcm.EventLog(path, "r"):
        if ev.channel == "TAO_CHUNK_RIGHT":
            c = chunk_t.decode(ev.data)
            out.setdefault(c.obs_cycle, c)
    return out


def test_the_learned_policy_drives_a_lockstep_episode_with_the_cameras_on(runs):
    out, summary = runs[0]
    assert summary["policy"].endswith("untrained.taow (c)") and summary["outcome"]["task"] == "pump"
    assert summary["cameras"]["per_camera"]["wrist_left"]["frames"] > 0
    log = hil_log.read(os.path.join(out, "firmware.lcmlog"))
    requests = sorted({s.cycle for s in log.states["RIGHT"] if s.chunk_request})
    consumed = [c for c in log.chunks if c.chunk.model_id.startswith("untrained-c-")]
    last_cycle = int(log.telemetry["RIGHT"].cycle[-1])
    # each request answered by its own observation; a chunk enters the core 50 cycles after it (the firmware's
    # simulated inference latency), so the last request's may fall after the episode's end
    want = [r for r in requests if r + LATENCY_CYCLES <= last_cycle]
    assert len(want) >= 14 and [c.chunk.obs_cycle for c in consumed] == want, (requests, len(consumed))
    stats = json.load(open(os.path.join(out, "policy_stats.json")))
    assert stats["chunks"] == len(requests) and not stats["no_chunk"], stats
    assert os.path.exists(os.path.join(out, "contact_right.png"))
    assert stats["latency_ms"]["n"] == len(requests)
    assert MODE_RUN in set(log.telemetry["RIGHT"].mode.tolist()), "the firmware ran the policy's chunks"


def test_its_firmware_log_replays_bit_exactly(runs):
    rc, text = replay.replay(os.path.join(runs[0][0], "firmware.lcmlog"))
    assert rc == 0, text
    assert "bit-exact" in text


def test_two_runs_with_the_same_seed_are_identical(runs):
    (a, _), (b, _) = runs
    assert hil_log.first_difference(os.path.join(a, "firmware.lcmlog"), os.path.join(b, "firmware.lcmlog")) is None
    ca, cb = log_chunks(os.path.join(a, "all.lcmlog")), log_chunks(os.path.join(b, "all.lcmlog"))
    assert ca.keys() == cb.keys() and all(ca[k].encode() == cb[k].encode() for k in ca)


def test_the_chunks_are_the_network_on_the_logged_observations_and_torch_agrees_within_1e_4(runs, weights):
    """Offline, from the run's all.lcmlog: the node's inputs rebuilt per request (the same NodeInputs and
    observation code) give the published chunks exactly with the C engine, and within 1e-4 with torch."""
    out = runs[0][0]
    published = log_chunks(os.path.join(out, "all.lcmlog"))
    c_pol, t_pol = (TrainedPolicy.load(weights, backend=b) for b in ("c", "torch"))
    states, inputs = lockstep_observations(os.path.join(out, "all.lcmlog"), chunk_t.ARM_RIGHT, c_pol.spec.cameras)
    instruction = task_instruction("pump")
    node_c = LearnedPolicy(c_pol, inputs, instruction, SEED, input_timeout_s=0.0)
    node_t = LearnedPolicy(t_pol, inputs, instruction, SEED, input_timeout_s=0.0)
    assert len(states) == len(published) >= 14
    worst = 0.0
    for s in states:
        pc, pt = node_c.predict(s), node_t.predict(s)
        live = published[s.cycle]
        mine = make_chunk(pc, s, live.seq, live.utime, node_c.model_id)
        assert mine.encode() == live.encode(), f"cycle {s.cycle}: the offline C chunk differs from the published one"
        # The 1e-4 bound is on the network's outputs (normalised units): physical = normalised x std / scale.
        na, nf = c_pol.builder.stats.action_std, c_pol.builder.stats.wrench_scale
        qa = np.concatenate([pc.q_target, pc.gripper[:, None]], 1) / na
        qb = np.concatenate([pt.q_target, pt.gripper[:, None]], 1) / na
        worst = max(worst, float(np.max(np.abs(qa - qb))), float(np.max(np.abs((pc.wrench_d - pt.wrench_d) / nf))),
                    abs(pc.p_contact - pt.p_contact))
    assert worst <= 1e-4, worst
    assert len({published[k].q_target[0][0] for k in published}) > 1, "chunks vary with the observation"


def test_a_node_killed_mid_run_makes_the_firmware_hold_and_a_restarted_node_resumes(tmp_path, binaries, weights):
    # Dies at the first request at or after 1.2 s; the firmware's watchdog gives up waiting after 0.5 s wall and
    # runs on, the chunk goes stale -> HOLD; the runner starts a fresh node 1 s after the death. From the watchdog
    # on, nothing waits for the node: the emulator runs at its own lockstep speed (~7x real time here) and the
    # restarted node must load and catch up before the episode ends. 60 s simulated leaves it ~8 s of wall time
    # (it needs ~1-2 s); 20 s left ~2.7 s and lost that race on a loaded machine (CI, stop 27).
    rc, text, summary = episode(tmp_path, weights, "--policy-die-at", "1.2", "--restart-policy-after", "1.0",
                                "--chunk-wait-ms", "500", "--duration", "60", "--timeout", "280")
    assert rc == 0, text
    log = hil_log.read(os.path.join(str(tmp_path), "firmware.lcmlog"))
    chunks = log.chunks  # rec_chunk_t: .cycle consumed by the core, .chunk.obs_cycle the observation
    assert chunks
    gap = next(i for i in range(1, len(chunks)) if chunks[i].chunk.obs_cycle - chunks[i - 1].chunk.obs_cycle > 198)
    last, first_back = chunks[gap - 1], chunks[gap]
    assert 1000 <= last.chunk.obs_cycle < 1200 <= last.chunk.obs_cycle + 198, "the death at the 1.2 s request"
    holds = [e for e in log.events if e.kind == EV_MODE and e.mode_to == MODE_HOLD
             and last.cycle < e.cycle < first_back.cycle]
    assert holds, "the firmware did not hold while the node was down"
    runs_again = [e for e in log.events if e.kind == EV_MODE and e.mode_to == MODE_RUN and e.cycle >= first_back.cycle]
    assert runs_again, "the firmware did not return to RUN on the restarted node's chunks"
    after = [c for c in chunks if c.cycle >= first_back.cycle]
    assert len(after) >= 10, "the restarted node keeps answering"
    assert all(c.chunk.model_id == last.chunk.model_id for c in after), "the same weights resumed control"
    assert os.path.exists(os.path.join(str(tmp_path), "policy-1.out"))


def test_a_camera_that_is_missing_stops_the_node_and_the_events_say_why(tmp_path, binaries, weights):
    rc, text, summary = episode(tmp_path, weights, "--cameras", "head,wrist_right", "--duration", "1.5",
                                "--chunk-wait-ms", "1500")
    assert rc == 0, text
    log = hil_log.read(os.path.join(str(tmp_path), "firmware.lcmlog"))
    assert not log.chunks, "a chunk entered the core without the left wrist camera"
    events = [event_t.decode(e.data) for e in lcm.EventLog(os.path.join(str(tmp_path), "all.lcmlog"), "r")
              if e.channel == "TAO_POLICY_EVENT"]
    assert events and all("wrist_left" in e.text and "no frame of cycle" in e.text for e in events), \
        [e.text for e in events]
    assert MODE_RUN not in set(log.telemetry["RIGHT"].mode.tolist())


def test_in_real_time_the_node_drives_the_arm_and_logs_its_latency(tmp_path, binaries, weights):
    rc, text, summary = episode(tmp_path, weights, "--realtime", "--duration", "4")
    assert rc == 0, text
    node = summary["policy_node"]
    # 5 Hz over the ~3 s the arm is up (the robot is heard from after start-up): the bound leaves room for a
    # loaded machine's refusals (a camera frame late by more than 100 ms), which are counted and said
    assert node["chunks"] >= 8 and node["latency_ms"]["n"] == node["chunks"], node
    assert node["latency_ms"]["p50"] > 0 and node["cpu_ms"]["p50"] > 0
    log = hil_log.read(os.path.join(str(tmp_path), "firmware.lcmlog"))
    assert len(log.chunks) >= 8 and MODE_RUN in set(log.telemetry["RIGHT"].mode.tolist())
    assert "latency state -> chunk p50" in open(os.path.join(str(tmp_path), "policy.out")).read()
