"""udp bus from Python (taocan.UdpBus, a python-can bus) and its interoperability with the C transport.
Runs in the loopback-only network namespace of make test (scripts/netns.sh)."""
import os
import subprocess
import sys

import can
import pytest

import taocan
from taohil.env import ROOT

WAIT_S = 2.0  # bounds a failing test only; loopback delivery takes microseconds


def spec(k: int) -> str:
    port = 45000 + (os.getpid() % 2000) * 4 + k  # per-process groups: parallel test runs never mix
    return f"udp:py{k}@239.255.98.{10 + k}:{port}"


def test_name_mapping_matches_the_c_transport():
    assert taocan.udp_group("vcan0") == ("239.255.67.1", 42001)
    assert taocan.udp_group("vcan1") == ("239.255.67.2", 42002)
    g, p = taocan.udp_group("right_arm")
    assert g.startswith("239.255.67.") and 101 <= p - 42000 <= 250
    for bad in ("tcp:vcan0", "udp:vcan0@10.1.1.1:5", "udp:a b", "udp:vcan0@239.255.1.1:0"):
        with pytest.raises(ValueError):
            taocan.parse_spec(bad)


def test_three_python_nodes_receive_each_others_frames_but_not_their_own():
    nodes = [taocan.UdpBus(spec(0)) for _ in range(3)]
    try:
        for i, n in enumerate(nodes):
            n.send(can.Message(arbitration_id=0x300 + i, is_extended_id=False, is_fd=True, data=bytes([i] * 12)))
        for i, n in enumerate(nodes):
            got = sorted(n.recv(WAIT_S).arbitration_id for _ in range(2))
            assert got == sorted(0x300 + k for k in range(3) if k != i)
            assert n.recv(0.05) is None
    finally:
        for n in nodes:
            n.shutdown()


def test_python_and_c_nodes_share_one_bus(vm_check):
    bus = taocan.UdpBus(spec(1))
    try:
        # C sends 7 protocol frames (one of every kind); Python receives and classifies them all ok
        out = subprocess.run([vm_check, "send", spec(1), "7"], capture_output=True, text=True, timeout=20)
        assert out.returncode == 0
        rx = taocan.E2eRx()
        lines = out.stdout.split("\n")[:7]
        for line in lines:
            m = bus.recv(WAIT_S)
            assert m is not None
            assert taocan.to_candump(m, "py1") == "py1 " + line.split(" ", 1)[1]
            assert rx.decode(m.arbitration_id, bytes(m.data))[0] == "ok"
        # Python sends a cantools-encoded JOINT_CMD; the C receiver decodes it
        p = subprocess.Popen([vm_check, "recv", spec(1), "1", "3000"], stdout=subprocess.PIPE, text=True)
        fid, data = taocan.E2eTx().encode("JOINT_CMD", {"CMD_CYCLE": 9, "CMD_MODE": 1, "Q_CMD_J1": 0.5,
                                                        **{f"Q_CMD_J{i}": -0.25 for i in range(2, 8)}})
        msg = can.Message(arbitration_id=fid, is_extended_id=False, is_fd=True, bitrate_switch=True, data=data)
        for _ in range(30):  # until the C node is listening (it prints nothing before)
            bus.send(msg)
            if p.poll() is not None:
                break
            try:
                p.wait(0.1)
            except subprocess.TimeoutExpired:
                pass
        res = p.communicate(timeout=5)[0].split()
        assert res[:6] == ["ok", "JOINT_CMD", "cycle", "9", "mode", "1"]
        assert [float(x) for x in res[7:]] == [0.5] + [-0.25] * 6
    finally:
        bus.shutdown()


def test_python_can_finds_the_transport_by_name():
    taocan.register()
    a = can.Bus(interface="tao_udp", channel=spec(2))
    b = can.Bus(interface="tao_udp", channel=spec(2))
    try:
        a.send(can.Message(arbitration_id=0x42, is_extended_id=False, data=b"\x01\x02"))  # classical frame
        m = b.recv(WAIT_S)
        assert m.arbitration_id == 0x42 and not m.is_fd and bytes(m.data) == b"\x01\x02"
    finally:
        a.shutdown()
        b.shutdown()


def test_dump_and_send_tools_talk_over_the_bus(tmp_path):
    py, root = sys.executable, ROOT  # the tools by path, as people run them
    dump = subprocess.Popen([py, "tools/can_dump.py", spec(3), "--decode", "-n", "2", "-t", "10"], cwd=root,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # wait for the dump to listen (it says so on stderr), then send two frames: DBC-encoded + raw
    assert "listening" in dump.stderr.readline()
    subprocess.run([py, "tools/can_send.py", spec(3), "--msg", "SYNC", "SYNC_CYCLE=41"], cwd=root, check=True)
    subprocess.run([py, "tools/can_send.py", spec(3), "080##1" + "00" * 8], cwd=root, check=True)
    out = dump.communicate(timeout=20)[0].splitlines()
    assert "ok SYNC" in out[0] and "SYNC_CYCLE=41" in out[0]
    assert "corrupted" in out[1]  # all-zero payload: CRC cannot match


def _tx_packets():
    """tx packets per interface of this process's network namespace (/proc/net/dev; /sys/class/net would show
    the namespace sysfs was mounted in)."""
    out = {}
    with open("/proc/net/dev") as f:
        for line in f.readlines()[2:]:
            dev, stats = line.split(":", 1)
            out[dev.strip()] = int(stats.split()[9])
    return out


@pytest.mark.skipif(os.environ.get("TAO_IN_NETNS") != "1", reason="needs the private netns of scripts/netns.sh")
def test_frames_travel_on_loopback_only():
    # In the test netns the only interface is lo: every datagram of the bus is counted there and nowhere else.
    before = _tx_packets()
    assert list(before) == ["lo"], f"unexpected interfaces in the test netns: {sorted(before)}"
    a, b = taocan.UdpBus(spec(0)), taocan.UdpBus(spec(0))
    try:
        for k in range(100):
            a.send(can.Message(arbitration_id=0x100 + k, is_extended_id=False, is_fd=True, data=bytes(8)))
        assert all(b.recv(WAIT_S) is not None for _ in range(100))
    finally:
        a.shutdown()
        b.shutdown()
    assert _tx_packets()["lo"] - before["lo"] >= 100
