#!/usr/bin/env python3
"""The paper's Tables I-IV in emulation (taohil.evaluate; `make eval` runs a smoke, `make reproduce` everything).

    tools/eval.py all --weights weights/ --trials 30 --out results/
    tools/eval.py table3 --trials 2 --tasks pump wipe --out /tmp/r      a few cells
    tools/eval.py table1 --trajectories 20                              the offline counterfactual analysis
    tools/eval.py --help                                                every option (Ray cluster, resume)
"""
import sys

from taohil.evaluate import main

if __name__ == "__main__":
    sys.exit(main())
