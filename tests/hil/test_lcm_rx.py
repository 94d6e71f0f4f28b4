"""The firmware's LCM receive path: malformed chunks (wrong sizes, truncation, NaN/Inf, out-of-range values,
time going backwards, garbage, the accepted chunk once more) are rejected and counted by reason; valid chunks are accepted. The firmware runs
for real (real-time mode, its own udp bus with no robot on it) and reports the counts in TAO_IO_STATS."""
import math
import os
import signal
import subprocess
import time

import lcm
import pytest

from hil_helpers import CONFIG, FIRMWARE
from tao import chunk_t
from taohil import hil_log
from taohil.env import LCM_URL as URL


def chunk(seq, utime=None, frames=4, nj=7, p=0.0, q=0.1, arm=0):
    m = chunk_t()
    m.utime = 1000 * seq if utime is None else utime
    m.seq = seq
    m.obs_utime = m.utime
    m.obs_cycle = seq
    m.arm = arm
    m.frame_period_us = 33333
    m.num_frames = frames
    m.num_joints = nj
    m.q_target = [[q] * nj for _ in range(frames)]
    m.wrench_d = [[0.0] * 6 for _ in range(frames)]
    m.gripper = [0.0] * frames
    m.p_contact = p
    m.model_id = "test"
    return m


@pytest.fixture(scope="module")
def rx_stats(tmp_path_factory):
    if not os.path.exists(FIRMWARE):
        pytest.fail(f"not built: {FIRMWARE}")
    log = str(tmp_path_factory.mktemp("rx") / "fw.lcmlog")
    fw = subprocess.Popen([FIRMWARE, "--config", CONFIG, "--realtime", "--rt-priority", "0", "--can", "udp:vcan7",
                           "--lcm", URL, "--log", log, "--quiet", "--telemetry-decimation", "0"],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    time.sleep(0.5)
    lc = lcm.LCM(URL)
    send = lambda data: (lc.publish("TAO_CHUNK_RIGHT", data), time.sleep(0.01))  # noqa: E731
    good = [chunk(1), chunk(2)]
    for m in good:
        send(m.encode())
    full = chunk(3).encode()
    send(full[:-20])                                     # truncated
    send(full + b"\0")                                   # trailing byte: wrong size
    send(b"\x01\x02\x03")                                # garbage
    send(chunk(3, frames=65).encode())                   # K > MAX_FRAMES
    send(chunk(3, nj=6).encode())                        # 6 joints
    send(chunk(3, q=math.nan).encode())                  # NaN target
    send(chunk(3, q=math.inf).encode())                  # Inf target
    send(chunk(3, p=1.5).encode())                       # p_contact out of [0, 1]
    send(chunk(3, arm=1).encode())                       # left-arm chunk on the right channel
    send(chunk(2).encode())                              # the last accepted chunk once more: a repeat
    send(chunk(2, utime=2500).encode())                  # seq repeated by another chunk
    send(chunk(4, utime=10).encode())                    # newer seq, clock going backwards
    send(chunk(5).encode())                              # valid again
    time.sleep(0.3)
    fw.send_signal(signal.SIGTERM)
    out, _ = fw.communicate(timeout=10)
    assert fw.returncode == 0, out
    stats = hil_log.read(log).stats
    assert stats, "no TAO_IO_STATS in the log"
    return stats[-1]


def test_valid_chunks_are_accepted(rx_stats):
    assert rx_stats.chunks_ok == 3


def test_wrong_sizes_and_garbage_are_rejected_as_decode_or_size(rx_stats):
    # truncated, trailing byte, garbage -> decode; K = 65 and 6 joints -> size
    assert rx_stats.rej_decode == 3
    assert rx_stats.rej_size == 2


def test_nan_and_inf_are_rejected(rx_stats):
    assert rx_stats.rej_nonfinite == 2


def test_out_of_range_values_are_rejected(rx_stats):
    assert rx_stats.rej_range == 2


def test_time_going_backwards_is_rejected(rx_stats):
    assert rx_stats.rej_time == 2


def test_the_accepted_chunk_again_is_a_repeat_not_time_going_backwards(rx_stats):
    # what a lockstep policy sends when it answers a re-sent chunk request a second time
    assert rx_stats.rej_repeat == 1
