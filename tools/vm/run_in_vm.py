#!/usr/bin/env python3
"""Run a command inside a QEMU VM whose kernel has real SocketCAN (vcan0, vcan1, ... up), bring its files back
(taohil.vm; tools/vm/README.md).

    tools/vm/run_in_vm.py --files build/release/can_proto/tests/can_vm_check \\
        --cmd 'can_vm_check selftest > $OUT/selftest.txt' --out build/vm-out
"""
import sys

from taohil.vm import main

if __name__ == "__main__":
    sys.exit(main())
