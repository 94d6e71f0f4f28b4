"""Worst-case CAN FD frame length and bus load from the DBC (ISO 11898-1:2015 frame format).

A CAN FD base-format frame, worst-case bit stuffing:
  arbitration phase, nominal rate: SOF 1, ID 11, RRS 1, IDE 1, FDF 1, res 1, BRS 1            = 17 bits
      + dynamic stuff bits: at most one per 4 bits after the first five, ceil(17/4) = 5 (upper bound)
  data phase, data rate: ESI 1, DLC 4, data 8n                                                 = 5 + 8n bits
      + dynamic stuff bits ceil((5 + 8n)/4)
      + stuff count 4 + CRC (17 bits for n <= 16, 21 above) + fixed stuff bits ceil((4 + CRC)/4)
  end, nominal rate: CRC delimiter 1, ACK 1, ACK delimiter 1, EOF 7, intermission 3            = 13 bits
The split of stuff bits between the phases rounds each part up, so the total is an upper bound of the
standard's floor((L - 1)/4) over the stuffed region. Classical frames (not used by the DBC) for comparison:
47 + 8n + floor((34 + 8n - 1)/4) bits (Davis et al., 2007).

`main` is the bus-load table of the G1 arm's bus (tools/can_busload.py, can_proto/bench/bench_cantools.py).
"""
from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass


def fd_frame_bits(n_bytes: int) -> tuple[int, int]:
    """(nominal-rate bits, data-rate bits) of a worst-case stuffed CAN FD frame with an 11-bit ID."""
    crc = 17 if n_bytes <= 16 else 21
    arbitration = 17 + math.ceil(17 / 4)
    payload = 5 + 8 * n_bytes
    data = payload + math.ceil(payload / 4) + 4 + crc + math.ceil((4 + crc) / 4)
    return arbitration + 13, data


def classic_frame_bits(n_bytes: int) -> int:
    return 47 + 8 * n_bytes + (34 + 8 * n_bytes - 1) // 4


def frame_time_us(n_bytes: int, nominal_bps: float, data_bps: float, fd: bool = True) -> float:
    if not fd:
        return classic_frame_bits(n_bytes) / nominal_bps * 1e6
    nom, dat = fd_frame_bits(n_bytes)
    return (nom / nominal_bps + dat / data_bps) * 1e6


@dataclass
class Row:
    name: str
    frame_id: int
    length: int
    rate_hz: float
    nominal_bits: int
    data_bits: int
    time_us: float
    load: float  # fraction of the bus time


def bus_load(db, nominal_bps: float, data_bps: float, rates_hz: dict[str, float] | None = None) -> list[Row]:
    """One row per message: worst-case frame time and its share of the bus at its rate.

    rates_hz overrides the DBC (GenMsgCycleTime); event frames (no cycle time) count at 0 Hz unless given."""
    rows = []
    for m in sorted(db.messages, key=lambda m: m.frame_id):
        rate = (rates_hz or {}).get(m.name)
        if rate is None:
            rate = 1000.0 / m.cycle_time if m.cycle_time else 0.0
        nom, dat = fd_frame_bits(m.length) if m.is_fd else (classic_frame_bits(m.length), 0)
        t = frame_time_us(m.length, nominal_bps, data_bps, m.is_fd)
        rows.append(Row(m.name, m.frame_id, m.length, rate, nom, dat, t, t * 1e-6 * rate))
    return rows


def bitrates(db) -> tuple[float, float]:
    """(nominal, data) bit rates [bit/s] from the DBC attributes Baudrate / BaudrateCANFD."""
    attrs = db.dbc.attributes if db.dbc else {}
    nominal = float(attrs["Baudrate"].value) if "Baudrate" in attrs else 1e6
    data = float(attrs["BaudrateCANFD"].value) if "BaudrateCANFD" in attrs else 5e6
    return nominal, data


def main(argv=None) -> int:
    """Bus-load table of the G1 arm's CAN FD bus from the DBC: worst-case bits per frame (stuffing, arbitration
    and data phases), time on the bus, load per message and in total at the configured rates. One bus per arm
    carries this whole table. Returns 1 when the total exceeds the budget, else 0."""
    from . import DBC_PATH, load_db
    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("--dbc", default=DBC_PATH)
    ap.add_argument("--nominal", type=float, help="nominal (arbitration) bit rate [bit/s], default from the DBC")
    ap.add_argument("--data", type=float, help="data-phase bit rate [bit/s], default from the DBC")
    ap.add_argument("--rate", action="append", default=[], metavar="MSG=HZ", help="override a message's rate")
    ap.add_argument("--budget", type=float, default=40.0, help="allowed total load per bus [%%]")
    ap.add_argument("--json", action="store_true", help="machine-readable output")
    a = ap.parse_args(argv)
    db = load_db(a.dbc)
    nominal, data = bitrates(db)
    nominal, data = a.nominal or nominal, a.data or data
    rates = {k: float(v) for k, v in (r.split("=", 1) for r in a.rate)}
    rows = bus_load(db, nominal, data, rates)
    total = 100.0 * sum(r.load for r in rows)
    if a.json:
        print(json.dumps({"nominal_bps": nominal, "data_bps": data, "total_percent": total, "budget_percent": a.budget,
                          "rows": [r.__dict__ for r in rows]}, indent=1))
    else:
        from rich.console import Console
        from rich.table import Table
        t = Table(title=f"CAN FD bus load per arm: {nominal / 1e6:g} Mbit/s nominal, {data / 1e6:g} Mbit/s data, "
                        "worst-case stuffing")
        for col in ("message", "id", "bytes", "rate [Hz]", "bits nominal", "bits data", "frame [us]", "load [%]"):
            t.add_column(col, justify="left" if col == "message" else "right")
        for r in rows:
            t.add_row(r.name, f"0x{r.frame_id:03X}", str(r.length), f"{r.rate_hz:g}", str(r.nominal_bits),
                      str(r.data_bits), f"{r.time_us:.1f}", f"{100 * r.load:.2f}")
        t.add_row("total", "", "", "", "", "", "", f"{total:.2f}", style="bold")
        Console(width=120).print(t)
        print(f"budget {a.budget:g} %: {'OK' if total <= a.budget else 'EXCEEDED'} (event frames counted at their "
              "given --rate, else 0)")
    return 0 if total <= a.budget else 1
