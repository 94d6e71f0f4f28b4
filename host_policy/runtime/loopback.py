"""A policy node on a test bench: starts the node process and publishes what the firmware and the emulator would
send it (1 kHz telemetry batches up to the cycle, the three cameras' frames of the cycle, then the state), and
collects what it answers (TAO_CHUNK_<ARM>, TAO_POLICY_EVENT). Used by the node's input tests
(tests/hil/test_policy_node_inputs.py) and its latency bench (host_policy/bench/bench_node.py). Inside a
network namespace only (scripts/netns.sh), like everything on LCM.
"""
from __future__ import annotations

import queue
import subprocess
import sys
import threading
import time

import lcm
import numpy as np

from tao import chunk_t, event_t, state_t, telemetry_batch_t, telemetry_t
from taohil import camera
from taohil.env import LCM_URL, ROOT

Q_START = (0.0, -0.6, 0.0, -1.2, 0.0, 0.5, 0.0)  # [rad] a pose of the G1 arm inside its limits


class NodeBench:
    """One policy node process (right arm) and its LCM traffic."""

    def __init__(self, weights: str, *node_args: str, image_hw=(96, 96), seed: int = 5,
                 instruction: str = "press the pump head", start_timeout_s: float = 120.0):
        self.lc = lcm.LCM(LCM_URL)
        self.chunks: queue.Queue = queue.Queue()
        self.events: queue.Queue = queue.Queue()
        self.lc.subscribe("TAO_CHUNK_RIGHT", lambda c, d: self.chunks.put((time.perf_counter(), chunk_t.decode(d))))
        self.lc.subscribe("TAO_POLICY_EVENT", lambda c, d: self.events.put((time.perf_counter(), event_t.decode(d))))
        self._stop = False
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()
        self.p = subprocess.Popen([sys.executable, "-m", "host_policy.runtime.policy_node", "--weights", weights,
                                   "--seed", str(seed), "--instruction", instruction, *node_args],
                                  cwd=str(ROOT), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.lines: list[str] = []
        t_end = time.monotonic() + start_timeout_s
        while time.monotonic() < t_end:
            line = self.p.stdout.readline()
            self.lines.append(line)
            if "listening on" in line or not line:
                break
        if "listening on" not in self.lines[-1]:
            self.close()
            raise RuntimeError("policy node did not start:\n" + "".join(self.lines))
        self.image_hw = image_hw
        self.next_tel = 0  # first telemetry cycle not yet sent
        self.tel_seq = self.state_seq = 0
        self.rng = np.random.default_rng(0)

    def _spin(self):
        while not self._stop:
            self.lc.handle_timeout(5)

    def close(self) -> str:
        """Stop the node (SIGTERM: its exit summary) and return everything it printed."""
        self._stop = True
        if self.p.poll() is None:
            self.p.terminate()
        self.lines.append(self.p.communicate(timeout=30)[0] or "")
        return "".join(self.lines)

    # -- traffic ------------------------------------------------------------------------------------------
    def telemetry(self, upto: int, nan_at: int | None = None, skip: range = range(0)) -> None:
        """Batches of 10 samples up to cycle `upto` (cut there, as the firmware cuts before a state)."""
        while self.next_tel <= upto:
            cycles = [c for c in range(self.next_tel, min(self.next_tel + 10, upto + 1)) if c not in skip]
            self.next_tel = min(self.next_tel + 10, upto + 1)
            if not cycles:
                continue
            b = telemetry_batch_t()
            b.samples = []
            for c in cycles:
                m = telemetry_t()
                m.utime, m.seq, m.cycle, m.arm, m.num_joints = c * 1000, self.tel_seq, c, 0, 7
                m.q = m.qd = m.q_pos = m.q_cmd = [0.0] * 7
                m.wrench_ext = [0.1, -0.2, float("nan") if c == nan_at else 3.0 + 0.01 * (c % 7), 0.0, 0.01, 0.0]
                m.wrench_d = m.wrench_raw = [0.0] * 6
                self.tel_seq += 1
                b.samples.append(m)
            b.utime, b.seq, b.arm, b.num_samples = b.samples[-1].utime, self.tel_seq, 0, len(b.samples)
            self.lc.publish("TAO_TELEMETRY_RIGHT", b.encode())

    def images(self, cycle: int, cameras=tuple(camera.CHANNELS)) -> None:
        for name in cameras:
            rgb = self.rng.integers(0, 256, (*self.image_hw, 3), dtype=np.uint8)
            self.lc.publish(camera.CHANNELS[name], camera.encode(name, rgb, cycle, cycle * 1000).encode())

    def state(self, cycle: int, request: int = 1, wrench_z: float = 3.0) -> float:
        """Publish the state of `cycle`; returns when (time.perf_counter) it went out."""
        s = state_t()
        s.utime, s.seq, s.cycle, s.arm, s.num_joints = cycle * 1000, self.state_seq, cycle, 0, 7
        s.q = list(Q_START)
        s.qd = s.q_cmd = [0.0] * 7
        s.wrench_ext = [0.1, -0.2, wrench_z, 0.0, 0.01, 0.0]
        s.p_tool, s.R_tool = [0.3, -0.2, 0.5], [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0]
        s.mode, s.chunk_seq, s.chunk_request = 2, -1, request
        self.state_seq += 1
        t = time.perf_counter()
        self.lc.publish("TAO_STATE_RIGHT", s.encode())
        return t

    def step(self, cycle: int, cameras=tuple(camera.CHANNELS), nan_at: int | None = None, skip: range = range(0),
             **state_kw) -> float:
        """One observation in the order the firmware and the emulator send it: the telemetry up to the cycle,
        the images of the cycle, then the state. Returns the state's publish time."""
        self.telemetry(cycle, nan_at=nan_at, skip=skip)
        self.images(cycle, cameras)
        return self.state(cycle, **state_kw)

    def answer(self, timeout_s: float = 10.0):
        """('chunk', t, chunk_t) or ('event', t, event_t), whichever comes first; (None, None, None) on timeout."""
        t_end = time.monotonic() + timeout_s
        while time.monotonic() < t_end:
            for kind, q in (("chunk", self.chunks), ("event", self.events)):
                try:
                    t, m = q.get(timeout=0.005)
                    return kind, t, m
                except queue.Empty:
                    pass
        return None, None, None
