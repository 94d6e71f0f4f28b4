#!/usr/bin/env python3
"""Deterministic replay of a firmware run (taohil.replay): the core re-run offline from the record log, every
output compared bit for bit; or two runs' record logs compared entry by entry.

    tools/replay.py LOG                 replay one log (exit 0 bit-exact, 3 divergence, 1 unusable)
    tools/replay.py --compare A B       two runs' record logs, entry by entry (lockstep determinism)
"""
import sys

from taohil.replay import main

if __name__ == "__main__":
    sys.exit(main())
