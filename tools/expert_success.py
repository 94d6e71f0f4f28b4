#!/usr/bin/env python3
"""The scripted experts' success rates over seeded HIL episodes (taohil.expert_success): per task, N episodes
through the emulator, firmware and the task's expert, the emulator's outcome of each counted.

    tools/expert_success.py --tasks pump wipe --seeds 20
"""
import sys

from taohil.expert_success import main

if __name__ == "__main__":
    sys.exit(main())
