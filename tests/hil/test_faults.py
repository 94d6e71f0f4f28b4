"""Fault injection on the running system: a policy that dies mid-contact, an emulator that dies, corrupted and
replayed CAN frames on the bus."""
import os
import random
import threading
import time

import can
import lcm
import numpy as np
import pytest

import taocan
from hil_helpers import config, run_episode
from tao import telemetry_batch_t
from taohil import hil_log

FAULT_FEEDBACK_LOST = 1 << 6   # firmware/core/include/tao/safety.h
FAULT_CHUNK_STALE = 1 << 11
MODE_HOLD, MODE_FAULT = 1, 3
EV_MODE, EV_FAULT, EV_WARN = 2, 3, 5


def fw_log(out):
    return hil_log.read(os.path.join(str(out), "firmware.lcmlog"))


@pytest.fixture(scope="module")
def policy_dies(tmp_path_factory, binaries):
    out = tmp_path_factory.mktemp("policy_dies")
    # 5.0 s is mid-contact: the gate is on from 2.7 s to 8.6 s of the script.
    rc, text, summary = run_episode(out, "--policy-die-at", "5.0", "--duration", "7.5")
    assert rc == 0, text
    return out, summary


def test_a_dead_policy_makes_the_firmware_hold_within_the_stale_chunk_bound(policy_dies):
    out, _ = policy_dies
    log = fw_log(out)
    safety = config()["common"]["safety"]
    last_chunk_cycle = max(c.cycle for c in log.chunks)
    hold = [e for e in log.events if e.kind == EV_MODE and e.mode_to == MODE_HOLD and e.cycle > last_chunk_cycle]
    assert hold, [e.text for e in log.events]
    # RUN -> HOLD once no valid chunk for chunk_stale_s since the last one entered the core (+1 cycle to act).
    assert hold[0].cycle - last_chunk_cycle <= round(safety["chunk_stale_s"] / config()["global"]["dt"]) + 1
    tel = log.telemetry["RIGHT"]
    assert np.bitwise_or.reduce(tel.faults) & FAULT_CHUNK_STALE
    assert MODE_FAULT not in set(tel.mode.tolist()), "a dead policy is not a fault of the arm"


def test_a_dead_policy_causes_no_jump_in_command_or_motion(policy_dies):
    out, _ = policy_dies
    log = fw_log(out)
    tel = log.telemetry["RIGHT"]
    dt = config()["global"]["dt"]
    qd_max = np.array(config()["common"]["safety"]["qd_max"])
    after = tel.cycle >= max(c.cycle for c in log.chunks)
    step_cmd = np.abs(np.diff(tel.q_cmd[after], axis=0))
    step_q = np.abs(np.diff(tel.q[after], axis=0))  # what the emulator's joints did (CAN joint state)
    assert np.all(step_cmd <= qd_max * dt + 1e-12)
    assert np.all(step_q <= qd_max * dt + 1e-12)


def test_a_dead_emulator_faults_the_firmware_on_bus_silence_within_the_bound(tmp_path, binaries):
    # The kill is in wall seconds: a long episode (60 s simulated; lockstep runs at most ~15x real time here)
    # makes sure it lands while the episode is still running, however fast the machine is.
    rc, text, summary = run_episode(tmp_path, "--kill-sim-at", "1.5", "--linger", "1.5", "--duration", "60")
    assert rc == 0, text
    log = fw_log(tmp_path)
    faults = [e for e in log.events if e.kind == EV_FAULT and e.faults & FAULT_FEEDBACK_LOST]
    assert faults, [e.text for e in log.events]
    tel = log.telemetry["RIGHT"]
    # The last cycle that had SYNC: the bus-silence warning names it.
    silence = next(e for e in log.events if e.kind == EV_WARN and e.text.startswith("bus silence"))
    last_sync = silence.cycle - 1
    # Bound in firmware cycles: feedback_timeout_s of cycles without fresh feedback (+1 to act).
    dt = config()["global"]["dt"]
    timeout_cycles = round(config()["common"]["safety"]["feedback_timeout_s"] / dt)
    assert faults[0].cycle - last_sync <= timeout_cycles + 1
    # Bound in wall time: the SYNC timeout (250 ms, the firmware's default) + those cycles on the 1 kHz fallback
    # clock; 0.5 s more allows for this shared 2-core machine's scheduling. Measured with the LCM recorder's receive
    # times of the firmware's messages.
    stamps = {}
    for ev in lcm.EventLog(os.path.join(str(tmp_path), "all.lcmlog"), "r"):
        if ev.channel == "TAO_TELEMETRY_RIGHT":  # a batch: its samples arrived with it (<= 9 ms after the first)
            for m in telemetry_batch_t.decode(ev.data).samples:
                stamps[m.cycle] = ev.timestamp
    assert (stamps[faults[0].cycle] - stamps[last_sync]) * 1e-6 < 0.25 + timeout_cycles * dt + 0.5
    assert tel.mode[-1] == MODE_FAULT


class Injector(threading.Thread):
    """On the running bus: JOINT_STATE / WRENCH / JOINT_CMD / SYNC frames with a wrong CRC, with a wrong length,
    and frames with IDs the DBC does not know. (Genuine frames sent again are not injected here: see
    firmware/io/README.md, "Known issues".)"""

    def __init__(self, bus_name="vcan0", rate_hz=400.0, seed=11):
        super().__init__(daemon=True)
        self.db = taocan.load_db()
        self.bus = taocan.UdpBus(bus_name)
        self.period = 1.0 / rate_hz
        self.rng = random.Random(seed)
        self.stop = threading.Event()
        self.sent = 0

    def corrupted(self, name):
        m = self.db.get_message_by_name(name)
        data = bytearray(self.rng.getrandbits(8) for _ in range(m.length))
        good = taocan.e2e_crc(m.frame_id, bytes(data))
        bad = good ^ (1 + self.rng.randrange(0xFFFF))  # never the right CRC
        data[0], data[1] = bad & 0xFF, bad >> 8
        return can.Message(arbitration_id=m.frame_id, data=bytes(data), is_fd=True, is_extended_id=False)

    def run(self):
        names = ["JOINT_STATE", "WRENCH", "JOINT_CMD", "SYNC"]
        ids = {m.frame_id for m in self.db.messages}
        while not self.stop.is_set():
            kind = self.rng.randrange(4)
            if kind <= 1:
                msg = self.corrupted(self.rng.choice(names))
            elif kind == 2:  # wrong length for its ID
                m = self.db.get_message_by_name(self.rng.choice(names))
                msg = can.Message(arbitration_id=m.frame_id, data=bytes(8 if m.length != 8 else 12), is_fd=True)
            else:  # an ID the DBC does not know
                fid = self.rng.choice([i for i in range(0x300, 0x340) if i not in ids])
                msg = can.Message(arbitration_id=fid, data=bytes(self.rng.getrandbits(8) for _ in range(8)), is_fd=True)
            self.bus.send(msg)
            self.sent += 1
            time.sleep(self.period)
        self.bus.shutdown()


def test_corrupted_can_frames_are_detected_and_do_not_move_the_arm(tmp_path, binaries):
    clean_dir, dirty_dir = tmp_path / "clean", tmp_path / "dirty"
    rc, text, clean = run_episode(clean_dir, "--duration", "5.0", "--seed", "5")
    assert rc == 0, text
    inj = Injector()
    inj.start()
    try:
        rc, text, dirty = run_episode(dirty_dir, "--duration", "5.0", "--seed", "5")
    finally:
        inj.stop.set()
        inj.join(5)
    assert rc == 0, text
    assert inj.sent > 200
    io = fw_log(dirty_dir).stats[-1]
    assert io.can_rx_bad > 100, "the firmware must have seen and counted the injected frames"
    assert fw_log(clean_dir).stats[-1].can_rx_bad == 0
    # Not one of them moved the arm: every input the core saw and every command it gave are bit-identical.
    a, b = (os.path.join(str(d), "firmware.lcmlog") for d in (clean_dir, dirty_dir))
    assert hil_log.first_difference(a, b) is None
