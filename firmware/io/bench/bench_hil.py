#!/usr/bin/env python3
"""HIL benchmarks (make bench; runs inside scripts/netns.sh):

1. Lockstep real-time factor, one arm and two arms: simulated seconds per wall second of the whole loop
   (emulator physics + CAN FD over the udp bus + firmware core step + record log + synchronous policy).
   Target: >= 10x real time for one arm.
2. A 60 s real-time episode (emulator and firmware on their own 1 kHz clocks; SCHED_FIFO + mlockall where
   permitted, i.e. as root, see scripts/netns.sh): the firmware's wake-up lateness p50/p99/p99.9/max and missed
   cycles (target: 0 in 60 s), the emulator's deadline misses, and the LCM chunk latency, policy publish ->
   core consumption (the chunk's utime is the policy's CLOCK_MONOTONIC publish time; the consuming cycle's core
   time is the firmware's CLOCK_MONOTONIC deadline).
The bare real-time loop (no sockets, no other processes) is bench_io_rt (build/<dir>/bench/).
"""
import os
import subprocess
import sys
import tempfile
import time

import lcm
import numpy as np

from tao import telemetry_batch_t
from taohil import hil_log
from taohil.env import ROOT

SECONDS = float(os.environ.get("TAO_BENCH_HIL_SECONDS", "10"))
RT_SECONDS = float(os.environ.get("TAO_BENCH_RT_SECONDS", "60"))


def episode(out, *args):
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "hil_run.py"), "--out", out, *args],
                       capture_output=True, text=True)
    wall = time.monotonic() - t0
    if p.returncode != 0:
        print(p.stdout[-2000:], p.stderr[-2000:])
    return p.returncode, wall


def rtf(out, extra):
    """Simulated time over the wall time in which it passed: the telemetry's firmware time against the
    receive timestamps lcm-logger put on the same messages (process start-up is not counted)."""
    rc, _ = episode(out, "--duration", str(SECONDS), *extra)
    if rc != 0:
        return None
    sim, wall = [], []
    for ev in lcm.EventLog(os.path.join(out, "all.lcmlog"), "r"):
        if ev.channel.startswith("TAO_TELEMETRY_"):
            wall.append(ev.timestamp)
            sim.append(telemetry_batch_t.decode(ev.data).utime)  # its last sample's firmware time
    if len(sim) < 2:
        return None
    return (sim[-1] - sim[0]) * 1e-6, (wall[-1] - wall[0]) * 1e-6


def pct(a, q):
    return float(np.percentile(a, q))


def main():
    print(f"=== lockstep real-time factor ({SECONDS:.0f} s simulated; emulator + CAN + firmware + record + sync policy;"
          " process start-up not counted)")
    with tempfile.TemporaryDirectory() as d:
        r = rtf(os.path.join(d, "one"), [])
        if r:
            sim_s, wall = r
            print(f"one arm:  {sim_s:.2f} s simulated in {wall:.2f} s wall -> {sim_s / wall:.1f}x real time "
                  f"(target >= 10x: {'met' if sim_s / wall >= 10 else 'NOT met'})")
        else:
            print("one arm: episode failed")
    with tempfile.TemporaryDirectory() as d:
        r = rtf(os.path.join(d, "two"), ["--arms", "both"])
        if r:
            sim_s, wall = r
            print(f"two arms: {sim_s:.2f} s simulated in {wall:.2f} s wall -> {sim_s / wall:.1f}x real time "
                  "(one emulator per arm, each on its own bus)")
        else:
            print("two arms: episode failed")

    print(f"=== real-time episode, {RT_SECONDS:.0f} s: firmware wake-up lateness, missed cycles, LCM chunk latency")
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "rt")
        rc, _ = episode(out, "--realtime", "--duration", str(RT_SECONDS))
        with open(os.path.join(out, "sim.out")) as f:
            sim_line = [ln.strip() for ln in f if "episode ended" in ln or "deadline misses" in ln]
        log = hil_log.read(os.path.join(out, "firmware.lcmlog"))
        lat = np.array([c.utime - c.chunk.utime for c in log.chunks], dtype=float)
        rx = np.array([c.rx_utime - c.chunk.utime for c in log.chunks], dtype=float)
        if len(lat):
            print(f"publish -> consumption [us]: p50 {pct(lat, 50):.0f}  p99 {pct(lat, 99):.0f}  "
                  f"p99.9 {pct(lat, 99.9):.0f}  max {lat.max():.0f}   ({len(lat)} chunks)")
            print(f"publish -> LCM thread  [us]: p50 {pct(rx, 50):.0f}  p99 {pct(rx, 99):.0f}  "
                  f"p99.9 {pct(rx, 99.9):.0f}  max {rx.max():.0f}")
        else:
            print("no chunks consumed (episode rc %d)" % rc)
        tel = log.telemetry.get("RIGHT")
        if tel is not None and len(tel.wake_late_ns):
            late = tel.wake_late_ns / 1e3
            print(f"firmware wake-up lateness [us]: p50 {pct(late, 50):.1f}  p99 {pct(late, 99):.1f}"
                  f"  p99.9 {pct(late, 99.9):.1f}  max {late.max():.1f}")
        if log.stats:
            s = log.stats[-1]
            cycles = len(tel.cycle) if tel is not None else 0
            print(f"firmware: missed cycles {s.missed_cycles} in {cycles} (target 0: "
                  f"{'met' if s.missed_cycles == 0 else 'NOT met'}), overruns {s.overruns}, "
                  f"SCHED_FIFO {bool(s.sched_fifo)}, mlockall {bool(s.mlocked)}")
        if sim_line:
            print("emulator:", sim_line[-1])


if __name__ == "__main__":
    main()
