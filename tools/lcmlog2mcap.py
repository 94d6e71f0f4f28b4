#!/usr/bin/env python3
"""Any run's LCM log -> MCAP with Foxglove's schemas (taohil.lcm_mcap): joint states, wrenches, poses as
transforms, events as logs, camera images where present. `--help` lists the options."""
import sys

from taohil.lcm_mcap import main

if __name__ == "__main__":
    sys.exit(main())
