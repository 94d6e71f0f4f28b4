"""Online gain changes to the running firmware over LCM (tools/set_gains.py -> TAO_GAINS_RIGHT), mid-contact in
the lockstep press episode: the change is ramped in with the admittance state continuous and the command steps
bounded, refused changes are counted and reported on TAO_EVENT with their reason, and the run with its gain
changes replays bit for bit."""
import os

import lcm
import numpy as np
import pytest

from hil_helpers import TOOLS, config, run_episode
from tao import rec_gains_t, rec_output_t
from tao_firmware import ffi, lib
from taohil import hil_log, replay

SET_GAINS = os.path.join(TOOLS, "set_gains.py")
T_CHANGE, RAMP = 7.0, 0.3  # [s] inside the script's second force plateau (15 N, 6.3 .. 7.8 s)


@pytest.fixture(scope="module")
def episode(tmp_path_factory, binaries):
    out = tmp_path_factory.mktemp("online_gains")
    rc, text, summary = run_episode(
        out,
        "--with", f"{SET_GAINS} --at {T_CHANGE} --ramp {RAMP} --set admittance.M[2]=1.0 --set admittance.D[2]=400"
                  " --set admittance.K[2]=300",
        "--with", f"{SET_GAINS} --at 7.6 --unchecked --set admittance.D[2]=-5",
        "--with", f"{SET_GAINS} --at 7.7 --unchecked --set gate.eta=1.5")
    assert rc == 0, text
    log = os.path.join(str(out), "firmware.lcmlog")
    outs, changes = [], []
    for ev in lcm.EventLog(log, "r"):
        if ev.channel == "TAO_REC_OUTPUT":
            m = rec_output_t.decode(ev.data)
            o = ffi.new("tao_core_output_t *")
            ffi.memmove(o, bytes(m.raw), len(m.raw))
            outs.append(o)
        elif ev.channel == "TAO_REC_GAINS":
            changes.append(rec_gains_t.decode(ev.data))
    return str(out), log, outs, changes, hil_log.read(log)


def test_the_change_is_accepted_and_ramped_in_mid_contact(episode):
    _, _, outs, changes, log = episode
    assert len(changes) == 3, "every change that reached the core is in the record, refused ones too"
    cyc = np.array([o.cycle for o in outs])
    k = int(np.flatnonzero(cyc == changes[0].cycle)[0])
    assert outs[k].tel.gains_result == lib.TAO_GAINS_ACCEPTED and outs[k].tel.gains_seq == changes[0].gains.seq
    assert outs[k].gate == 1, "mid-contact"
    # set_gains answers the firmware's 30 Hz state; lockstep runs ~10x real time, so its reaction of a few ms wall
    # is tens of cycles (more under load): the ramp must still end inside the plateau (7.8 s).
    assert T_CHANGE <= outs[k].t_us * 1e-6 < 7.8 - RAMP - 0.05
    ramp = np.array([o.tel.gains_ramp_s for o in outs[k:k + 400]])
    n = int(RAMP / 1e-3)
    assert np.all(np.diff(ramp) >= 0) and ramp[n // 2] < 1.0 and ramp[n] == 1.0
    accepted = [e for e in log.events if " accepted: " in e.text]
    assert len(accepted) == 1 and f"gains seq {changes[0].gains.seq} accepted" in accepted[0].text


def test_command_steps_stay_bounded_and_the_admittance_state_continuous(episode):
    """The command: within qd_max dt on every cycle, the limiter never had to act, and the change (it moves the
    equilibrium: K_z 100 -> 300 N/m) steps the joints no harder than the script's own 10 -> 15 N force ramp did in
    the end of the ramp and the start of the plateau (6.0 s on); window: the change to the plateau's end (7.8 s).
    The offset's rate e'_z: its change per cycle stays within the sensor noise's own (the 500 cycles before)
    plus the smoothstep's peak acceleration over the equilibrium's shift, 1.5 x 5.774 |de| / T^2 dt. Applied at
    once instead (tests of the core: CoreCycle.AGainChangeMidContact...), it would jump by dt dK |e| / M' ~ 20x."""
    _, _, outs, changes, _ = episode
    cyc = np.array([o.cycle for o in outs])
    k = int(np.flatnonzero(cyc == changes[0].cycle)[0])
    q = np.array([list(o.q_cmd) for o in outs])
    step = np.abs(np.diff(q, axis=0)).max(axis=1)
    limit = min(config()["common"]["safety"]["qd_max"]) * 1e-3
    end = int(np.searchsorted(cyc, 7800))
    before, after = step[int(np.searchsorted(cyc, 6000)):k - 1].max(), step[k - 1:end].max()
    assert after <= limit and after <= before, (before, after, limit)
    assert all(o.limits == 0 for o in outs[k - 1:end])
    e = np.array([o.tel.adm_e[2] for o in outs])
    ed = np.array([o.tel.adm_e_dot[2] for o in outs])
    noise = np.abs(np.diff(ed[k - 500:k])).max()
    bound = noise + 1.5 * 5.774 * abs(e[k + 400] - e[k - 1]) / RAMP ** 2 * 1e-3
    assert np.abs(np.diff(ed[k - 1:k + 400])).max() <= bound
    assert np.abs(np.diff(e[k - 1:k + 400])).max() < 1e-5, "no jump of the offset [m]"


def test_refused_changes_are_counted_and_reported_with_their_reason(episode):
    _, _, outs, changes, log = episode
    refused = [e.text for e in log.events if " refused: " in e.text]
    assert len(refused) == 2, refused
    assert f"gains seq {changes[1].gains.seq} refused: admittance.D[2] = -5: allowed (0, 1e+06]" in refused[0]
    assert "gate.eta = 1.5: allowed (0, 1]" in refused[1]
    bit = int(np.log2(lib.TAO_FAULT_GAINS_REJECTED))
    core_bits = len(outs[-1].fault_count)  # the bits older records count; the later ones are appended
    assert outs[-1].fault_count_ext[bit - core_bits] == 2
    assert outs[-1].tel.gains_seq == changes[0].gains.seq, "the gains in force are the accepted ones"
    assert all(o.mode == lib.TAO_MODE_RUN for o in outs[len(outs) // 2:]), "a refusal is not a fault of the arm"


def test_a_run_with_gain_changes_replays_bit_for_bit(episode):
    _, log, outs, _, _ = episode
    rc, text = replay.replay(log)
    assert rc == 0, text
    assert f"bit-exact: {len(outs)} outputs" in text and "3 gain changes" in text
