#!/usr/bin/env python3
"""cansend for the project's buses (udp, socketcan or auto).

    tools/can_send.py udp:vcan0 101##1AABBCC...            # raw frame, cansend syntax (## = CAN FD, then flags)
    tools/can_send.py vcan0 --msg JOINT_CMD CMD_MODE=1 Q_CMD_J1=0.25   # encode with the DBC, stamp counter + CRC
    tools/can_send.py vcan0 --msg SYNC SYNC_CYCLE=7 --repeat 5 --period 0.001
Unnamed signals of --msg are 0. With --repeat the E2E counter advances per frame, like a real sender.
"""
from __future__ import annotations

import argparse
import sys
import time

import can

import taocan


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bus", help="bus spec: udp:vcan0, socketcan:vcan0, auto:vcan0 or vcan0")
    ap.add_argument("frame", nargs="?", help="raw frame in cansend syntax")
    ap.add_argument("--msg", nargs="+", metavar=("NAME", "SIG=VALUE"), help="a DBC message and signal values")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--period", type=float, default=0.0, help="seconds between repeats")
    ap.add_argument("--print", action="store_true", help="print each frame sent in cansend syntax")
    a = ap.parse_args(argv)
    if bool(a.frame) == bool(a.msg):
        ap.error("give either a raw frame or --msg")
    bus, chosen = taocan.open_bus(a.bus)
    tx = taocan.E2eTx()
    try:
        for _ in range(a.repeat):
            if a.msg:
                msg = load_named(a.msg)
                sig = {}
                for kv in a.msg[1:]:
                    k, _, v = kv.partition("=")
                    sig[k] = float(v)
                frame_id, data = tx.encode(a.msg[0], {s.name: 0 for s in msg.signals} | sig)
                m = can.Message(arbitration_id=frame_id, is_extended_id=False, is_fd=True, bitrate_switch=True, data=data)
            else:
                m = taocan.from_cansend(a.frame)
            bus.send(m)
            if a.print:
                print(taocan.to_candump(m, chosen.split(":", 1)[1].split("@", 1)[0]), flush=True)
            if a.period:
                time.sleep(a.period)
    finally:
        bus.shutdown()
    return 0


def load_named(spec):
    try:
        return taocan.load_db().get_message_by_name(spec[0])
    except KeyError:
        sys.exit(f"no message {spec[0]!r} in the DBC")


if __name__ == "__main__":
    sys.exit(main())
