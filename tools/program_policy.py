#!/usr/bin/env python3
"""Program chunk source (host_policy.runtime.program): plays joint-space segments with a desired wrench and a
contact probability over LCM, for the calibration and tuning tools. `--help` lists the options."""
import sys

from host_policy.runtime.program import main

if __name__ == "__main__":
    sys.exit(main())
