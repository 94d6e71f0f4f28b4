#!/usr/bin/env python3
"""Online gain changes to a running firmware over LCM (taohil.online_gains): the admittance's M, D, K and the
gate's threshold and recovery time, ramped in by the core. `--help` lists the options."""
import sys

from taohil.online_gains import main

if __name__ == "__main__":
    sys.exit(main())
