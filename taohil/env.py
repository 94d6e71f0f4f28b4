"""What every Python process of the project agrees on: where the repository and the build are, the LCM URL, and
the private network namespace that multi-process runs live in.

    from taohil.env import LCM_URL, ROOT, build_dir, ensure_netns

The generated LCM bindings (package ``tao``, written by lcm-gen into ``<build>/lcmtypes/python``) are found
through a ``.pth`` file in the venv (:func:`install_lcmtypes_pth`, run by ``scripts/setup.sh``): it adds the
bindings of the build :func:`build_dir` names, so ``TAO_BUILD_DIR`` selects them as it selects the libraries.
"""
from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]  # the repository
BUILD_ENV = "TAO_BUILD_DIR"
DEFAULT_BUILD = ROOT / "build" / "release"
# LCM on loopback only (DEVELOPERS.md): ttl=0 keeps every datagram on this host, netns.sh on its loopback.
LCM_URL = "udpm://239.255.76.67:7667?ttl=0"
NETNS_ENV = "TAO_IN_NETNS"  # set to 1 by scripts/netns.sh
LCMTYPES_PTH = "tao_lcmtypes.pth"


def commit_id() -> str:
    """The code a result was made with: HEAD of the repository, "-dirty" if tracked files differ from it;
    "unknown" outside a git checkout."""
    def git(*args) -> str:
        try:
            return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip()
        except (OSError, subprocess.CalledProcessError):
            return ""
    head = git("rev-parse", "HEAD") or "unknown"
    return head + ("-dirty" if git("status", "--porcelain", "--untracked-files=no") else "")


def build_dir() -> Path:
    """The CMake build whose programs, libraries and LCM bindings are used: $TAO_BUILD_DIR, default
    <repo>/build/release."""
    return Path(os.environ.get(BUILD_ENV) or DEFAULT_BUILD)


def lcmtypes_dir(build: os.PathLike | None = None) -> Path:
    """Where lcm-gen wrote the Python bindings (the ``tao`` package) of a build."""
    return Path(build if build is not None else build_dir()) / "lcmtypes" / "python"


def in_netns() -> bool:
    return os.environ.get(NETNS_ENV) == "1"


def ensure_netns() -> None:
    """Re-exec this process inside scripts/netns.sh unless already there: LCM and the udp bus never leave
    loopback. The interpreter is re-run with its original arguments (a script path or ``-m module``)."""
    if in_netns():
        return
    os.execv("/bin/bash", ["bash", str(ROOT / "scripts" / "netns.sh"), sys.executable] + sys.orig_argv[1:])


def hil_ready(prog: str, address: str | None = None) -> bool:
    """What a front end that runs HIL episodes needs before it starts: a private network namespace for its local
    Ray head and episodes (re-exec, unless it joins a cluster at `address`) and the built emulator and firmware.
    False (after saying what is missing on stderr) when they are not built."""
    if not address:
        ensure_netns()
    missing = [str(p) for p in (build_dir() / "firmware" / "tao_firmware", build_dir() / "sim_ode" / "tao_sim")
               if not p.exists()]
    if missing:
        print(f"{prog}: not built: " + ", ".join(missing) + " (make build)", file=sys.stderr)
    return not missing


def fresh_netns(argv: list[str]) -> tuple[list[str], dict]:
    """(argv, env) that run `argv` in a network namespace of its own, also from inside one: parallel episodes
    (taohil.pool) must never hear each other's LCM or udp CAN traffic. scripts/netns.sh nests a new namespace
    when TAO_IN_NETNS is not set, so the child's environment drops it."""
    env = {k: v for k, v in os.environ.items() if k != NETNS_ENV}
    return ["bash", str(ROOT / "scripts" / "netns.sh"), *argv], env


def lcmtypes_pth_line() -> str:
    """The one line of the venv's .pth file: at interpreter start it appends the selected build's bindings to
    sys.path, with the same rule as build_dir() (site runs .pth lines that start with ``import``)."""
    return (f"import os, sys; p = os.path.join(os.environ.get({BUILD_ENV!r}) or {str(DEFAULT_BUILD)!r}, 'lcmtypes', "
            f"'python'); p in sys.path or sys.path.append(p)\n")


def install_lcmtypes_pth() -> Path:
    """Write the .pth file into this interpreter's site-packages (atomically: a venv may be a hard-linked copy
    of another checkout's, whose files must not change under it). Returns its path."""
    site = Path(sysconfig.get_paths()["purelib"])
    path = site / LCMTYPES_PTH
    tmp = path.with_name(f".{LCMTYPES_PTH}.{os.getpid()}")
    tmp.write_text("# written by taohil.env.install_lcmtypes_pth (scripts/setup.sh): the LCM bindings of "
                   f"${BUILD_ENV}\n" + lcmtypes_pth_line())
    os.replace(tmp, path)
    return path


if __name__ == "__main__":
    if sys.argv[1:] != ["install-lcmtypes-pth"]:
        sys.exit("usage: python -m taohil.env install-lcmtypes-pth")
    print(install_lcmtypes_pth())
