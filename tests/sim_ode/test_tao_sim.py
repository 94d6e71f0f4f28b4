"""tao_sim end to end: the binary's CLI, its CAN frames decoded independently (cantools from the DBC, CRC by
binascii), the lockstep handshake against a Python firmware stand-in on the udp bus, the LCM ground truth, and
the real firmware binary when it is built. Runs inside the loopback netns (make test wraps pytest in it)."""
import binascii
import os
import select
import socket
import struct
import subprocess
import time

import pytest

from taohil import env
from taohil.env import LCM_URL, in_netns

ROOT = str(env.ROOT)
BUILD = env.build_dir()
TAO_SIM = os.path.join(BUILD, "sim_ode", "tao_sim")
SCENES = os.path.join(ROOT, "sim_ode", "scenes")
DBC = os.path.join(ROOT, "can_proto", "g1_arm.dbc")

pytestmark = pytest.mark.skipif(not os.path.exists(TAO_SIM), reason="tao_sim not built (needs can_proto)")


def test_help_is_readable_and_bad_arguments_are_refused():
    out = subprocess.run([TAO_SIM, "--help"], capture_output=True, text=True, timeout=10)
    assert out.returncode == 0
    for flag in ("--scene", "--seed", "--can", "--mode", "--duration", "--lcm", "--log", "lockstep", "realtime"):
        assert flag in out.stdout
    assert subprocess.run([TAO_SIM], capture_output=True, timeout=10).returncode == 2
    bad = subprocess.run([TAO_SIM, "--scene", os.path.join(SCENES, "table.toml"), "--mode", "warp"],
                         capture_output=True, timeout=10)
    assert bad.returncode == 2
    # An LCM URL that could leave the host is refused before anything is opened.
    far = subprocess.run([TAO_SIM, "--scene", os.path.join(SCENES, "table.toml"), "--lcm", LCM_URL.replace("ttl=0", "ttl=1")],
                         capture_output=True, text=True, timeout=10)
    assert far.returncode == 2 and "refusing" in far.stderr


def test_a_broken_scene_file_is_an_error_with_the_key_not_a_crash(tmp_path):
    scene = tmp_path / "bad.toml"
    scene.write_text('[physics]\ndt_control = 0.001\nsubstepz = 2\n')
    out = subprocess.run([TAO_SIM, "--scene", str(scene)], capture_output=True, text=True, timeout=10)
    assert out.returncode == 2
    assert "physics.substepz" in out.stderr


class UdpBus:
    """The project's udp CAN bus (can_proto/include/tao/can_transport.h) from Python: one datagram = one Linux
    struct canfd_frame (can_id u32, len u8, flags u8, 2 reserved, 64 data bytes)."""

    def __init__(self, group, port):
        self.rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
        self.rx.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.rx.bind((group, port))
        mreq = socket.inet_aton(group) + socket.inet_aton("127.0.0.1")
        self.rx.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, mreq)
        self.tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
        self.tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
        self.tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
        self.tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton("127.0.0.1"))
        self.tx.bind(("127.0.0.1", 0))
        self.tx.connect((group, port))
        self.own_port = self.tx.getsockname()[1]

    def send(self, can_id, data):
        self.tx.send(struct.pack("<IBBBB", can_id, len(data), 0x04 | 0x01, 0, 0) + data.ljust(64, b"\0"))

    def recv(self, timeout):
        """(can_id, payload) or None on timeout; our own datagrams are skipped."""
        end = time.monotonic() + timeout
        while True:
            left = end - time.monotonic()
            if left <= 0 or not select.select([self.rx], [], [], left)[0]:
                return None
            pkt, src = self.rx.recvfrom(128)
            if src[1] == self.own_port:
                continue
            can_id, n = struct.unpack_from("<IB", pkt)
            return can_id, pkt[8:8 + n]


def e2e_crc(can_id, payload):
    """CRC-16/CCITT-FALSE over (ID low, ID high, payload[2:]): the DBC's E2E_CRC (crc_hqx is that CRC)."""
    return binascii.crc_hqx(bytes([can_id & 0xFF, (can_id >> 8) & 0xFF]) + bytes(payload[2:]), 0xFFFF)


class FirmwareStandIn:
    """The firmware's half of the handshake from the DBC alone: decodes with cantools, checks every CRC and
    counter, answers each SYNC with JOINT_CMD."""

    def __init__(self, bus):
        import cantools
        self.db = cantools.database.load_file(DBC)
        self.bus = bus
        self.counters = {}
        self.tx_counter = {}
        self.crc_errors = 0
        self.counter_gaps = 0

    def receive(self, timeout):
        got = self.bus.recv(timeout)
        if got is None:
            return None
        can_id, payload = got
        msg = self.db.get_message_by_frame_id(can_id)
        sig = msg.decode(payload, decode_choices=False)
        if sig["E2E_CRC"] != e2e_crc(can_id, payload):
            self.crc_errors += 1
        last = self.counters.get(can_id)
        if last is not None and sig["E2E_COUNTER"] != (last + 1) % 256:
            self.counter_gaps += 1
        self.counters[can_id] = sig["E2E_COUNTER"]
        return msg.name, sig

    def send(self, name, **signals):
        msg = self.db.get_message_by_name(name)
        c = self.tx_counter.get(name, 0)
        self.tx_counter[name] = (c + 1) % 256
        data = bytearray(msg.encode({"E2E_CRC": 0, "E2E_COUNTER": c, **signals}))
        crc = e2e_crc(msg.frame_id, data)
        data[0], data[1] = crc & 0xFF, crc >> 8
        self.bus.send(msg.frame_id, bytes(data))


def run_sim(args, **kw):
    return subprocess.Popen([TAO_SIM, "--quiet"] + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


@pytest.mark.skipif(not in_netns(), reason="needs the loopback netns (scripts/netns.sh)")
def test_lockstep_handshake_with_frames_decoded_from_the_dbc(tmp_path):
    import lcm
    from tao import sim_episode_t, sim_truth_t

    group, port = "239.255.68.31", 42331
    bus = UdpBus(group, port)
    fw = FirmwareStandIn(bus)
    truths, episodes = [], []
    lc = lcm.LCM(LCM_URL)
    lc.subscribe("TAO_SIM_TRUTH", lambda ch, data: truths.append(sim_truth_t.decode(data)))
    lc.subscribe("TAO_SIM_EPISODE", lambda ch, data: episodes.append(sim_episode_t.decode(data)))
    periods = 300
    log = tmp_path / "sim.csv"
    sim = run_sim(["--scene", os.path.join(SCENES, "compliant_surface.toml"), "--can", f"udp:py@{group}:{port}",
                   "--max-cycles", str(periods), "--seed", "5", "--log", str(log), "--truth-every", "10",
                   "--lockstep-timeout-ms", "10000"])  # a loaded machine must not turn a slow answer into a fault
    try:
        q0 = [0.8376, -0.6519, -0.2373, 1.1103, 0.8930, 1.6900, 0.0]  # the scene's q0
        target = list(q0)
        target[6] += 0.02  # joint 7 turns the eraser about its own axis: the press depth stays
        k_seen, state, answered = [], None, 0
        while answered < periods:
            got = fw.receive(5.0)
            assert got is not None, f"no frame after {len(k_seen)} periods"
            name, sig = got
            if name == "JOINT_STATE":
                state = sig
            elif name == "WRENCH":
                wrench = sig
                assert state is not None and state["STATE_CYCLE"] == sig["WRENCH_CYCLE"] == k_seen[-1] % 256
                fw.send("JOINT_CMD", CMD_CYCLE=k_seen[-1] % 256, CMD_MODE=1,
                        **{f"Q_CMD_J{j + 1}": target[j] for j in range(7)})
                answered += 1
            elif name == "SYNC":
                assert sig["SYNC_MODE"] == 1  # lockstep
                k_seen.append(sig["SYNC_CYCLE"])
            while lc.handle_timeout(0) > 0:
                pass
        _, err = sim.communicate(timeout=20)
    finally:
        if sim.poll() is None:
            sim.kill()
    assert sim.returncode == 0, err
    assert k_seen == list(range(periods))  # one period per command, none skipped or repeated
    assert fw.crc_errors == 0 and fw.counter_gaps == 0
    assert f"commands ok {periods}, stale 0" in err
    # Tracking through the codec: 0.3 s at kp = 60/s settles the 0.02 rad step (1e-5 rad on the wire).
    assert abs(state["Q_J7"] - target[6]) < 3e-5
    # The eraser presses the 2000 N/m pad ~5 mm deep: ~10 N up along the tool axis (the sensor's -z) against
    # the tool's 2.55 N weight (+z, the axis points down): F_z ~ 2.55 - 10 N.
    assert 5.0 < -wrench["FZ"] < 12.0
    # The CSV log has one line per period.
    assert len(log.read_text().splitlines()) == periods + 1
    t_end = time.monotonic() + 2
    while time.monotonic() < t_end and lc.handle_timeout(100) > 0:
        pass
    assert truths, "no TAO_SIM_TRUTH on LCM"
    pad = [o for o in truths[-1].objects if o.name == "pad"][0]
    assert pad.in_contact and pad.robot_contact and pad.force_world[2] < -5.0
    assert episodes and episodes[0].kind == sim_episode_t.KIND_START and episodes[0].seed == 5


@pytest.mark.skipif(not in_netns(), reason="needs the loopback netns (scripts/netns.sh)")
def test_the_same_seed_and_command_stream_give_bit_identical_logs(tmp_path):
    """Lockstep over the bus twice with the same seed: the CSV logs (%.17g, bit-exact) are identical."""
    logs = []
    for run in range(2):
        group, port = "239.255.68.32", 42332
        bus = UdpBus(group, port)
        fw = FirmwareStandIn(bus)
        log = tmp_path / f"run{run}.csv"
        # Every period answered (lost commands and the hold/fault they cause: sim_ode/tests/robot_test.cpp); a
        # generous timeout so a loaded machine never turns a slow answer into a fault that differs between runs.
        sim = run_sim(["--scene", os.path.join(SCENES, "table.toml"), "--can", f"udp:py@{group}:{port}",
                       "--max-cycles", "200", "--seed", "11", "--log", str(log), "--lcm", "none",
                       "--lockstep-timeout-ms", "10000"])
        k = None
        served = 0
        while served < 200:
            got = fw.receive(5.0)
            assert got is not None
            name, sig = got
            if name == "SYNC":
                k = sig["SYNC_CYCLE"]
            elif name == "WRENCH":
                q = [0.8376, -0.6519, -0.2373, 1.1103, 0.8930, 1.6900, 0.0]
                q[2] += 0.1 * min(1.0, k / 100.0)
                fw.send("JOINT_CMD", CMD_CYCLE=k % 256, CMD_MODE=1, **{f"Q_CMD_J{j + 1}": q[j] for j in range(7)})
                served += 1
        sim.communicate(timeout=30)
        logs.append(log.read_text())
    assert len(logs[0].splitlines()) == 201
    assert logs[0] == logs[1]


FIRMWARE = os.path.join(BUILD, "firmware", "tao_firmware")


@pytest.mark.skipif(not os.path.exists(FIRMWARE), reason="tao_firmware not built")
@pytest.mark.skipif(not in_netns(), reason="needs the loopback netns (scripts/netns.sh)")
def test_the_emulator_and_the_firmware_binary_run_in_lockstep_on_the_udp_bus():
    bus = "udp:vcan0@239.255.68.33:42333"
    fw = subprocess.Popen([FIRMWARE, "--config", os.path.join(ROOT, "config", "default.toml"), "--can", bus,
                           "--lockstep", "--no-sync-policy", "--quiet", "--telemetry-decimation", "0"],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(0.3)
        sim = run_sim(["--scene", os.path.join(SCENES, "table.toml"), "--can", bus, "--max-cycles", "1000",
                       "--lockstep-timeout-ms", "10000"])
        _, err = sim.communicate(timeout=60)
    finally:
        fw.terminate()
        fw.communicate(timeout=10)
    assert sim.returncode == 0, err
    assert "commands ok 1000, stale 0" in err, err
    assert "lockstep timeouts 0" in err, err
