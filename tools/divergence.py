#!/usr/bin/env python3
"""Where a trained policy parts from the task's expert (taohil.divergence): both on the same evaluation seeds,
compared in the tool's space; divergence.md / .json into --out.

    tools/divergence.py --weights weights/tao_force.taow --tasks pump peel --trials 3
"""
import sys

from taohil.divergence import main

if __name__ == "__main__":
    sys.exit(main())
