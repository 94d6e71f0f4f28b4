"""Real SocketCAN, tested in a VM: Debian's kernel under QEMU TCG with vcan0/vcan1 (taohil/vm.py; its front end
is tools/vm/run_in_vm.py).

Inside the VM: can_vm_check selftest (transport + protocol over PF_CAN raw sockets), then interoperability with
can-utils both ways: candump sees exactly the frames the project sends, and a frame encoded here by cantools
and injected with cansend is decoded by the C receiver. Skips (with the reason) where the VM cannot run."""
import os
import subprocess

import pytest

import taocan
from taohil import vm as run_in_vm
from taohil.env import ROOT, build_dir

BUILD = build_dir()
VM_TIMEOUT_S = 150  # boot ~6 s + checks; TCG on a loaded 2-core box can be several times slower

pytestmark = pytest.mark.vm


@pytest.fixture(scope="module")
def vm_run(tmp_path_factory):
    reason = run_in_vm.availability()
    if reason and "kernel" in reason:
        # build/ was cleaned after set-up: fetch the kernel again (idempotent hook, apt-get download)
        subprocess.run(["bash", os.path.join(ROOT, "scripts", "setup.d", "50-can.sh")], timeout=300)
        reason = run_in_vm.availability()
    if reason:
        pytest.skip(f"QEMU vcan harness cannot run here: {reason}")
    check = os.path.join(BUILD, "can_proto", "tests", "can_vm_check")
    if not os.access("/sbin/tc", os.X_OK):
        pytest.skip("QEMU vcan harness: /sbin/tc (apt package iproute2) missing")
    if not os.access(check, os.X_OK):
        pytest.fail(f"{check} not built")
    fid, data = taocan.E2eTx().encode("JOINT_CMD", {"CMD_CYCLE": 77, "CMD_MODE": 1, "Q_CMD_J1": 1.25,
                                                    **{f"Q_CMD_J{i}": -0.5 for i in range(2, 8)}})
    inject = f"{fid:03X}##1{data.hex().upper()}"
    cmd = " ; ".join([
        "can_vm_check selftest vcan0 vcan1 > $OUT/selftest.txt; echo $? > $OUT/selftest.rc",
        # can-utils sees the project's frames: candump listens while the project sends one of every message
        "candump -L -n 7 vcan0 > $OUT/candump.log & sleep 1; can_vm_check send socketcan:vcan0 7 > $OUT/sent.log; wait",
        # the project's receiver decodes a cantools-encoded frame sent by cansend
        f"(can_vm_check recv socketcan:vcan1 1 5000 > $OUT/recv.log &) ; sleep 1; cansend vcan1 {inject}; sleep 1",
        # a full tx queue: a token-bucket qdisc on vcan1 drops what it cannot queue and the kernel says ENOBUFS,
        # as with a real controller; every such send must be a counted TXFULL (iproute2 tc by path: the bare
        # name would run busybox's applet)
        "/work/tc qdisc add dev vcan1 root tbf rate 100kbit burst 2000 limit 2000",
        "can_vm_check txfull socketcan:vcan1 5000 > $OUT/txfull.txt; echo $? > $OUT/txfull.rc",
    ])
    out = str(tmp_path_factory.mktemp("vm"))
    rc = run_in_vm.run([check, "/sbin/tc"], cmd, out, timeout_s=VM_TIMEOUT_S, modules=["sch_tbf"])
    if rc == 4:
        pytest.fail(f"VM did not finish: console in {out}/console.log")
    return out


def read(out, name):
    with open(os.path.join(out, name)) as f:
        return f.read()


def test_transport_and_protocol_selftest_passes_over_real_socketcan(vm_run):
    text = read(vm_run, "selftest.txt")
    assert "FAIL" not in text, text
    for name in ("auto_chooses_socketcan", "three_nodes_each_receive_the_other_two", "two_buses_stay_apart",
                 "kernel_filter_passes_only_listed_ids", "every_message_round_trips_over_socketcan",
                 "corrupted_frame_detected", "repeated_frame_detected", "classical_frame_rejected",
                 "burst_send_is_ok_or_counted_txfull"):
        assert f"PASS {name}" in text
    assert read(vm_run, "selftest.rc").strip() == "0"


def test_candump_sees_exactly_the_frames_the_project_sends(vm_run):
    sent = read(vm_run, "sent.log").split("\n")[:7]
    # candump -L: "(t) vcan0 ID##F<data>"; F may carry the kernel's FDF bit (0x4): compare BRS/ESI only
    dumped = []
    for line in read(vm_run, "candump.log").strip().splitlines():
        iface, frame = line.split()[1:3]
        ident, rest = frame.split("##")
        dumped.append(f"{iface} {ident}##{int(rest[0], 16) & 3:X}{rest[1:]}")
    assert dumped == sent
    assert len(sent) == 7


def test_a_cansend_frame_encoded_by_cantools_is_decoded_by_the_c_receiver(vm_run):
    res = read(vm_run, "recv.log").split()
    assert res[:6] == ["ok", "JOINT_CMD", "cycle", "77", "mode", "1"]
    assert [float(x) for x in res[7:]] == [1.25] + [-0.5] * 6


def test_a_full_tx_queue_is_a_counted_event_not_an_error(vm_run):
    # "sent 67 full 4933 errors 0 stats_tx 67 stats_full 4933": the return codes and the counters agree
    words = read(vm_run, "txfull.txt").split()
    fields = dict(zip(words[0::2], (int(w) for w in words[1::2])))
    assert fields["full"] > 0, "the qdisc should have dropped part of a 5000-frame burst"
    assert fields["sent"] > 0 and fields["errors"] == 0
    assert fields["sent"] + fields["full"] == 5000
    assert (fields["stats_tx"], fields["stats_full"]) == (fields["sent"], fields["full"])
    assert read(vm_run, "txfull.rc").strip() == "0"
