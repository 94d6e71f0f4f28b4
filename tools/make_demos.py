#!/usr/bin/env python3
"""Demonstrations recorded through the whole HIL stack into LeRobot datasets (taohil.demos; `make demos`).

    tools/make_demos.py                                   the default set of config/demos.toml into out/demos
    tools/make_demos.py --tasks pump --episodes 4 --out /tmp/demos
    tools/make_demos.py --help                            every option (workers, a Ray cluster, resume)
"""
import sys

from taohil.demos import main

if __name__ == "__main__":
    sys.exit(main())
