"""The policy node's pieces that need no LCM: the noise seed of a chunk, and the wrench window and camera frames it
assembles (host_policy/runtime/policy_node.py), fed message by message as from the bus."""
import numpy as np
import pytest

from host_policy.runtime import NoChunk
from host_policy.runtime.policy_node import NodeInputs, chunk_seed
from tao import telemetry_batch_t, telemetry_t
from taohil import camera


def batch(cycles, fz=lambda c: float(c)):
    b = telemetry_batch_t()
    b.samples = []
    for c in cycles:
        m = telemetry_t()
        m.cycle, m.num_joints = c, 7
        m.q = m.qd = m.q_pos = m.q_cmd = [0.0] * 7
        m.wrench_ext, m.wrench_d, m.wrench_raw = [0.0, 0.0, fz(c), 0.0, 0.0, 0.0], [0.0] * 6, [0.0] * 6
        b.samples.append(m)
    b.num_samples = len(b.samples)
    return b.encode()


def test_chunk_seeds_differ_per_cycle_and_per_episode_seed():
    seeds = {chunk_seed(s, k) for s in range(4) for k in range(0, 198 * 50, 198)}
    assert len(seeds) == 4 * 50
    assert chunk_seed(7, 198) == (7 << 32) | 198 and 0 <= chunk_seed(2**32 - 1, 2**32 - 1) < 2**64


def test_the_window_is_the_64_samples_up_to_the_cycle_and_cycles_before_0_repeat_cycle_0():
    inp = NodeInputs(0, ("head",))
    inp.feed("TAO_TELEMETRY_RIGHT", batch(range(0, 300)))
    inp.feed("TAO_CAMERA_HEAD", camera.encode("head", np.zeros((4, 4, 3), np.uint8), 198, 0).encode())
    inp.feed("TAO_CAMERA_HEAD", camera.encode("head", np.zeros((4, 4, 3), np.uint8), 33, 0).encode())
    win, imgs = inp.wait(198, exact_images=True, timeout_s=0.0)
    assert win.shape == (64, 6) and np.array_equal(win[:, 2], np.arange(135, 199))
    win, _ = inp.wait(33, exact_images=True, timeout_s=0.0)
    assert np.array_equal(win[:, 2], np.maximum(np.arange(33 - 63, 34), 0)), "the recorder's rule"
    assert set(imgs) == {"head"}


def test_a_gap_a_missing_frame_and_a_bad_message_are_named():
    inp = NodeInputs(0, ("head", "wrist_left"))
    inp.feed("TAO_TELEMETRY_RIGHT", batch([c for c in range(0, 300) if c != 170]))
    for cam in ("head", "wrist_left"):
        inp.feed(camera.CHANNELS[cam], camera.encode(cam, np.zeros((4, 4, 3), np.uint8), 198, 0).encode())
    with pytest.raises(NoChunk, match="telemetry: 1 of the wrench samples of cycles 135..198 missing"):
        inp.wait(198, exact_images=True, timeout_s=0.0)
    inp.feed("TAO_TELEMETRY_RIGHT", batch([170]))
    inp.wait(198, exact_images=True, timeout_s=0.0)  # the late sample completes it
    with pytest.raises(NoChunk, match="no frame of cycle 231 from head .newest cycle 198., wrist_left"):
        inp.feed("TAO_TELEMETRY_RIGHT", batch(range(300, 310)))
        inp.wait(231, exact_images=True, timeout_s=0.05)
    inp.feed("TAO_CAMERA_HEAD", b"\x00garbage")
    assert inp.bad == 1 and "TAO_CAMERA_HEAD" in inp.last_error
