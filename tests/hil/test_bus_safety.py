"""The bus as a safety contract (can_proto/README.md, "Safety contract"), driven through the bus: a robot peer
written from the DBC (robot_peer.py) runs the real tao_firmware in lockstep on the udp bus and injects each of the
robot's reports; the firmware's mode (its record), the frames it sends and what the robot applies are checked.

Bounds: positions cross the bus at 1e-5 rad (JOINT_STATE and JOINT_CMD, rounded to nearest: 5e-6 each way), so
"the command is the frozen arm" holds to 1e-5 rad; a step of what the robot applies is at most qd_max dt (the
firmware's limiter) plus that quantisation."""
import os

import numpy as np
import pytest

from hil_helpers import config
from robot_peer import CMD_HOLD, CMD_POSITION, FT_FAULT, FT_VALID, drive, drive_realtime
from taohil import hil_log

MODE_INIT, MODE_HOLD, MODE_RUN, MODE_FAULT = 0, 1, 2, 3
FAULT_ROBOT_ESTOP, FAULT_ROBOT_FAULT, FAULT_FT_SENSOR, FAULT_ROBOT_LINK = 1 << 15, 1 << 16, 1 << 17, 1 << 18
FAULT_FEEDBACK_LOST = 1 << 6
QUANT = 1e-5  # [rad] two roundings to the bus's 1e-5 rad grid
STOP_AT, RELEASE_AT, CLEAR_AT, CYCLES = 600, 800, 900, 1200


def bus(n):
    return f"udp:vcan0@239.255.69.{n}:{42400 + n}"


def telemetry(log_path):
    return hil_log.read(log_path).telemetry["RIGHT"]


def frames(peer, name, k0=0, k1=None):
    return [(p.k, sig) for p in peer.periods[k0:k1] for (n, sig) in p.fw_frames if n == name]


def applied_steps_within_the_limiter(peer):
    """What the robot applied never steps by more than the firmware's own per-cycle bound."""
    dt = config()["global"]["dt"]
    qd_max = np.array(config()["common"]["safety"]["qd_max"])
    applied = np.array([p.applied for p in peer.periods])
    step = np.abs(np.diff(applied, axis=0))
    worst = int(np.argmax(step.max(axis=1)))
    assert np.all(step <= qd_max * dt + QUANT), f"applied setpoint jumps at period {worst + 1}: {step[worst]}"


def cmd_mode_says_what_the_numbers_do(peer):
    """CMD_MODE HOLD ("keep the current position") only with Q_CMD where the arm is. (POSITION at a standstill is
    not checked here: the last braking steps are below the bus's 1e-5 rad grid.)"""
    for p in peer.periods:
        if p.cmd_mode == CMD_HOLD:
            assert np.max(np.abs(np.subtract(p.q_cmd, p.q))) <= 2 * QUANT, f"HOLD with moving numbers at {p.k}"


@pytest.fixture(scope="module", params=["estop", "servo_fault"])
def robot_stop(request, tmp_path_factory):
    kind = request.param

    def script(k):
        on = STOP_AT <= k < RELEASE_AT
        return {"estop": int(on)} if kind == "estop" else {"fault": 1 << 1 if on else 0}

    out = tmp_path_factory.mktemp(kind)
    peer, log, text = drive(out, bus(1 if kind == "estop" else 2), CYCLES, script, clear_at=CLEAR_AT)
    peer.events = hil_log.read(log).events
    return kind, peer, telemetry(log), text


def test_a_robot_stop_faults_the_firmware_on_the_same_period(robot_stop):
    kind, peer, tel, text = robot_stop
    at = {int(c): i for i, c in enumerate(tel.cycle)}
    assert tel.mode[at[STOP_AT - 1]] == MODE_RUN, "the arm must be moving when the robot stops it"
    assert tel.mode[at[STOP_AT]] == MODE_FAULT, text
    bit = FAULT_ROBOT_ESTOP if kind == "estop" else FAULT_ROBOT_FAULT
    assert tel.faults[at[STOP_AT]] & bit
    # raised on every period the robot reports it, and no longer after the release
    raised = [int(c) for c, f in zip(tel.cycle, tel.faults) if f & bit]
    assert raised == list(range(STOP_AT, RELEASE_AT))
    assert np.all(tel.mode[at[STOP_AT]:at[CLEAR_AT]] == MODE_FAULT), "latched until an operator clears it"


def test_an_operator_clear_over_lcm_resumes_from_where_the_arm_stands(robot_stop):
    """CLEAR_FAULT (tao.operator_t on TAO_OPERATOR_RIGHT) once the robot released: FAULT -> HOLD on that period,
    then RUN on the chunks, from the frozen pose: the first commands after it are within one limiter step."""
    kind, peer, tel, text = robot_stop
    at = {int(c): i for i, c in enumerate(tel.cycle)}
    assert tel.mode[at[CLEAR_AT - 1]] == MODE_FAULT and tel.mode[at[CLEAR_AT]] in (MODE_HOLD, MODE_RUN), text
    assert tel.mode[-1] == MODE_RUN, text
    logged = [e for e in peer.events if "operator command CLEAR_FAULT" in e.text]
    assert [e.cycle for e in logged] == [CLEAR_AT], "validated, delivered once, logged"


def test_during_a_robot_stop_the_command_is_the_frozen_arm_and_nothing_jumps_on_release(robot_stop):
    kind, peer, tel, _ = robot_stop
    q_frozen = np.array(peer.periods[STOP_AT].q)
    for p in peer.periods[STOP_AT:CLEAR_AT]:
        assert np.max(np.abs(np.array(p.q_cmd) - q_frozen)) <= QUANT, f"{kind}: q_cmd leaves the arm at {p.k}"
        assert p.cmd_mode == CMD_HOLD, f"{kind}: period {p.k} CMD_MODE {p.cmd_mode}"
    # moving before: the stop froze an arm in motion, the firmware did not just happen to stand still
    assert np.max(np.abs(np.subtract(peer.periods[STOP_AT - 1].q_cmd, peer.periods[STOP_AT - 2].q_cmd))) > 1e-4
    applied_steps_within_the_limiter(peer)


def test_the_firmware_reports_its_fault_and_its_state_on_the_bus(robot_stop):
    kind, peer, tel, _ = robot_stop
    bit = FAULT_ROBOT_ESTOP if kind == "estop" else FAULT_ROBOT_FAULT
    faults = frames(peer, "FAULT_FW")
    assert [(k, s["FAULT_CODE"], s["FAULT_ACTIVE"]) for k, s in faults] == \
        [(STOP_AT, bit.bit_length(), bit), (CLEAR_AT, 0, 0)], "FAULT_FW on each change: code = bit + 1, 0 = cleared"
    hb = frames(peer, "HEARTBEAT_FW")
    assert [k for k, _ in hb] == list(range(0, CYCLES, 100)), "every 100 periods"
    states = {k: s["NODE_STATE"] for k, s in hb}
    assert states[500] == 2 and states[STOP_AT + 100] == (3 if kind == "estop" else 4) and states[RELEASE_AT] == 4
    assert states[CYCLES - 100] == 2, "operational again after the operator's clear"


def test_the_firmware_joins_a_robot_estop_and_releases_it_with_the_robot(robot_stop):
    kind, peer, _, _ = robot_stop
    estops = frames(peer, "ESTOP_FW")
    if kind != "estop":
        assert estops == [], "a servo fault is no e-stop"
        return
    active = [k for k, s in estops if s["ESTOP_ACTIVE"]]
    # on the change and every 10 periods while active (the DBC's rule); the robot's reason echoed
    assert active == list(range(STOP_AT, RELEASE_AT, 10))
    assert all(s["ESTOP_REASON"] == 1 for _, s in estops if s["ESTOP_ACTIVE"])
    released = [k for k, s in estops if not s["ESTOP_ACTIVE"]]
    assert released == [RELEASE_AT]


def test_cmd_mode_matches_the_numbers_through_a_robot_stop(robot_stop):
    _, peer, tel, _ = robot_stop
    cmd_mode_says_what_the_numbers_do(peer)


@pytest.fixture(scope="module")
def ft_fault(tmp_path_factory):
    def script(k):
        return {"ft_status": FT_VALID | FT_FAULT if STOP_AT <= k < STOP_AT + 50 else FT_VALID}

    peer, log, text = drive(tmp_path_factory.mktemp("ft"), bus(3), CYCLES, script)
    return peer, telemetry(log), text


def test_an_ft_sensor_fault_is_a_fault_the_gate_closes_and_the_arm_decelerates(ft_fault):
    """FT_STATUS sensor fault: FAULT (not a degraded mode: a wrist reading that cannot be trusted must not steer
    a contact either way), the gate closed, q_cmd braking at qdd_max to standstill (the robot still tracks it)."""
    peer, tel, text = ft_fault
    at = {int(c): i for i, c in enumerate(tel.cycle)}
    assert tel.mode[at[STOP_AT - 1]] == MODE_RUN and tel.mode[at[STOP_AT]] == MODE_FAULT, text
    assert tel.faults[at[STOP_AT]] & FAULT_FT_SENSOR
    assert np.all(tel.gate[at[STOP_AT]:] == 0)
    modes = [p.cmd_mode for p in peer.periods[STOP_AT:]]
    n_pos = modes.index(CMD_HOLD)
    assert n_pos > 0 and set(modes[:n_pos]) == {CMD_POSITION} and set(modes[n_pos:]) == {CMD_HOLD}, \
        "POSITION while braking (the numbers move), then HOLD at standstill"
    applied_steps_within_the_limiter(peer)
    cmd_mode_says_what_the_numbers_do(peer)


@pytest.fixture(scope="module")
def heartbeat_lost(tmp_path_factory):
    def script(k):
        return {"heartbeat": k <= 300}  # the last HEARTBEAT_ROBOT at period 300

    peer, log, text = drive(tmp_path_factory.mktemp("hb"), bus(4), 800, script)
    return peer, telemetry(log), text


def test_a_silent_robot_heartbeat_faults_the_firmware_after_three_periods(heartbeat_lost):
    """HEARTBEAT_ROBOT every 100 periods; none for more than 300 periods (3 missed) is a lost link: FAULT
    ROBOT_LINK 301 periods after the period the firmware read the last one in (the peer sends it after the
    period's feedback, so it is read with period 301: the fault comes on 602), and the firmware stops the robot it
    cannot hear (ESTOP_FW, reason WATCHDOG) on that period."""
    peer, tel, text = heartbeat_lost
    first = int(tel.cycle[np.flatnonzero(tel.faults & FAULT_ROBOT_LINK)[0]])
    assert first == 602, text
    assert tel.mode[-1] == MODE_FAULT
    estops = frames(peer, "ESTOP_FW")
    assert estops and estops[0][0] == first and estops[0][1]["ESTOP_ACTIVE"] == 1 and estops[0][1]["ESTOP_REASON"] == 2


@pytest.fixture(scope="module")
def feedback_first(tmp_path_factory):
    peer, log, text = drive(tmp_path_factory.mktemp("order"), bus(5), 400, lambda k: {"order": "feedback_first"})
    return peer, telemetry(log), text


def test_feedback_before_sync_is_an_order_the_contract_allows(feedback_first):
    """JOINT_STATE and WRENCH before SYNC in every period: the firmware leaves INIT on the first period, runs, and
    answers every period (before: INIT for ever, DISABLED with q_cmd = 0)."""
    peer, tel, text = feedback_first
    assert tel.mode[0] == MODE_HOLD, text
    assert MODE_RUN in set(tel.mode.tolist())
    assert all(p.cmd_mode in (CMD_POSITION, CMD_HOLD) for p in peer.periods)
    assert not np.any(tel.faults), text


# period -> age [periods] of an old JOINT_STATE sent before its own: around t = 1 s, where the chunks' sine
# (robot_peer.sine_chunk: 0.2 rad at 0.5 Hz, every joint in phase) crosses HOME fastest
STALE_AGES = {980: 129, 1010: 200, 1040: 255}


def test_an_old_joint_state_is_dropped_and_counted_and_never_reaches_the_core(tmp_path):
    """Freshness is bound to the cycle, not to E2E's 8-bit counter: a JOINT_STATE 129-255 periods old (200 ms: the
    issue's case) sent again before the period's own, under a valid next E2E counter (a sender that put out an old
    sample), is dropped and counted, and the core's measured q is the period's own on every cycle (the arm moves
    0.08-0.15 rad between the two samples)."""
    peer, log, text = drive(tmp_path, bus(7), 1100, lambda k: {"stale_state": STALE_AGES.get(k)})
    tel = telemetry(log)
    sent = {p.k: np.array(p.q) for p in peer.periods}
    by_cycle = dict(zip(tel.cycle.tolist(), tel.q))
    for k, age in STALE_AGES.items():
        assert np.max(np.abs(sent[k] - sent[k - age])) > 0.02, "the old sample must differ to prove anything"
        for c in (k, k + 1):
            np.testing.assert_allclose(by_cycle[c], sent[c], atol=QUANT, err_msg=f"cycle {c}: the old sample used?")
    stats = hil_log.read(log).stats
    assert stats[-1].can_rx_bad == len(STALE_AGES), (stats[-1].can_rx_bad, text)
    running = tel.cycle >= 100
    assert np.all(tel.mode[running] == MODE_RUN) and np.all(tel.faults[running] == 0), text


def test_in_real_time_a_lost_sync_faults_the_firmware_within_its_watchdog(tmp_path):
    """SYNC alone missing for 100 ms (state and wrench go on): ROBOT_LINK after 10 firmware cycles without SYNC
    (IO_SYNC_TIMEOUT_CYCLES), i.e. about 11 ms after the last one (measured 11.6-12.1 ms; 36.7 ms once at load 26:
    a Python peer and a SCHED_OTHER firmware on this shared 2-core machine). Asserted: inside the gap (< 90 ms),
    not before 10 cycles. Before, nothing noticed it for the whole 100 ms."""
    last_sync_us, log, text, _, _, _ = drive_realtime(tmp_path, bus(6), 1200, (800, 900))
    tel = telemetry(log)
    t_us = np.round(tel.t * 1e6).astype(np.int64)
    hit = np.flatnonzero((tel.faults & FAULT_ROBOT_LINK) != 0)
    assert hit.size, text
    late = t_us[hit] - last_sync_us
    first_after = late[late > 0]
    assert first_after.size and first_after[0] <= 90_000, (first_after[:3], text)
    assert first_after[0] >= 9_000, "not before 10 cycles without SYNC (1 ms for the wake-up's lateness)"
    assert tel.mode[-1] == MODE_FAULT


SILENCES = tuple((a, a + 7) for a in (900, 1250, 1600, 1950, 2300))   # 7 periods of bus silence each
# A run is an experiment only if both ends kept their 1 kHz clocks where it matters: a stall of either (the Python
# peer, the SCHED_OTHER firmware, or the VM under both) as long as the 3 periods between a 7-period silence and
# the 10-cycle SYNC watchdog, next to a silence, turns it into a real robot-link loss; one of ~10 periods
# anywhere is one by itself (and 20 is FEEDBACK_LOST). The firmware is right to fault then. Stalls of 3-5 ms
# somewhere in a 2.6 s run are common here (measured: most runs, idle machine); ones of 12-32 ms happen too.
STALL_NEAR_MS = 2.5   # within SILENCE_EDGE periods of a silence
STALL_ANY_MS = 8.0    # anywhere
SILENCE_EDGE = 2
ATTEMPTS = 5


def stall(timing, tel, silences):
    """What spoils a silence run: '' when neither end stalled too long, else what stalled where."""
    late, t0_us = timing["late_ms"], timing["t0_us"]
    fw_period = np.floor((tel.t * 1e6 - t0_us) / 1000.0)  # the peer's period in which each firmware cycle woke
    during = (fw_period >= 0) & (fw_period < len(late))    # the firmware's start-up and shutdown do not count
    fw_late, fw_period = tel.wake_late_ns[during] / 1e6, fw_period[during]
    if late.max() >= STALL_ANY_MS or fw_late.max() >= STALL_ANY_MS:
        at = int(late.argmax()) if late.max() >= fw_late.max() else int(fw_period[fw_late.argmax()])
        return (f"a stall of {max(late.max(), fw_late.max()):.1f} ms at period {at} (peer {late.max():.1f}, "
                f"firmware {fw_late.max():.1f})")
    for a, b in silences:
        lo, hi = a - SILENCE_EDGE, b + SILENCE_EDGE
        p, f = late[lo:hi].max(), fw_late[(fw_period >= lo) & (fw_period < hi)].max(initial=0.0)
        if max(p, f) >= STALL_NEAR_MS:
            return f"a stall of {max(p, f):.1f} ms next to the silence [{a}, {b}) (peer {p:.1f}, firmware {f:.1f})"
    return ""


def test_after_a_short_real_time_silence_the_firmwares_next_command_steps_within_the_bound(tmp_path):
    """Real time, the peer the robot (it applies the command that answered its period, else keeps its setpoint):
    the bus falls silent for 7 periods (below the 10-cycle SYNC watchdog) five times while the arm follows a sine
    chunk stream at up to 1.57 rad/s. The firmware's commands during a silence carry a cycle the robot has left and
    are dropped; the firmware holds its command on those cycles (TAO_ROBOT_SYNC_GAP), so its answer to the first
    SYNC after the silence is within one limiter step (qd_max dt, + the bus's 1e-5 rad rounding) of its answer to
    the last SYNC before it, plus one step for a firmware cycle that ran late and covers 2 ms (SCHED_OTHER on a
    shared 2-core machine): 2 limiter steps. Measured on the commands as the firmware sent them (CMD_CYCLE), not on
    what this Python peer managed to apply on time: under CI load the peer itself runs behind for tens of periods
    and drops the answers it reads late, which says nothing about the firmware. Before, the command moved on meanwhile:
    8 steps of the reference (> 6.9 mrad on the silences checked; 11 mrad after 10 ms in the issue). Asserted on
    the silences during which the reference moved by more than 3 limiter steps (the arm was moving), at least two
    of the five; no fault. Judged on a run in which neither end stalled (stall(): up to ATTEMPTS runs)."""
    dt = config()["global"]["dt"]
    bound = np.array(config()["common"]["safety"]["qd_max"]) * dt + QUANT
    amp, hz = 0.2, 1.25   # 1.57 rad/s, 12.3 rad/s^2: within the limits; 16-frame chunks (2/3 of a period)
    stalled = []
    for attempt in range(ATTEMPTS):
        out = tmp_path / f"attempt{attempt}"
        out.mkdir()
        _, log, text, _, sent, timing = drive_realtime(out, bus(8), 2600, silences=SILENCES, chunk_every=200,
                                                       amp=amp, freq_hz=hz, frames=16)
        tel = telemetry(log)
        why = stall(timing, tel, SILENCES)
        if not why:
            break
        stalled.append(why)
        print(f"attempt {attempt}: {why}: not an experiment, run again")
    else:
        pytest.skip(f"the machine stalled in each of {ATTEMPTS} runs: {stalled}")
    checked = 0
    for a, b in SILENCES:
        assert a - 1 in sent and any(k in sent for k in range(b, b + 10)), (a, b, "no answer around the silence")
        before = np.array(sent[a - 1])                          # the answer to the last SYNC before the silence
        after = np.array(next(sent[k] for k in range(b, b + 10) if k in sent))   # ... to the first after it
        # the chunks' sine (robot_peer.sine_chunk, period k at k ms) over the silence
        moved = amp * abs(np.sin(2 * np.pi * hz * (b - 1) / 1000) - np.sin(2 * np.pi * hz * (a - 1) / 1000))
        if moved > 3 * bound.max():
            checked += 1
            step = np.abs(after - before)
            assert np.all(step <= 2 * bound), f"silence [{a}, {b}): command step {step.max() * 1e3:.2f} mrad " \
                                           f"(the reference moved {moved * 1e3:.1f} mrad)"
    assert checked >= 2, f"the arm moved during only {checked} of the silences"
    assert not np.any(tel.faults & FAULT_ROBOT_LINK), "a silence below the watchdog is no fault"
    assert (tel.mode[-300:] == MODE_RUN).all(), text
    stop = [e.text for e in hil_log.read(log).events if "without a new SYNC" in e.text]
    assert stop and int(stop[-1].split("; ")[-1].split()[0]) >= 7 * len(SILENCES), stop



def test_a_lockstep_period_whose_feedback_comes_late_is_said_counted_and_refused_by_the_recorders(tmp_path):
    """Lockstep waits --feedback-timeout-ms (here 100) for a period's joint state + wrench after its SYNC; past
    that the cycle runs on the previous feedback, which the wall clock decided (a loaded machine stalling the
    robot between the two). The robot stalls 0.3 s after the SYNC of periods 150 and 151: the firmware says so
    once for the stretch (a WARN naming cycle 150), counts both cycles (TAO_IO_STATS.feedback_missed), its record
    shows exactly those two cycles without fresh feedback (of the peer's 300; the shutdown's hold after them is
    none), and a recording with that event is refused."""
    from host_policy.data import record
    from tao import rec_input_t
    import lcm

    late = (150, 151)
    peer, log, text = drive(tmp_path, bus(9), 300, lambda k: {"feedback_delay_s": 0.3} if k in late else {},
                            fw_args=("--feedback-timeout-ms", "100"))
    fl = hil_log.read(log)
    said = [e for e in fl.events if hil_log.LOCKSTEP_WATCHDOG_TEXTS[1] in e.text]
    assert [e.cycle for e in said] == [150], [(e.cycle, e.text) for e in fl.events]
    assert fl.stats[-1].feedback_missed == 2, fl.stats[-1]
    stale = [m.cycle for m in (rec_input_t.decode(e.data) for e in lcm.EventLog(log, "r")
                               if e.channel == "TAO_REC_INPUT") if not m.feedback_fresh and m.cycle < 300]
    assert stale == list(late), stale
    why = record.lockstep_broken(fl.events, [], 300)
    assert why is not None and "cycle 150" in why, why


def test_the_watchdog_words_the_recorders_look_for_are_the_firmwares():
    """taohil.hil_log.LOCKSTEP_WATCHDOG_TEXTS against the defines the firmware's events are built from: a reworded
    event would otherwise let a broken recording or trial through unnoticed."""
    import re
    from taohil.env import ROOT
    with open(os.path.join(ROOT, "firmware", "io", "include", "tao", "io_loop.h")) as f:
        defines = dict(re.findall(r'#define (IO_LOCKSTEP_\w+_TEXT) "([^"]+)"', f.read()))
    assert set(hil_log.LOCKSTEP_WATCHDOG_TEXTS) == {defines["IO_LOCKSTEP_CHUNK_TEXT"],
                                                    defines["IO_LOCKSTEP_FEEDBACK_TEXT"]}


# Last in the file: after the QEMU VM exits, this machine stalls both ends of a real-time run for tens of ms for
# a few seconds (measured: the silence test right after it stalled in its first two runs, every time).
@pytest.mark.vm
def test_over_real_vcan_a_robot_estop_faults_the_firmware_and_the_command_follows_the_arm(tmp_path, binaries):
    """The e-stop reaction and the watchdogs once over real SocketCAN (vcan0 in the QEMU VM, taohil/vm.py): the
    emulator and the firmware in lockstep, ESTOP_ROBOT active then released injected with can-utils' cansend
    (encoded here by cantools); candump records the bus. The firmware raises ROBOT_ESTOP while it lasts, commands
    where the arm is (to the bus's 1e-5 rad grid, twice) and sends ESTOP_FW active (the robot's reason echoed),
    then inactive on the release. Then the robot dies (the emulator killed): after the lockstep's SYNC timeout the
    firmware runs on its own clock, FEEDBACK_LOST 20 cycles after the last fresh feedback, and ROBOT_LINK once the
    heartbeat is 300 cycles overdue: the last one came 0-100 cycles before the last feedback, so 181-281 cycles
    after FEEDBACK_LOST (asserted with 3 cycles of slack for where the kill falls in a cycle); ESTOP_FW active
    again, reason WATCHDOG."""
    import os
    import re

    import taocan
    from hil_helpers import CONFIG, FIRMWARE, ROOT, SIM
    from taohil import vm as run_in_vm
    from taohil.episode import DEFAULT_SCENE

    reason = run_in_vm.availability()
    if reason:
        pytest.skip(f"QEMU vcan harness unavailable: {reason}")
    tx = taocan.E2eTx()
    frames = [tx.encode("ESTOP_ROBOT", {"ESTOP_ACTIVE": a, "ESTOP_REASON": a}) for a in (1, 0)]
    on, off = (f"{fid:03X}##1{data.hex().upper()}" for fid, data in frames)
    scene = os.path.relpath(DEFAULT_SCENE, ROOT)
    fw = (f"tao_firmware --config {os.path.relpath(CONFIG, ROOT)} --can socketcan:vcan0 --lcm memq:// --no-sync-policy "
          "--log $OUT/fw.lcmlog --telemetry-decimation 1 --sync-timeout-ms 5000 --feedback-timeout-ms 5000")
    sim = (f"tao_sim --scene {scene} --seed 4 --can socketcan:vcan0 --mode lockstep --lcm memq:// "
           "--lockstep-timeout-ms 10000 --quiet --cameras off")  # the VM has no Mesa (EGL)
    # After the kill: wait for the firmware's ROBOT_LINK fault event (its stderr, unbuffered) up to 90 s rather
    # than a fixed time: the emulated VM runs far slower than real time when the host is loaded (a fixed 8 s
    # missed it once in a full test run).
    cmd = (f"candump -L vcan0,001:7FF > $OUT/estop_fw.log & CD=$!; {fw} 2> $OUT/fw.err & FW=$!; sleep 1; {sim} & SIM=$!; "
           f"sleep 6; cansend vcan0 {on}; sleep 4; cansend vcan0 {off}; sleep 3; kill -KILL $SIM; "
           "for i in $(seq 360); do grep -q ROBOT_LINK $OUT/fw.err && break; sleep 0.25; done; sleep 1; "
           "kill -TERM $FW; wait $FW; echo fw=$? > $OUT/fw.rc; kill $CD")
    files = [FIRMWARE, SIM, CONFIG, os.path.join(ROOT, scene), os.path.join(ROOT, "urdf")]
    rc = run_in_vm.run(files, cmd, str(tmp_path / "vm"), timeout_s=300)
    console = open(tmp_path / "vm" / "console.log").read()[-3000:]
    assert rc == 0, console
    tel = telemetry(str(tmp_path / "vm" / "fw.lcmlog"))
    stopped = np.flatnonzero((tel.faults & FAULT_ROBOT_ESTOP) != 0)
    assert stopped.size > 10, ("the e-stop was seen", console)
    assert np.all(np.diff(stopped) == 1), "raised on every cycle from the first frame to the release"
    assert np.all(tel.mode[stopped[0]:] == MODE_FAULT)
    assert np.max(np.abs(tel.q_cmd[stopped] - tel.q[stopped])) <= QUANT, "the command is where the arm is"
    lost = np.flatnonzero(tel.faults & FAULT_FEEDBACK_LOST)
    link = np.flatnonzero(tel.faults & FAULT_ROBOT_LINK)
    fw_err = open(tmp_path / "vm" / "fw.err").read()[-2000:] if os.path.exists(tmp_path / "vm" / "fw.err") else ""
    assert lost.size and link.size, ("the watchdogs after the robot died", fw_err, console)
    assert 178 <= tel.cycle[link[0]] - tel.cycle[lost[0]] <= 283, (tel.cycle[lost[0]], tel.cycle[link[0]])
    est = [re.search(r"001##\d([0-9A-F]{16})", ln) for ln in open(tmp_path / "vm" / "estop_fw.log")]
    pairs = [(int(m.group(1)[6:8], 16), int(m.group(1)[8:10], 16)) for m in est if m]  # bytes 3, 4: ACTIVE, REASON
    release = [i for i, (a, _) in enumerate(pairs) if a == 0]
    assert len(release) == 1 and release[0] > 0, pairs
    assert all(p == (1, 1) for p in pairs[:release[0]]), pairs          # the robot's e-stop, its reason echoed
    assert pairs[release[0] + 1:] and all(p == (1, 2) for p in pairs[release[0] + 1:]), pairs   # WATCHDOG
