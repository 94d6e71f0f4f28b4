#!/usr/bin/env python3
"""PNG plots of a firmware log (taohil.plots): measured vs desired wrench with the contact gate shaded, and the
joint commands around the contact transitions.

    tools/plots.py LOG [--out DIR]
"""
import sys

from taohil.plots import main

if __name__ == "__main__":
    sys.exit(main())
