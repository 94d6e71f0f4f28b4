"""Deterministic replay of a firmware run: the core is run offline from the record log and every output is
compared bit for bit with what the firmware produced (tao_replay, the same core and input assembly as the
firmware); the first divergence is reported as cycle, field, both values. Front end: tools/replay.py.

    tools/replay.py LOG                 replay one log (exit 0 bit-exact, 3 divergence, 1 unusable)
    tools/replay.py --compare A B       two runs' record logs, entry by entry (lockstep determinism)
"""
from __future__ import annotations

import argparse
import os
import subprocess

from . import hil_log
from .env import build_dir


def replay_binary() -> str:
    return os.path.join(build_dir(), "firmware", "tao_replay")


def replay(log: str, quiet: bool = False) -> tuple[int, str]:
    exe = replay_binary()
    if not os.path.exists(exe):
        return 1, f"{exe} not built (cmake --build {build_dir()})"
    p = subprocess.run([exe, log] + (["--quiet"] if quiet else []), capture_output=True, text=True)
    return p.returncode, (p.stdout + p.stderr).strip()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("log", nargs="?")
    ap.add_argument("--compare", nargs=2, metavar=("A", "B"))
    a = ap.parse_args(argv)
    if a.compare:
        d = hil_log.first_difference(*a.compare)
        if d is None:
            n = hil_log.record_digest(a.compare[0])[1]
            print(f"identical: {n} record entries (inputs, chunks, outputs) and telemetry")
            return 0
        i, ch, field, va, vb = d
        print(f"DIFFERENT at entry {i} ({ch}): field {field}: {va!r} vs {vb!r}")
        return 3
    if not a.log:
        ap.error("LOG or --compare A B")
    rc, text = replay(a.log)
    print(text)
    return rc

