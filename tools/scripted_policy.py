#!/usr/bin/env python3
"""Scripted chunk source (host_policy.runtime.scripted): approach a compliant surface, press with a desired
force profile, retreat; over LCM, like the learned policy. `--help` lists the options."""
import sys

from host_policy.runtime.scripted import main

if __name__ == "__main__":
    sys.exit(main())
