"""Transport independence: a short lockstep episode over real SocketCAN (vcan0 in the QEMU VM of taohil/vm.py)
gives the firmware exactly the inputs, and makes it give exactly the commands, of the same episode on the udp
bus here — bit for bit. (No policy: Python is not in the VM; the core holds, the emulator's physics and sensor
noise still move every input.)"""
import os
import subprocess

import pytest

from hil_helpers import CONFIG, FIRMWARE, ROOT, SIM
from taohil import hil_log
from taohil.episode import DEFAULT_SCENE

CYCLES = 600
SCENE = os.path.relpath(DEFAULT_SCENE, ROOT)


def commands(can, log):
    sim = ["tao_sim", "--scene", SCENE, "--seed", "4", "--can", can, "--mode", "lockstep",
           "--lcm", "memq://", "--max-cycles", str(CYCLES), "--lockstep-timeout-ms", "10000", "--quiet",
           "--cameras", "off"]  # the VM has no Mesa (EGL), and the firmware never sees images
    fw = ["tao_firmware", "--config", os.path.relpath(CONFIG, ROOT), "--can", can, "--lcm", "memq://",
          "--no-sync-policy", "--cycles", str(CYCLES), "--log", log, "--quiet",
          # TCG runs at about 0.1x real time: the wall-clock bounds on SYNC and feedback must not fire there.
          "--sync-timeout-ms", "5000", "--feedback-timeout-ms", "5000"]
    return fw, sim


@pytest.mark.vm
def test_a_vcan_episode_equals_the_udp_episode_bit_for_bit(tmp_path, binaries):
    from taohil import vm as run_in_vm
    reason = run_in_vm.availability()
    if reason:
        pytest.skip(f"QEMU vcan harness unavailable: {reason}")
    # Here, on the udp bus.
    udp_log = str(tmp_path / "udp.lcmlog")
    fw, sim = commands("udp:vcan3", udp_log)
    fw[0], sim[0] = FIRMWARE, SIM  # here: the build's binaries; in the VM: the copies on PATH
    pf = subprocess.Popen(fw, cwd=ROOT)
    ps = subprocess.Popen(sim, cwd=ROOT, stdout=subprocess.DEVNULL)
    assert ps.wait(120) == 0 and pf.wait(30) == 0
    # In the VM, on vcan0 (PF_CAN raw sockets).
    fw, sim = commands("socketcan:vcan0", "$OUT/vcan.lcmlog")
    cmd = f"{' '.join(fw)} & FW=$!; {' '.join(sim)}; wait $FW; echo fw=$?"
    files = [FIRMWARE, SIM, CONFIG, os.path.join(ROOT, SCENE), os.path.join(ROOT, "urdf")]
    rc = run_in_vm.run(files, cmd, str(tmp_path / "vm"), timeout_s=240)
    assert rc == 0, open(tmp_path / "vm" / "console.log").read()[-3000:]
    vcan_log = str(tmp_path / "vm" / "vcan.lcmlog")
    n = hil_log.record_digest(udp_log)[1]
    assert n == 2 * CYCLES, "an input and an output per cycle, no chunk"
    assert hil_log.first_difference(udp_log, vcan_log) is None
