"""A robot written from g1_arm.dbc and can_proto/README.md alone (cantools + the taocan udp bus), to drive the real
tao_firmware binary through the bus and inject the robot's own reports: e-stop, servo faults, F/T sensor faults,
a silent heartbeat, a frame order the contract allows. Lockstep: the peer is the clock, so every run is the same
sequence of periods however loaded the machine is (no wall-clock bound is asserted on).

The arm is an ideal position servo (it is where the command it applies says; HOLD keeps it where it is) that the
robot freezes while it reports an e-stop or a fault. What it applies is recorded per period, next to every frame the
firmware sent, so a test can check what the robot *applied*, not only what the firmware sent.
"""
from __future__ import annotations

import dataclasses
import gc
import math
import os
import subprocess
import time

import can
import lcm
import numpy as np

import taocan
from hil_helpers import FIRMWARE

# This checkout's own files (taohil.env.ROOT is where the venv's editable install points, maybe another checkout)
REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CONFIG = os.path.join(REPO, "config", "default.toml")
from tao import chunk_t, operator_t
from taohil.env import LCM_URL

HOME = [0.0, -0.6, 0.0, -1.2, 0.0, 0.4, 0.0]  # [rad] mid-range, away from limits and singularities
CMD_DISABLED, CMD_POSITION, CMD_HOLD = 0, 1, 2
FT_VALID, FT_FAULT = 0x01, 0x04


@dataclasses.dataclass
class Period:
    """One period k as the robot saw it."""
    k: int
    q: list             # the arm at the start of k (sent in JOINT_STATE) [rad]
    cmd_mode: int       # CMD_MODE of the JOINT_CMD that answered k (-1: none)
    q_cmd: list         # its Q_CMD [rad]
    applied: list       # the setpoint the robot applied in k [rad] (held while stopped)
    stopped: bool       # the robot reported an e-stop or a fault in k
    fw_frames: list     # (name, signals) of every other firmware frame that arrived while waiting for k's command


class RobotPeer:
    """`script(k)` -> dict of what the robot reports in period k: estop (0/1), fault (FAULT_ACTIVE mask), ft_status,
    heartbeat (False: none sent), joint_status (list of 7), order ("sync_first" or "feedback_first"),
    stale_state (N: before this period's JOINT_STATE, the one of period k - N again, with its cycle byte and
    positions, under the next E2E counter: a sender that put out an old sample), feedback_delay_s (a stall of the
    robot between the period's SYNC and its JOINT_STATE + WRENCH)."""

    def __init__(self, bus_spec: str):
        self.db = taocan.load_db()
        self.bus = taocan.UdpBus(bus_spec)
        self.tx = taocan.E2eTx()
        self.rx = taocan.E2eRx()
        self.q = list(HOME)
        self.applied = list(HOME)
        self.last = {"estop": 0, "fault": 0}
        self.periods: list[Period] = []

    def send(self, name: str, **signals):
        fid, data = self.tx.encode(name, signals)
        self.bus.send(can.Message(arbitration_id=fid, data=data, is_fd=True, is_extended_id=False))

    def _state(self, k: int, rep: dict, q=None):
        sig = {"STATE_CYCLE": k & 0xFF}
        status = rep.get("joint_status", [3 if rep.get("fault") else 0] * 7)
        for j in range(7):
            sig[f"STATUS_J{j + 1}"] = status[j]
            sig[f"Q_J{j + 1}"] = (self.q if q is None else q)[j]
            sig[f"QD_J{j + 1}"] = 0.0
            sig[f"TAU_J{j + 1}"] = 0.0
        self.send("JOINT_STATE", **sig)

    def _wrench(self, k: int, rep: dict):
        # the tool's weight along the sensor's axes is not modelled: the firmware re-zeroes at start (--rezero)
        self.send("WRENCH", WRENCH_CYCLE=k & 0xFF, FT_STATUS=rep.get("ft_status", FT_VALID),
                  FX=0.0, FY=0.0, FZ=0.0, TX=0.0, TY=0.0, TZ=0.0)

    def period(self, k: int, rep: dict, timeout_s: float = 20.0) -> Period:
        estop, fault = int(rep.get("estop", 0)), int(rep.get("fault", 0))
        if estop != self.last["estop"]:  # event frames first: the firmware knows them before it computes k
            self.send("ESTOP_ROBOT", ESTOP_ACTIVE=estop, ESTOP_REASON=1 if estop else 0)
        if fault != self.last["fault"]:
            self.send("FAULT_ROBOT", FAULT_CODE=(fault & -fault).bit_length() if fault else 0, FAULT_JOINT=0,
                      FAULT_ACTIVE=fault)
        self.last = {"estop": estop, "fault": fault}
        sync = lambda: self.send("SYNC", SYNC_CYCLE=k, SYNC_MODE=1)  # noqa: E731
        if rep.get("order", "sync_first") == "sync_first":
            sync()
        time.sleep(rep.get("feedback_delay_s", 0.0))
        if rep.get("stale_state"):
            old = self.periods[k - rep["stale_state"]]
            self._state(old.k, {}, q=old.q)
        self._state(k, rep)
        self._wrench(k, rep)
        if rep.get("order", "sync_first") != "sync_first":
            sync()
        if k % 100 == 0 and rep.get("heartbeat", True):
            self.send("HEARTBEAT_ROBOT", NODE_STATE=4 if fault else (3 if estop else 2), UPTIME_MS=k)
        p = Period(k, list(self.q), -1, [], [], bool(estop or fault), [])
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            msg = self.bus.recv(max(0.0, deadline - time.monotonic()))
            if msg is None:
                break
            cls, name, sig = self.rx.decode(msg.arbitration_id, bytes(msg.data), msg.is_fd)
            if sig is None:
                continue
            if name == "JOINT_CMD" and sig["CMD_CYCLE"] == (k & 0xFF):
                p.cmd_mode = int(sig["CMD_MODE"])
                p.q_cmd = [sig[f"Q_CMD_J{j + 1}"] for j in range(7)]
                break
            p.fw_frames.append((name, sig))
        # The robot applies the command unless it is stopped; HOLD keeps the arm where it is.
        if not p.stopped and p.cmd_mode == CMD_POSITION:
            self.applied = list(p.q_cmd)
        elif not p.stopped and p.cmd_mode in (CMD_HOLD, CMD_DISABLED):
            self.applied = list(self.q)
        p.applied = list(self.applied)
        self.q = list(self.applied)  # ideal servo, frozen while stopped
        self.periods.append(p)
        return p

    def close(self):
        self.bus.shutdown()


def sine_chunk(seq: int, k: int, amp: float = 0.2, freq_hz: float = 0.5, frames: int = 30,
               t_us: int | None = None) -> chunk_t:
    """A chunk observed at cycle k: every joint on a sine about HOME (amp [rad], freq [Hz]), frames 33.3 ms apart;
    stamped k ms (lockstep) or `t_us` (real time: the firmware's clock, CLOCK_MONOTONIC)."""
    m = chunk_t()
    m.utime = m.obs_utime = k * 1000 if t_us is None else t_us
    m.seq, m.obs_cycle, m.arm = seq, k, 0
    m.frame_period_us, m.num_frames, m.num_joints = 33333, frames, 7
    t0 = k * 1e-3
    m.q_target = [[HOME[j] + amp * math.sin(2 * math.pi * freq_hz * (t0 + i * 0.033333)) for j in range(7)]
                  for i in range(frames)]
    m.wrench_d = [[0.0] * 6 for _ in range(frames)]
    m.gripper = [0.0] * frames  # the eraser has no gripper: the column stays closed
    m.p_contact = 0.0
    m.model_id = "robot_peer"
    return m


class FirmwareUnderTest:
    """tao_firmware in lockstep on its own udp bus, recording every cycle (telemetry at 1 kHz). Wall-clock
    bounds are generous (10 s): a loaded machine's stalls must not end the run; the peer is the clock."""

    def __init__(self, tmp_path, bus_spec: str, fw_args: tuple = ()):
        self.log = os.path.join(str(tmp_path), "firmware.lcmlog")
        self.p = subprocess.Popen([FIRMWARE, "--config", CONFIG, "--can", bus_spec, "--lockstep", "--no-sync-policy",
                                   "--quiet", "--telemetry-decimation", "1", "--log", self.log,
                                   "--sync-timeout-ms", "10000", "--feedback-timeout-ms", "10000", *fw_args],
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.lc = lcm.LCM(LCM_URL)
        time.sleep(0.5)  # listening before the first SYNC

    def publish(self, m: chunk_t):
        self.lc.publish("TAO_CHUNK_RIGHT", m.encode())

    def operator(self, command: int, seq: int):
        m = operator_t()
        m.utime, m.seq, m.arm, m.command, m.who = seq, seq, 0, command, "robot_peer"
        self.lc.publish("TAO_OPERATOR_RIGHT", m.encode())

    def stop(self) -> str:
        self.p.terminate()
        out, _ = self.p.communicate(timeout=30)
        return out


def drive(tmp_path, bus_spec: str, cycles: int, script, chunk_every: int = 200, clear_at: int | None = None,
          fw_args: tuple = ()):
    """Run the firmware (its flags + `fw_args`) against the peer for `cycles` periods; a sine chunk every
    `chunk_every` periods (first at k = 20); an operator CLEAR_FAULT (LCM) before period `clear_at`. Returns
    (peer, firmware log path, output)."""
    fw = FirmwareUnderTest(tmp_path, bus_spec, fw_args)
    peer = RobotPeer(bus_spec)
    seq = 0
    try:
        for k in range(cycles):
            if k >= 20 and (k - 20) % chunk_every == 0:
                seq += 1
                fw.publish(sine_chunk(seq, k))
                time.sleep(0.02)  # the io thread takes it in before the next period (lockstep: time stands still)
            if k == clear_at:
                fw.operator(operator_t.CLEAR_FAULT, seq=k)
                time.sleep(0.02)
            p = peer.period(k, script(k))
            assert p.cmd_mode >= 0, f"no JOINT_CMD for period {k}"
    finally:
        peer.close()
        out = fw.stop()
    return peer, fw.log, out


def drive_realtime(tmp_path, bus_spec: str, periods: int, sync_gap: tuple[int, int] = (0, 0),
                   silences: tuple = (), chunk_every: int | None = None, amp: float = 0.2, freq_hz: float = 0.5,
                   frames: int = 30):
    """Real time: the peer on its own 1 kHz clock (absolute deadlines, CLOCK_MONOTONIC, the firmware's clock too),
    SYNC left out for the periods in [sync_gap[0], sync_gap[1]) while JOINT_STATE, WRENCH and the heartbeat go on;
    nothing at all sent in the periods of each [a, b) of `silences`; a sine chunk over LCM every `chunk_every`
    periods from period 100 (sine_chunk's `amp`, `freq_hz`, `frames`). The peer is the robot: at the start of period k it applies the newest
    JOINT_CMD that answered period k-1 (CMD_CYCLE), else it keeps the setpoint it applied (a command that came
    late or for another period is dropped). Returns (CLOCK_MONOTONIC [us] of the last SYNC sent before the gap,
    firmware log path, firmware output, the setpoint applied in each period [periods x 7], every POSITION
    command the firmware sent, late or not, keyed by the period it answered (CMD_CYCLE unwrapped to the newest
    period before it arrived): what the firmware decided, free of this peer's own lateness; and the peer's clock:
    {"t0_us": CLOCK_MONOTONIC [us] of period 0's deadline (period k's is k ms later; the firmware's telemetry t
    is on the same clock), "late_ms": how late the peer started each period against its deadline [ms]})."""
    log = os.path.join(str(tmp_path), "firmware.lcmlog")
    fw = subprocess.Popen([FIRMWARE, "--config", CONFIG, "--can", bus_spec, "--realtime", "--rt-priority", "0",
                           "--quiet", "--telemetry-decimation", "1", "--log", log],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    peer = RobotPeer(bus_spec)
    lc = lcm.LCM(LCM_URL) if chunk_every else None
    last_sync_us = None
    applied = [list(HOME)]
    sent: dict[int, list[float]] = {}
    late_ms = np.zeros(periods)
    # A real-time peer must not stall: a full collection of the cyclic GC walks every object of this process, and
    # after the suite's training and dataset tests that takes several ms. One that fell into a 7-period silence
    # stretched it past the firmware's 10-cycle SYNC watchdog (the same silence failed every full-suite run).
    gc.collect()
    gc.disable()
    try:
        time.sleep(0.5)
        t0 = time.monotonic_ns()
        for k in range(periods):
            wait = (t0 + k * 1_000_000 - time.monotonic_ns()) / 1e9
            if wait > 0:
                time.sleep(wait)
            late_ms[k] = (time.monotonic_ns() - (t0 + k * 1_000_000)) / 1e6
            answer = None  # what the firmware sent during period k-1 that answers it
            while (msg := peer.bus.recv(0.0)) is not None:
                _, name, sig = peer.rx.decode(msg.arbitration_id, bytes(msg.data), msg.is_fd)
                if name != "JOINT_CMD" or not sig or k == 0:
                    continue
                q_cmd = [sig[f"Q_CMD_J{j + 1}"] for j in range(7)] if sig["CMD_MODE"] == CMD_POSITION else None
                answered = (k - 1) - (((k - 1) - sig["CMD_CYCLE"]) & 0xFF)
                if q_cmd is not None:
                    sent.setdefault(answered, q_cmd)
                if answered == k - 1:
                    answer = q_cmd
            if k > 0:
                applied.append(answer if answer is not None else applied[-1])
            peer.q = list(applied[-1])  # ideal servo
            if chunk_every and k >= 100 and (k - 100) % chunk_every == 0:
                lc.publish("TAO_CHUNK_RIGHT", sine_chunk(k // chunk_every + 1, k, amp, freq_hz, frames,
                                                         t_us=time.monotonic_ns() // 1000).encode())
            if any(a <= k < b for a, b in silences):
                continue
            if not sync_gap[0] <= k < sync_gap[1]:
                peer.send("SYNC", SYNC_CYCLE=k, SYNC_MODE=0)
                if k < sync_gap[0]:
                    last_sync_us = time.monotonic_ns() // 1000
            peer._state(k, {})
            peer._wrench(k, {})
            if k % 100 == 0:
                peer.send("HEARTBEAT_ROBOT", NODE_STATE=2, UPTIME_MS=k)
    finally:
        gc.enable()
        peer.close()
        fw.terminate()
        out, _ = fw.communicate(timeout=30)
    return last_sync_us, log, out, np.array(applied), sent, {"t0_us": t0 // 1000, "late_ms": late_ms}
