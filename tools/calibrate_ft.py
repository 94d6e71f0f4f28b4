#!/usr/bin/env python3
"""Wrist F/T calibration (taohil.ftcalib): a pose set in lockstep HIL, the 10 parameters of the tool and the
sensor by least squares, written into a config the firmware's loader accepts. `--help` lists the options."""
import sys

from taohil.ftcalib import main

if __name__ == "__main__":
    sys.exit(main())
