#!/usr/bin/env python3
"""Bus-load table of the G1 arm's CAN FD bus from the DBC (taocan.busload): worst-case bits per frame, time on
the bus, load per message and in total. Exit status 1 when the total exceeds the budget.

    tools/can_busload.py                       # DBC rates, 1 Mbit/s nominal / 5 Mbit/s data (DBC defaults)
    tools/can_busload.py --data 2e6 --rate HEARTBEAT_FW=1000 --json
"""
import sys

from taocan.busload import main

if __name__ == "__main__":
    sys.exit(main())
