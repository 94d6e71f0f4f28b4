#!/usr/bin/env python3
"""candump for the project's buses (udp, socketcan or auto): print every frame, optionally decoded with the DBC
and classified by the E2E receiver (ok / corrupted / repeated / skipped / out_of_order / ...).

    tools/can_dump.py udp:vcan0                 # candump -L style: (time) vcan0 101##1AABB...
    tools/can_dump.py vcan0 --decode -n 10      # + message name, E2E class and physical signals
Run it inside the same network namespace as the nodes (scripts/netns.sh) for the udp bus.
"""
from __future__ import annotations

import argparse
import sys

import taocan


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bus", help="bus spec: udp:vcan0, socketcan:vcan0, auto:vcan0 or vcan0")
    ap.add_argument("-n", "--count", type=int, default=0, help="stop after this many frames (0 = forever)")
    ap.add_argument("-t", "--timeout", type=float, default=0.0, help="stop after this many seconds idle (0 = never)")
    ap.add_argument("--decode", action="store_true", help="decode with the DBC and classify (E2E)")
    a = ap.parse_args(argv)
    bus, chosen = taocan.open_bus(a.bus)
    print(f"# listening on {chosen}", file=sys.stderr)
    rx = taocan.E2eRx()
    seen = 0
    try:
        while a.count == 0 or seen < a.count:
            msg = bus.recv(timeout=a.timeout or None)
            if msg is None:
                break
            seen += 1
            line = f"({msg.timestamp:.6f}) {taocan.to_candump(msg, bus_name(chosen))}"
            if a.decode:
                cls, name, sig = rx.decode(msg.arbitration_id | (0x80000000 if msg.is_extended_id else 0),
                                           bytes(msg.data), msg.is_fd)
                line += f"  {cls} {name or '-'}"
                if sig:
                    line += " " + " ".join(f"{k}={v:g}" for k, v in sig.items() if not k.startswith("E2E_"))
            print(line, flush=True)
    except KeyboardInterrupt:
        pass
    finally:
        bus.shutdown()
    if a.decode:
        print(f"# counts {rx.counts} lost {rx.lost}", file=sys.stderr)
    return 0


def bus_name(chosen: str) -> str:
    return chosen.split(":", 1)[1].split("@", 1)[0]


if __name__ == "__main__":
    sys.exit(main())
