"""Run a command inside a QEMU VM whose kernel has real SocketCAN (vcan0, vcan1, ... up), bring its files back.

The host kernel here has no CAN. This boots Debian's own kernel (linux-image-amd64, unpacked into
build/vm-kernel/ by scripts/setup.d/50-can.sh) under QEMU TCG with a busybox initramfs that carries:
  - the CAN modules (can-dev, vcan, can, can-raw: that load order, vcan needs can-dev and can-raw needs can),
  - candump/cansend/cangen from can-utils, and any extra kernel modules named by --modules,
  - every --files path (binaries get the shared libraries ldd lists, at the same absolute paths),
and runs --cmd with `sh -c` in /work, with $OUT=/out. Everything the command writes under $OUT comes back to
--out on the host (a tar, base64 on the serial console between markers: no 9p/virtio modules needed).

    tools/vm/run_in_vm.py --files build/release/can_proto/tests/can_vm_check \\
        --cmd 'can_vm_check selftest > $OUT/selftest.txt' --out build/vm-out

Exit status: the command's own status inside the VM; 3 when the VM could not run (no qemu, no kernel), 4 on
timeout or when the VM died before the result markers. Paths under the repository keep their relative path
under /work (build/release/x -> /work/build/release/x); executables are also linked into /work/bin (on PATH).
"""
from __future__ import annotations

import argparse
import base64
import io
import os
import re
import shlex
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time

from . import env

ROOT = str(env.ROOT)  # a string: paths under it are matched by prefix
KERNEL_DIR = os.path.join(ROOT, "build", "vm-kernel", "root")
CAN_MODULES = ("kernel/drivers/net/can/dev/can-dev.ko", "kernel/drivers/net/can/vcan.ko",
               "kernel/net/can/can.ko", "kernel/net/can/can-raw.ko")
CAN_UTILS = ("candump", "cansend", "cangen")
BEGIN, END, RC = "TAO_VM_OUT_BEGIN", "TAO_VM_OUT_END", "TAO_VM_RC="
QEMU = "qemu-system-x86_64"


class VmUnavailable(RuntimeError):
    """The VM cannot run on this machine (the reason is the message)."""


def find_kernel() -> tuple[str, str]:
    """(vmlinuz path, modules dir) of the unpacked Debian kernel, or VmUnavailable with the reason."""
    boot = os.path.join(KERNEL_DIR, "boot")
    images = sorted(f for f in os.listdir(boot) if f.startswith("vmlinuz-")) if os.path.isdir(boot) else []
    if not images:
        raise VmUnavailable(f"no Debian kernel unpacked in {KERNEL_DIR} (run scripts/setup.d/50-can.sh)")
    version = images[-1][len("vmlinuz-"):]
    mods = os.path.join(KERNEL_DIR, "lib", "modules", version)
    for m in CAN_MODULES:
        if not os.path.exists(os.path.join(mods, m)):
            raise VmUnavailable(f"kernel {version} has no {m}")
    return os.path.join(boot, images[-1]), mods


def availability() -> str | None:
    """None when the VM can run here, else the reason it cannot (for a test skip)."""
    if shutil.which(QEMU) is None:
        return f"{QEMU} not installed (apt package qemu-system-x86)"
    if shutil.which("busybox") is None:
        return "busybox not installed (apt package busybox-static)"
    try:
        find_kernel()
    except VmUnavailable as e:
        return str(e)
    return None


def shared_libs(path: str) -> list[str]:
    """Absolute paths of the shared libraries (and the loader) a dynamic ELF needs; [] for anything else."""
    with open(path, "rb") as f:
        if f.read(4) != b"\x7fELF":
            return []
    out = subprocess.run(["ldd", path], capture_output=True, text=True).stdout
    libs = []
    for line in out.splitlines():
        m = re.search(r"(/\S+)\s+\(0x", line)
        if m and os.path.exists(m.group(1)):
            libs.append(m.group(1))
    return libs


def copy_in(src: str, root: str, rel: str) -> None:
    dst = os.path.join(root, rel.lstrip("/"))
    os.makedirs(os.path.dirname(dst), exist_ok=True)
    shutil.copy2(os.path.realpath(src), dst)


def find_module(mods: str, name: str) -> str:
    """Path of kernel module `name` (e.g. "sch_tbf") in the unpacked kernel's module tree."""
    for d, _, fs in os.walk(os.path.join(mods, "kernel")):
        if name + ".ko" in fs:
            return os.path.join(d, name + ".ko")
    raise VmUnavailable(f"kernel has no module {name}")


def init_script(cmd: str, nvcan: int, extra_modules: list[str]) -> str:
    vcans = " ".join(f"vcan{i}" for i in range(nvcan))
    mods = " ".join("/lib/modules/can/" + os.path.basename(m) for m in CAN_MODULES)
    mods += "".join(f" /lib/modules/can/{m}.ko" for m in extra_modules)
    return f"""#!/bin/busybox sh
/bin/busybox --install -s /bin
export PATH=/work/bin:/bin
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev
mount -t tmpfs tmp /tmp
for m in {mods}; do insmod $m || echo "TAO_VM: insmod $m failed"; done
ip link set lo up
for i in {vcans}; do ip link add dev $i type vcan && ip link set $i up || echo "TAO_VM: $i failed"; done
mkdir -p /out
export OUT=/out
cd /work
echo TAO_VM_READY
sh -c {shlex.quote(cmd)} > /out/vm_stdout.txt 2>&1
rc=$?
cat /out/vm_stdout.txt
echo {RC}$rc
echo {BEGIN}
tar -C /out -czf - . | base64
echo {END}
poweroff -f
"""


def build_initramfs(work: str, files: list[str], cmd: str, nvcan: int, extra_modules: list[str]) -> str:
    _, mods = find_kernel()
    root = os.path.join(work, "root")
    for d in ("bin", "proc", "sys", "dev", "tmp", "work/bin", "lib/modules/can", "out"):
        os.makedirs(os.path.join(root, d), exist_ok=True)
    shutil.copy2(shutil.which("busybox"), os.path.join(root, "bin", "busybox"))
    for m in CAN_MODULES:
        shutil.copy2(os.path.join(mods, m), os.path.join(root, "lib/modules/can", os.path.basename(m)))
    for m in extra_modules:
        shutil.copy2(find_module(mods, m), os.path.join(root, "lib/modules/can", m + ".ko"))
    libs: set[str] = set()
    binaries = [shutil.which(u) for u in CAN_UTILS if shutil.which(u)]
    for b in binaries:
        copy_in(b, root, "work/bin/" + os.path.basename(b))
        libs.update(shared_libs(b))
    for spec in files:
        src = os.path.abspath(spec)
        if not os.path.exists(src):
            raise FileNotFoundError(spec)
        walk = [src] if os.path.isfile(src) else [os.path.join(d, f) for d, _, fs in os.walk(src) for f in fs]
        for path in walk:
            rel = os.path.relpath(path, ROOT) if path.startswith(ROOT + os.sep) else os.path.basename(path)
            copy_in(path, root, "work/" + rel)
            if os.access(path, os.X_OK) and os.path.isfile(path):
                libs.update(shared_libs(path))
                link = os.path.join(root, "work/bin", os.path.basename(path))
                if not os.path.exists(link):
                    os.symlink("/work/" + rel, link)
    for lib in libs:
        copy_in(lib, root, lib)
    with open(os.path.join(root, "init"), "w") as f:
        f.write(init_script(cmd, nvcan, extra_modules))
    os.chmod(os.path.join(root, "init"), 0o755)
    image = os.path.join(work, "initramfs.cpio.gz")
    listing = subprocess.run(["find", "."], cwd=root, capture_output=True, check=True).stdout
    cpio = subprocess.run(["busybox", "cpio", "-o", "-H", "newc"], cwd=root, input=listing,
                          capture_output=True, check=True).stdout
    with open(image, "wb") as f:
        f.write(__import__("gzip").compress(cpio, compresslevel=1))
    return image


def run(files: list[str], cmd: str, out_dir: str, timeout_s: float = 120.0, nvcan: int = 2,
        mem_mb: int = 512, log=None, modules: list[str] = ()) -> int:
    """Boot, run cmd, extract $OUT into out_dir. Returns the command's status (see the module doc)."""
    reason = availability()
    if reason:
        raise VmUnavailable(reason)
    vmlinuz, _ = find_kernel()
    os.makedirs(out_dir, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="tao-vm-") as work:
        image = build_initramfs(work, files, cmd, nvcan, list(modules))
        argv = [QEMU, "-accel", "tcg", "-cpu", "max", "-m", str(mem_mb), "-smp", "1", "-nographic",
                "-no-reboot", "-nic", "none", "-kernel", vmlinuz, "-initrd", image,
                "-append", "console=ttyS0 quiet loglevel=3 panic=-1 rdinit=/init"]
        t0 = time.monotonic()
        try:
            p = subprocess.run(argv, capture_output=True, timeout=timeout_s, stdin=subprocess.DEVNULL)
            console = p.stdout.decode(errors="replace")
        except subprocess.TimeoutExpired as e:
            console = (e.stdout or b"").decode(errors="replace")
            with open(os.path.join(out_dir, "console.log"), "w") as f:
                f.write(console)
            if log:
                log(f"VM timed out after {timeout_s:.0f} s; console in {out_dir}/console.log")
            return 4
        with open(os.path.join(out_dir, "console.log"), "w") as f:
            f.write(console)
        if log:
            log(f"VM ran {time.monotonic() - t0:.1f} s")
        m = re.search(RC + r"(\d+)", console)
        b = console.find(BEGIN)
        e = console.find(END, b)
        if not m or b < 0 or e < 0:
            if log:
                log(f"VM gave no result markers; console in {out_dir}/console.log")
            return 4
        blob = base64.b64decode("".join(console[b + len(BEGIN):e].split()))
        with tarfile.open(fileobj=io.BytesIO(blob), mode="r:gz") as tar:
            tar.extractall(out_dir, filter="data")
        return int(m.group(1))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--files", nargs="*", default=[], help="files/folders to carry into /work")
    ap.add_argument("--cmd", required=True, help="shell command run in /work inside the VM ($OUT = /out)")
    ap.add_argument("--out", default=os.path.join(ROOT, "build", "vm-out"), help="host folder for $OUT")
    ap.add_argument("--timeout", type=float, default=120.0, help="wall-clock limit of the VM [s]")
    ap.add_argument("--vcan", type=int, default=2, help="number of vcan interfaces (vcan0..)")
    ap.add_argument("--mem", type=int, default=512, help="VM memory [MiB]")
    ap.add_argument("--modules", nargs="*", default=[], help="extra kernel modules to load (e.g. sch_tbf)")
    a = ap.parse_args()
    try:
        rc = run(a.files, a.cmd, a.out, a.timeout, a.vcan, a.mem, log=lambda s: print("[vm]", s, file=sys.stderr),
                 modules=a.modules)
    except VmUnavailable as e:
        print(f"[vm] cannot run: {e}", file=sys.stderr)
        return 3
    out = os.path.join(a.out, "vm_stdout.txt")
    if os.path.exists(out):
        sys.stdout.write(open(out).read())
    print(f"[vm] exit status {rc}; outputs in {a.out}", file=sys.stderr)
    return rc

