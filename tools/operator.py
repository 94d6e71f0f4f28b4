#!/usr/bin/env python3
"""An operator's command to a running firmware (LCM tao.operator_t on TAO_OPERATOR_<ARM>; run it in the firmware's
network namespace, e.g. scripts/netns.sh when the episode runs there).

    tools/operator.py clear-fault            # FAULT -> HOLD once the cause is gone (the firmware logs it)
    tools/operator.py rezero --arm left      # re-capture the F/T bias (refused in contact)
The firmware checks each command (arm, bits, seq increasing), logs it as an event and delivers it once; seq is
the wall clock in microseconds, so commands sent one after the other are in order.
"""
from __future__ import annotations

import argparse
import getpass
import time

import lcm

from tao import operator_t
from taohil.env import LCM_URL

COMMANDS = {"clear-fault": operator_t.CLEAR_FAULT, "rezero": operator_t.REZERO}


def message(command: str, arm: str = "right", who: str | None = None, seq: int | None = None) -> operator_t:
    m = operator_t()
    m.utime = time.time_ns() // 1000
    m.seq = m.utime if seq is None else seq
    m.arm = 0 if arm == "right" else 1
    m.command = COMMANDS[command]
    m.who = (who or getpass.getuser())[:63]
    return m


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("command", choices=sorted(COMMANDS))
    ap.add_argument("--arm", choices=("right", "left"), default="right")
    ap.add_argument("--who", default=None, help="name for the log (default: the user)")
    ap.add_argument("--lcm", default=LCM_URL)
    a = ap.parse_args(argv)
    m = message(a.command, a.arm, a.who)
    lcm.LCM(a.lcm).publish(f"TAO_OPERATOR_{a.arm.upper()}", m.encode())
    print(f"sent {a.command} to the {a.arm} arm (seq {m.seq})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
