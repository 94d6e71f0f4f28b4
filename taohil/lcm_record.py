"""All-channel LCM recorder: writes every message of the run to an LCM log (the runner's all.lcmlog), like
lcm-logger, but discards nothing when it falls behind.

lcm-logger subscribes with LCM's default queue of 30 received-but-unhandled messages and silently discards
beyond it; in lockstep at ~10x real time that is ~15 ms of a descheduled logger. On the shared 2-core machine
(load ~10) it lost bursts of TAO_SIM_TRUTH in about one recorded episode of four, with no socket buffer errors
in the namespace (/proc/net/snmp). Here the subscription's queue is unbounded and the socket buffer 4 MiB.

    python -m taohil.lcm_record OUT.lcmlog            until SIGTERM/SIGINT; then drains what is queued
"""
from __future__ import annotations

import argparse
import signal
import sys
import time

import lcm

from .env import LCM_URL

RCVBUF = 4 << 20  # the socket receive buffer [bytes] (capped by net.core.rmem_max)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", help="the LCM log to write (overwritten)")
    ap.add_argument("--url", default=f"{LCM_URL}&recv_buf_size={RCVBUF}")
    a = ap.parse_args(argv)
    stop = [False]
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.__setitem__(0, True))
    log = lcm.EventLog(a.out, "w", overwrite=True)
    lc = lcm.LCM(a.url)
    count = [0]

    def on_message(channel, data):
        log.write_event(time.time_ns() // 1000, channel, data)
        count[0] += 1

    lc.subscribe(".*", on_message).set_queue_capacity(0)  # 0: no limit
    print(f"[lcm_record] recording every channel to {a.out}", flush=True)
    while not stop[0]:
        lc.handle_timeout(50)
    while lc.handle_timeout(0) > 0:  # what arrived before the signal
        pass
    log.close()
    print(f"[lcm_record] {count[0]} messages", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
