"""Bus-load model: worst-case frame lengths against hand counts, and the G1 bus within its 40 % budget."""
import taocan
from taocan import busload


def test_worst_case_frame_bits_match_hand_counts():
    # 8-byte CAN FD frame, 11-bit ID: nominal 17 + 5 stuff + 13 tail = 35; data 5 + 64 = 69, + 18 stuff,
    # + 4 stuff count + 17 CRC + 6 fixed stuff = 114.
    assert busload.fd_frame_bits(8) == (35, 114)
    # 64 bytes: data 5 + 512 = 517, + 130 stuff, + 4 + 21 CRC + 7 fixed stuff = 679.
    assert busload.fd_frame_bits(64) == (35, 679)
    # CRC switches from 17 to 21 bits above 16 bytes.
    assert busload.fd_frame_bits(20)[1] - busload.fd_frame_bits(16)[1] == 32 + 8 + 4 + 1
    # Classical 8-byte frame: the textbook worst case of 135 bits (Davis et al. 2007).
    assert busload.classic_frame_bits(8) == 135


def test_g1_bus_stays_within_the_40_percent_budget_at_1_and_5_mbit():
    db = taocan.load_db()
    nominal, data = busload.bitrates(db)
    assert (nominal, data) == (1e6, 5e6)  # the DBC's stated defaults
    rows = busload.bus_load(db, nominal, data)
    total = sum(r.load for r in rows)
    assert total <= 0.40
    by = {r.name: r for r in rows}
    for periodic in ("SYNC", "JOINT_CMD", "JOINT_STATE", "WRENCH"):
        assert by[periodic].rate_hz == 1000.0
    # even with both e-stops repeated every 10 ms while active, the bus stays within budget
    rows = busload.bus_load(db, nominal, data, {"ESTOP_FW": 100, "ESTOP_ROBOT": 100})
    assert sum(r.load for r in rows) <= 0.40


def test_tool_fails_when_the_budget_is_exceeded(capsys):
    assert busload.main(["--json"]) == 0  # tools/can_busload.py
    # without bit-rate switching (data phase at 1 Mbit/s) the same traffic needs more than the whole bus
    assert busload.main(["--data", "1e6", "--json"]) == 1
    assert '"total_percent"' in capsys.readouterr().out
