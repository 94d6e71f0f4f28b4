"""Reading a firmware log (tao_firmware --log, an LCM event log) into numpy arrays, and the episode metrics.

Used by the runner's summary, the plots and the HIL tests. Channels: TAO_TELEMETRY_<ARM> (1 kHz samples in
telemetry_batch_t messages), TAO_STATE_<ARM>,
TAO_EVENT, TAO_IO_STATS, TAO_REC_* (record, see lcmtypes/tao_rec_*.lcm).
"""
from __future__ import annotations

import collections
import dataclasses
import hashlib

import lcm
import numpy as np

from tao import (event_t, io_stats_t, io_stats_v0_t, rec_chunk_t, rec_chunk_v0_t, rec_gains_t, rec_input_t,
                 rec_input_v0_t, rec_output_t, state_t, telemetry_batch_t)

ARMS = {0: "RIGHT", 1: "LEFT"}
# Words of the firmware's lockstep watchdog events (WARN, fired by the wall clock): the chunk the policy did not
# answer in time (io_cycle.c), the feedback that did not follow its SYNC in time (IO_LOCKSTEP_FEEDBACK_TEXT,
# tao/io_loop.h). From the cycle one fired, a lockstep run is no function of its inputs.
# The firmware's lockstep watchdog events, by their words (firmware/io/include/tao/io_loop.h: IO_LOCKSTEP_CHUNK_TEXT,
# IO_LOCKSTEP_FEEDBACK_TEXT; a test holds the two to each other).
LOCKSTEP_WATCHDOG_TEXTS = ("no chunk from the policy within --chunk-wait-ms", "the cycle ran on the previous feedback")
MODES = {0: "INIT", 1: "HOLD", 2: "RUN", 3: "FAULT"}


@dataclasses.dataclass
class Telemetry:
    cycle: np.ndarray       # (N,)
    t: np.ndarray           # (N,) firmware time [s]
    q: np.ndarray           # (N, 7) measured [rad]
    qd: np.ndarray          # (N, 7) measured [rad/s]
    q_pos: np.ndarray       # (N, 7) nominal reference [rad]
    q_cmd: np.ndarray       # (N, 7) command [rad]
    wrench_ext: np.ndarray  # (N, 6) compensated, controller frame [N, Nm]
    wrench_d: np.ndarray    # (N, 6) desired [N, Nm]
    wrench_raw: np.ndarray  # (N, 6) raw sensor frame [N, Nm]
    gate: np.ndarray        # (N,)
    mode: np.ndarray        # (N,)
    faults: np.ndarray      # (N,)
    step_ns: np.ndarray
    wake_late_ns: np.ndarray


@dataclasses.dataclass
class FirmwareLog:
    path: str
    telemetry: dict         # arm -> Telemetry
    events: list            # decoded event_t
    stats: list             # decoded io_stats_t
    chunks: list            # decoded rec_chunk_t
    states: dict            # arm -> list of state_t


def _decode_either(today, before, data: bytes):
    """A message of today's layout, or of the one before (lcmtypes/tao_rec_v0.lcm: an LCM fingerprint differs with
    the members, so an old log's messages decode only with the old type)."""
    try:
        return today.decode(data)
    except ValueError:
        return before.decode(data)


def decode_rec_chunk(data: bytes):
    """TAO_REC_CHUNK of any recorded layout: rec_chunk_t, or rec_chunk_v0_t (no gripper column)."""
    return _decode_either(rec_chunk_t, rec_chunk_v0_t, data)


def decode_io_stats(data: bytes):
    """TAO_IO_STATS of any recorded layout: io_stats_t, or io_stats_v0_t (before rej_repeat; no such member)."""
    return _decode_either(io_stats_t, io_stats_v0_t, data)


def decode_rec_input(data: bytes):
    """TAO_REC_INPUT of any recorded layout: rec_input_t, or rec_input_v0_t (no gripper feedback)."""
    return _decode_either(rec_input_t, rec_input_v0_t, data)


def read(path: str) -> FirmwareLog:
    tel = collections.defaultdict(list)
    states = collections.defaultdict(list)
    events, stats, chunks = [], [], []
    for ev in lcm.EventLog(path, "r"):
        ch = ev.channel
        if ch.startswith("TAO_TELEMETRY_"):
            tel[ch[len("TAO_TELEMETRY_"):]].extend(telemetry_batch_t.decode(ev.data).samples)
        elif ch.startswith("TAO_STATE_"):
            states[ch[len("TAO_STATE_"):]].append(state_t.decode(ev.data))
        elif ch == "TAO_EVENT":
            events.append(event_t.decode(ev.data))
        elif ch == "TAO_IO_STATS":
            stats.append(decode_io_stats(ev.data))
        elif ch == "TAO_REC_CHUNK":
            chunks.append(decode_rec_chunk(ev.data))
    out = {}
    for arm, msgs in tel.items():
        out[arm] = Telemetry(
            cycle=np.array([m.cycle for m in msgs]), t=np.array([m.utime for m in msgs]) * 1e-6,
            q=np.array([m.q for m in msgs]), qd=np.array([m.qd for m in msgs]), q_pos=np.array([m.q_pos for m in msgs]),
            q_cmd=np.array([m.q_cmd for m in msgs]), wrench_ext=np.array([m.wrench_ext for m in msgs]),
            wrench_d=np.array([m.wrench_d for m in msgs]), wrench_raw=np.array([m.wrench_raw for m in msgs]),
            gate=np.array([m.gate for m in msgs]), mode=np.array([m.mode for m in msgs]),
            faults=np.array([m.faults for m in msgs]), step_ns=np.array([m.step_ns for m in msgs]),
            wake_late_ns=np.array([m.wake_late_ns for m in msgs]))
    return FirmwareLog(path, out, events, stats, chunks, dict(states))


def record_digest(path: str) -> tuple[str, int]:
    """SHA-256 over every record entry (channel + payload, in order) and the entry count: two runs whose
    cores saw the same inputs at the same cycles and produced the same outputs have the same digest."""
    h = hashlib.sha256()
    n = 0
    for ev in lcm.EventLog(path, "r"):
        if ev.channel.startswith("TAO_REC_") and ev.channel != "TAO_REC_META":
            h.update(ev.channel.encode())
            h.update(ev.data)
            n += 1
    return h.hexdigest(), n


def _field_difference(ma, mb, prefix=""):
    """(field path, a, b) of the first field two decoded LCM messages differ in, nested structs included."""
    for f in ma.__slots__:
        va, vb = getattr(ma, f), getattr(mb, f)
        if hasattr(va, "__slots__"):
            d = _field_difference(va, vb, f"{prefix}{f}.")
        elif isinstance(va, list) and va and hasattr(va[0], "__slots__"):
            if len(va) != len(vb):
                return f"{prefix}{f}", len(va), len(vb)
            d = next((r for k, (x, y) in enumerate(zip(va, vb))
                      if (r := _field_difference(x, y, f"{prefix}{f}[{k}]."))), None)
        else:
            d = (f"{prefix}{f}", va, vb) if va != vb else None
        if d:
            return d
    return None


def first_difference(path_a: str, path_b: str, channels=("TAO_REC_INPUT", "TAO_REC_CHUNK", "TAO_REC_GAINS",
                                                          "TAO_REC_OUTPUT", "TAO_TELEMETRY_RIGHT",
                                                          "TAO_TELEMETRY_LEFT")):
    """None when both logs carry the same messages on `channels`; else (index, channel, field, a, b)."""
    def entries(p):
        return [(e.channel, e.data) for e in lcm.EventLog(p, "r") if e.channel in channels]
    ea, eb = entries(path_a), entries(path_b)
    decoders = {"TAO_REC_INPUT": decode_rec_input, "TAO_REC_CHUNK": decode_rec_chunk,
                "TAO_REC_GAINS": rec_gains_t.decode, "TAO_REC_OUTPUT": rec_output_t.decode,
                "TAO_TELEMETRY_RIGHT": telemetry_batch_t.decode, "TAO_TELEMETRY_LEFT": telemetry_batch_t.decode}
    for i, (a, b) in enumerate(zip(ea, eb)):
        if a == b:
            continue
        if a[0] != b[0]:
            return i, f"{a[0]} vs {b[0]}", "channel", None, None
        d = _field_difference(decoders[a[0]](a[1]), decoders[a[0]](b[1]))
        return (i, a[0]) + (d if d else ("?", None, None))
    if len(ea) != len(eb):
        return min(len(ea), len(eb)), "length", "entries", len(ea), len(eb)
    return None


def transitions(gate: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices where the gate turns on (0->1) and off (1->0)."""
    d = np.diff(gate.astype(int))
    return np.nonzero(d == 1)[0] + 1, np.nonzero(d == -1)[0] + 1


def hold_windows(t: np.ndarray, f_d: np.ndarray, gate: np.ndarray, min_len_s: float = 0.6, settle_s: float = 0.4):
    """Windows [i0, i1) where F_d is constant (a plateau of the profile), the gate is on, and at least
    min_len_s long; the first settle_s of each plateau is dropped (the admittance's transient)."""
    flat = np.concatenate([[False], np.abs(np.diff(f_d)) < 1e-9]) & (gate == 1) & (np.abs(f_d) > 0.5)
    out = []
    i, n = 0, len(t)
    while i < n:
        if not flat[i]:
            i += 1
            continue
        j = i
        while j < n and flat[j]:
            j += 1
        if t[j - 1] - t[i] >= min_len_s:
            k = np.searchsorted(t, t[i] + settle_s)
            if k < j:
                out.append((k, j))
        i = j
    return out


def episode_metrics(tel: Telemetry, qd_max: float, dt: float = 1e-3) -> dict:
    """Force tracking in the contact plateaus and command steps at contact entry/exit."""
    on, off = transitions(tel.gate)
    err = tel.wrench_ext[:, 2] - tel.wrench_d[:, 2]
    windows = hold_windows(tel.t, tel.wrench_d[:, 2], tel.gate)
    win_err = [err[a:b] for a, b in windows]
    step = np.abs(np.diff(tel.q_cmd, axis=0))  # (N-1, 7) per-cycle command step [rad]
    cmd_valid = (tel.mode[1:] != 0) & (tel.mode[:-1] != 0)  # INIT sends no command (q_cmd 0)
    def steps_near(idx, half=200):
        vals = [step[max(i - half, 0):min(i + half, len(step))].max() for i in idx]
        return float(max(vals)) if vals else 0.0
    return {
        "cycles": int(len(tel.t)),
        "duration_s": float(tel.t[-1] - tel.t[0]) if len(tel.t) else 0.0,
        "contact_entries": int(len(on)),
        "contact_exits": int(len(off)),
        "contact_s": float(np.sum(tel.gate) * dt),
        # the largest compensated wrist force over the episode (the pump's "excessive pressing force" failure)
        "force_peak_N": float(np.linalg.norm(tel.wrench_ext[:, :3], axis=1).max()) if len(tel.t) else 0.0,
        "plateaus": [(float(tel.t[a]), float(tel.t[b - 1]), float(np.mean(tel.wrench_d[a:b, 2]))) for a, b in windows],
        "force_err_max_N": float(max((np.max(np.abs(e)) for e in win_err), default=float("nan"))),
        "force_err_rms_N": float(np.sqrt(np.mean(np.concatenate(win_err) ** 2))) if win_err else float("nan"),
        "step_max_rad": float(step[cmd_valid].max()) if cmd_valid.any() else 0.0,
        "step_entry_rad": steps_near(on),
        "step_exit_rad": steps_near(off),
        "step_limit_rad": qd_max * dt,
        "faults_seen": int(np.bitwise_or.reduce(tel.faults)) if len(tel.faults) else 0,
        "modes_seen": sorted({MODES.get(int(m), str(m)) for m in np.unique(tel.mode)}),
    }
