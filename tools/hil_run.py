#!/usr/bin/env python3
"""One HIL episode (taohil.episode): the ODE emulator, the firmware and the scripted chunk source, wired by CAN FD
and LCM inside a private network namespace; logs, summary and plots into --out (`make run`).

    tools/hil_run.py                       the embedded default: lockstep, udp bus, scripted press episode
    tools/hil_run.py --realtime            firmware and emulator on their own 1 kHz clocks
    tools/hil_run.py --help                every option (two arms, seeds, fault injection)
"""
import sys

from taohil.episode import main

if __name__ == "__main__":
    sys.exit(main())
