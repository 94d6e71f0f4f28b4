#!/usr/bin/env python3
"""HIL benchmarks (make bench; runs inside scripts/netns.sh):

1. Lockstep real-time factor, one arm and two arms: simulated seconds per wall second of the whole loop
   (emulator physics + CAN FD over the udp bus + firmware core step + record log + synchronous policy),
   TAO_BENCH_HIL_REPEAT (3) episodes each, the median against the target (every run printed).
   Targets: >= 10x real time for one arm (issue 6) and for two arms (issue 21), cameras off (the loop they were
   set for); the same with the cameras on is printed beside them (their target, >= 5x, is bench_render's).
2. The LCM C<->C round trip (bench_lcm_rtt, run here, in the same netns, right before 3.): the anchor of 3.
3. A 60 s real-time episode (emulator and firmware on their own 1 kHz clocks; SCHED_FIFO + mlockall where
   permitted, i.e. as root, see scripts/netns.sh): the firmware's wake-up lateness p50/p99/p99.9/max and missed
   cycles (target: 0 in 60 s), the emulator's deadline misses, and the LCM chunk latency from the policy's
   publish (the chunk's utime: CLOCK_MONOTONIC, stamped after the prediction) to the firmware's LCM thread
   (rx_utime, stamped once the chunk is decoded and checked) and to the core (the consuming cycle's core time,
   the firmware's CLOCK_MONOTONIC deadline). Targets (issue 21): p99 <= 200 us to the LCM thread, p99 <= 1.2 ms
   to the core (the core takes a chunk at its next 1 kHz cycle: up to 1 ms on top).
The bare real-time loop (no sockets, no other processes) against cyclictest is bench_io_rt (build/<dir>/bench/).
Every figure is printed with the load average: on a shared machine the absolute numbers mean little.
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
REPEAT = int(os.environ.get("TAO_BENCH_HIL_REPEAT", "3"))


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


def load() -> str:
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


def met(ok: bool) -> str:
    return "MET" if ok else "NOT met"


def quantiles(a) -> str:
    return f"p50 {pct(a, 50):6.0f}  p99 {pct(a, 99):6.0f}  p99.9 {pct(a, 99.9):6.0f}  max {a.max():6.0f}"


def lockstep_rtf():
    print(f"=== lockstep real-time factor ({SECONDS:.0f} s simulated, {REPEAT} episodes each; emulator + CAN + firmware"
          " + record + sync policy; process start-up not counted). The targets are the loop's without cameras, as"
          " they were set (the cameras' own lockstep target is bench_render's, issue 14); with them for reference")
    for name, extra, target in (("one arm", ["--cameras", "off"], "issue 6"),
                                ("two arms", ["--cameras", "off", "--arms", "both"], "issue 21"),
                                ("one arm, 3 cameras", [], None), ("two arms, cameras", ["--arms", "both"], None)):
        runs = []
        for i in range(REPEAT):
            with tempfile.TemporaryDirectory() as d:
                r = rtf(os.path.join(d, "ep"), extra)
            if r:
                runs.append(r[0] / r[1])
        if not runs:
            print(f"{name}: episode failed")
            continue
        med = float(np.median(runs))
        print(f"{name + ':':9} {med:.1f}x real time (median; runs {', '.join(f'{x:.1f}' for x in runs)}; load {load()})"
              f"{'  one emulator per arm, each on its own bus' if '--arms' in extra else ''}"
              + (f" -> target >= 10x ({target}): {met(med >= 10)}" if target else ""))


def lcm_anchor():
    exe = os.path.join(os.environ.get("TAO_BUILD_DIR", os.path.join(ROOT, "build", "release")), "bench", "bench_lcm_rtt")
    if not os.path.exists(exe):
        print(f"(no {exe}: no LCM round-trip anchor)")
        return None
    p = subprocess.run([exe], capture_output=True, text=True, timeout=120)
    lines = p.stdout.splitlines()
    print("\n".join(ln for ln in lines if not ln.startswith("lcm_rtt_us")))
    row = next((ln.split()[1:] for ln in lines if ln.startswith("lcm_rtt_us")), None)
    return [float(v) for v in row] if row else None


def realtime_episode(anchor):
    print(f"=== real-time episode, {RT_SECONDS:.0f} s: firmware wake-up lateness, missed cycles, LCM chunk latency")
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "rt")
        rc, _ = episode(out, "--realtime", "--duration", str(RT_SECONDS))
        with open(os.path.join(out, "sim.out")) as f:
            sim_line = [ln.strip() for ln in f if "episode ended" in ln or "deadline misses" in ln]
        log = hil_log.read(os.path.join(out, "firmware.lcmlog"))
        lat = np.array([c.utime - c.chunk.utime for c in log.chunks], dtype=float)
        rx = np.array([c.rx_utime - c.chunk.utime for c in log.chunks], dtype=float)
        print(f"  load average {load()}")
        if len(lat):
            a = f"   (anchor, LCM C<->C round trip: p50 {anchor[0]:.0f}  p99 {anchor[1]:.0f})" if anchor else ""
            print(f"  publish -> LCM thread [us]:  {quantiles(rx)}   ({len(rx)} chunks){a}")
            print(f"  publish -> core       [us]:  {quantiles(lat)}")
            print(f"target: publish -> LCM thread p99 <= 200 us: {met(pct(rx, 99) <= 200)}; "
                  f"publish -> core p99 <= 1.2 ms: {met(pct(lat, 99) <= 1200)}")
            if anchor:
                # LCM's C udpm provider reads the socket on its own thread and wakes the handler through a pipe:
                # one way is two wake-ups, the anchor's round trip four. Half the round trip is LCM's one-way
                # floor on this machine, what the chunk's path (one way, plus the Python publish) compares with.
                floor = anchor[1] / 2
                print(f"  LCM's own one-way floor here (the anchor's round trip / 2): p99 {floor:.0f} us; "
                      f"publish -> LCM thread p99 = {pct(rx, 99) / floor:.2f}x that")
        else:
            print("no chunks consumed (episode rc %d)" % rc)
        tel = log.telemetry.get("RIGHT")
        if tel is not None and len(tel.wake_late_ns):
            late = tel.wake_late_ns / 1e3
            print(f"  firmware wake-up lateness [us]: p50 {pct(late, 50):.1f}  p99 {pct(late, 99):.1f}"
                  f"  p99.9 {pct(late, 99.9):.1f}  max {late.max():.1f}  (bare loop against cyclictest: bench_io_rt)")
        if log.stats:
            s = log.stats[-1]
            cycles = len(tel.cycle) if tel is not None else 0
            print(f"  firmware: missed cycles {s.missed_cycles} in {cycles} (target 0: "
                  f"{'met' if s.missed_cycles == 0 else 'NOT met'}), overruns {s.overruns}, "
                  f"SCHED_FIFO {bool(s.sched_fifo)}, mlockall {bool(s.mlocked)}")
        if sim_line:
            print("  emulator:", sim_line[-1])


def main():
    lockstep_rtf()
    print("=== LCM round trip (the anchor of the chunk latency below)")
    anchor = lcm_anchor()
    realtime_episode(anchor)


if __name__ == "__main__":
    main()
