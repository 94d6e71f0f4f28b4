"""A record log made before a refactoring still replays bit for bit through today's core (tools/replay.py ->
tao_replay): the fixture tests/fixtures/replay_pre_structure.lcmlog.xz (how it was made: tests/fixtures/README.md)."""
import lzma
import os

import lcm
import numpy as np
import pytest
from tao import rec_meta_t, rec_output_t

from taohil import hil_log, replay
from taohil.env import ROOT

FIXTURE = os.path.join(ROOT, "tests", "fixtures", "replay_pre_structure.lcmlog.xz")


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    path = tmp_path_factory.mktemp("fixture") / "replay_pre_structure.lcmlog"
    with lzma.open(FIXTURE) as f:
        path.write_bytes(f.read())
    return str(path)


def test_the_fixture_covers_contact_entry_exit_and_several_chunks(log):
    """What the bit-exact replay below vouches for: free motion, contact (admittance + IK), exit and blend."""
    gate, faults, chunks = [], 0, []
    for e in lcm.EventLog(log, "r"):
        if e.channel == "TAO_REC_OUTPUT":
            m = rec_output_t.decode(e.data)
            gate.append(m.gate)
            faults |= m.faults
        elif e.channel == "TAO_REC_CHUNK":
            chunks.append(hil_log.decode_rec_chunk(e.data).cycle)  # the layout before the gripper
    d = np.diff(np.array(gate))
    assert np.count_nonzero(d == 1) == 1 and np.count_nonzero(d == -1) == 1, "one contact entry and one exit"
    assert len(chunks) >= 3 and faults == 0
    assert int(np.flatnonzero(d == -1)[0]) < len(gate) - 50, "the residual blend after the exit is in the log"


def test_the_pre_structure_fixture_replays_bit_exactly(log):
    rc, text = replay.replay(log)
    assert rc == 0, text
    assert "bit-exact: 750 outputs" in text and "4 chunks" in text and "firmware e8aa67c" in text, text
    assert "compared over the 640 bytes recorded" in text, "the fixture predates tel.T_tool: " + text


@pytest.mark.parametrize("field_offset,field", [(16, "q_cmd[0]"), (632, "tel.rezero_active")])
def test_a_changed_recorded_output_is_reported(log, tmp_path, field_offset, field):
    """The comparison covers the recorded output from its first field to its last (offsets in the fixture's
    640-byte tao_core_output_t): one flipped bit at cycle 400 is a divergence there."""
    src, dst = lcm.EventLog(log, "r"), lcm.EventLog(str(tmp_path / "tampered.lcmlog"), "w", overwrite=True)
    for e in src:
        data = e.data
        if e.channel == "TAO_REC_OUTPUT":
            m = rec_output_t.decode(data)
            if m.cycle == 400:
                assert m.raw_size == 640
                raw = bytearray(m.raw)
                raw[field_offset] ^= 0x01
                m.raw = bytes(raw)
                data = m.encode()
        dst.write_event(e.timestamp, e.channel, data)
    dst.close()
    rc, text = replay.replay(str(tmp_path / "tampered.lcmlog"))
    assert rc == 3, text
    assert f"DIVERGENCE at cycle 400 arm RIGHT: field {field}:" in text, text


def with_config(log, out, edit):
    """The log with its recorded config text edited by `edit` (str -> str)."""
    src, dst = lcm.EventLog(log, "r"), lcm.EventLog(out, "w", overwrite=True)
    for e in src:
        data = e.data
        if e.channel == "TAO_REC_META":
            m = rec_meta_t.decode(data)
            m.config_text = edit(m.config_text)
            data = m.encode()
        dst.write_event(e.timestamp, e.channel, data)
    dst.close()
    return out


@pytest.mark.parametrize("recovery", ["paper", "c2"])
def test_the_fixture_ran_the_paper_recovery_and_diverges_under_c2_at_the_contact_exit(log, tmp_path, recovery):
    """The fixture's config predates gate.recovery: absent means "paper" (what it ran). Said explicitly it still
    replays bit for bit; under "c2" (today's default) the first divergence is the first cycle after the exit."""
    path = with_config(log, str(tmp_path / f"{recovery}.lcmlog"),
                       lambda t: t.replace("[common.gate]\n", f'[common.gate]\nrecovery = "{recovery}"\n', 1))
    rc, text = replay.replay(path)
    if recovery == "paper":
        assert rc == 0 and "bit-exact: 750 outputs" in text, text
    else:
        exit_cycle = None
        for e in lcm.EventLog(log, "r"):
            if e.channel == "TAO_REC_OUTPUT":
                m = rec_output_t.decode(e.data)
                if m.gate == 0 and exit_cycle is None and m.cycle > 248:
                    exit_cycle = m.cycle
        assert rc == 3 and f"DIVERGENCE at cycle {exit_cycle} arm RIGHT" in text, (exit_cycle, text)


def test_a_record_of_an_unknown_output_layout_is_refused(log, tmp_path):
    """Only the layouts the binary knows are compared by prefix (the one before tel.T_tool, and today's)."""
    src, dst = lcm.EventLog(log, "r"), lcm.EventLog(str(tmp_path / "other.lcmlog"), "w", overwrite=True)
    for e in src:
        data = e.data
        if e.channel == "TAO_REC_META":
            m = rec_meta_t.decode(data)
            m.output_size = 600
            data = m.encode()
        dst.write_event(e.timestamp, e.channel, data)
    dst.close()
    rc, text = replay.replay(str(tmp_path / "other.lcmlog"))
    assert rc == 1 and "other struct sizes" in text, text
