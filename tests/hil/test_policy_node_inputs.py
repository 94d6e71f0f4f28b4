"""The policy node against traffic this test publishes itself (states, 1 kHz telemetry batches, three cameras, as
the firmware and the emulator would): it answers complete observations, and for bad input (a camera that stops,
a NaN in the wrench, a telemetry gap, a state that stops coming in real time) it publishes nothing and says why
on TAO_POLICY_EVENT."""
import time

import numpy as np
import pytest

from host_policy.runtime.loopback import NodeBench
from host_policy.runtime.untrained import export_untrained
from tao import event_t

IMAGE_HW = (24, 32)  # any camera size: the node resizes to the network's


@pytest.fixture(scope="module")
def weights(tmp_path_factory):
    return export_untrained(str(tmp_path_factory.mktemp("untrained")), "tiny", seed=0)


def Rig(weights, *args):
    return NodeBench(weights, "--input-timeout", "0.4", *args, image_hw=IMAGE_HW)


def test_a_camera_that_stops_gets_no_chunk_and_an_event_naming_it(weights):
    rig = Rig(weights)
    try:
        for cycle in (0, 198, 396):  # every 6th state requests a chunk
            rig.step(cycle)
            kind, _, m = rig.answer()
            assert kind == "chunk", (kind, m and getattr(m, "text", ""))
            assert m.obs_cycle == cycle and m.num_frames == 16
            assert np.all(np.isfinite(m.q_target)) and 0.0 <= m.p_contact <= 1.0
        rig.step(594, cameras=("head", "wrist_right"))  # the left wrist camera has stopped
        kind, _, m = rig.answer()
        assert kind == "event", "a chunk was published without the left wrist camera's frame"
        assert m.kind == event_t.KIND_WARN and m.cycle == 594
        assert "wrist_left" in m.text and "no frame of cycle 594" in m.text, m.text
        rig.step(792, cameras=("head", "wrist_right"))
        kind, _, m = rig.answer()
        assert kind == "event" and "wrist_left" in m.text and m.cycle == 792
        time.sleep(0.3)
        assert rig.chunks.empty(), "nothing is published for a refused observation"
    finally:
        log = rig.close()
    assert "no chunk for cycle 594" in log and "3 chunks sent" in log, log


def test_a_nan_in_the_wrench_or_a_telemetry_gap_gets_no_chunk_and_says_so(weights):
    rig = Rig(weights)
    try:
        rig.step(0)
        assert rig.answer()[0] == "chunk"
        rig.step(198, wrench_z=float("nan"))  # the state's own wrench
        kind, _, m = rig.answer()
        assert kind == "event" and "nonfinite" in m.text, (kind, m)
        rig.step(396, nan_at=390)  # one 1 kHz sample inside the history window
        kind, _, m = rig.answer()
        assert kind == "event" and "non-finite" in m.text and "wrench window" in m.text, (kind, m and m.text)
        rig.step(594, skip=range(560, 570))  # ten samples never arrived
        kind, _, m = rig.answer()
        assert kind == "event" and "telemetry" in m.text and "missing" in m.text, (kind, m and m.text)
        rig.step(792)  # good input again: answered again
        kind, _, m = rig.answer()
        assert kind == "chunk" and m.obs_cycle == 792
    finally:
        rig.close()


def test_in_real_time_a_state_stream_that_stops_gets_no_chunk_and_an_event(weights):
    rig = Rig(weights, "--realtime")
    try:
        for cycle in range(0, 33 * 12, 33):  # 30 Hz for 0.4 s
            rig.step(cycle, request=0)
            time.sleep(1 / 30)
        got = []
        t_end = time.monotonic() + 1.5
        while time.monotonic() < t_end:
            kind, _, m = rig.answer(timeout_s=0.5)
            if kind:
                got.append((kind, m))
        kinds = [k for k, _ in got]
        assert "chunk" in kinds, got
        assert kinds[-1] == "event" and "stale state" in got[-1][1].text, [(k, getattr(m, "text", "")) for k, m in got]
    finally:
        log = rig.close()
    assert "latency state -> chunk p50" in log, log
