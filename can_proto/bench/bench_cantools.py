"""cantools (Python) encode + E2E protect + E2E check + decode per frame, beside the C figures of
bench_can_codec; then the bus-load table of the DBC. Prints p50/p99/p99.9/max."""
import sys
import time

import numpy as np

import taocan
from taocan import busload

N = 5000


def bench(name: str, make):
    tx, rx = taocan.E2eTx(), taocan.E2eRx()
    s = np.empty(N)
    for i in range(N):
        t0 = time.perf_counter_ns()
        fid, data = tx.encode(name, make(i))
        cls, _, _ = rx.decode(fid, data)
        s[i] = (time.perf_counter_ns() - t0) / 1000.0
        assert cls == "ok"
    p = np.percentile(s, [50, 99, 99.9])
    print(f"cantools encode+E2E+decode {name:<12} p50 {p[0]:8.1f}  p99 {p[1]:8.1f}  p99.9 {p[2]:8.1f}  "
          f"max {s.max():8.1f} us/frame (n={N})")


def main() -> int:
    js = {"STATE_CYCLE": 0, **{f"{k}_J{j}": 0.1 for k in ("Q", "QD", "TAU") for j in range(1, 8)},
          **{f"STATUS_J{j}": 0 for j in range(1, 8)}}
    bench("JOINT_STATE", lambda i: js | {"STATE_CYCLE": i % 256})
    bench("JOINT_CMD", lambda i: {"CMD_CYCLE": i % 256, "CMD_MODE": 1, **{f"Q_CMD_J{j}": 0.2 for j in range(1, 8)}})
    bench("SYNC", lambda i: {"SYNC_CYCLE": i, "SYNC_MODE": 0})
    return busload.main([])


if __name__ == "__main__":
    sys.exit(main())
