"""The Python-side parsers (datagrams, cansend syntax, bus specs, the E2E receiver) on arbitrary input: a clear
ValueError or a classification, never another exception."""
from hypothesis import given, settings
from hypothesis import strategies as st

import taocan

CLASSES = {taocan.OK, taocan.SKIPPED, taocan.REPEATED, taocan.OUT_OF_ORDER, taocan.CORRUPTED,
           taocan.WRONG_LENGTH, taocan.UNKNOWN_ID, taocan.OUT_OF_RANGE}


@settings(max_examples=400, deadline=None, database=None)  # no .hypothesis/ in the repo
@given(st.binary(max_size=100))
def test_any_datagram_is_a_frame_or_none(buf):
    fr = taocan.unpack_frame(buf)
    if fr is not None:
        can_id, data, flags = fr
        assert len(data) in taocan.FD_LENS and len(buf) in (taocan.CAN_MTU, taocan.CANFD_MTU)


@settings(max_examples=400, deadline=None, database=None)  # no .hypothesis/ in the repo
@given(st.integers(0, 0x7FF), st.binary(max_size=64), st.booleans())
def test_any_frame_gets_exactly_one_class(can_id, data, fd):
    rx = taocan.E2eRx()
    cls, name, sig = rx.decode(can_id, data, fd)
    assert cls in CLASSES
    assert (sig is not None) == (cls in (taocan.OK, taocan.SKIPPED))
    assert sum(rx.counts.values()) == 1


@settings(max_examples=300, deadline=None, database=None)  # no .hypothesis/ in the repo
@given(st.text(max_size=40))
def test_cansend_syntax_and_specs_parse_or_raise_valueerror(text):
    for parse in (taocan.from_cansend, taocan.parse_spec):
        try:
            parse(text)
        except ValueError:
            pass


def test_a_valid_frame_survives_pack_unpack():
    fid, data = taocan.E2eTx().encode("SYNC", {"SYNC_CYCLE": 5, "SYNC_MODE": 1})
    can_id, back, flags = taocan.unpack_frame(taocan.pack_frame(fid, data))
    assert (can_id, back) == (fid, data) and flags & taocan.CANFD_FDF and flags & taocan.CANFD_BRS
    assert taocan.E2eRx().decode(can_id, back)[0] == taocan.OK
