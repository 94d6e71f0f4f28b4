#!/usr/bin/env python3
"""Admittance and gate tuning against the emulator through the firmware (taohil.tuning): step | sweep | autotune.
`--help` lists the experiments, metrics and options."""
import sys

from taohil.tuning import main

if __name__ == "__main__":
    sys.exit(main())
