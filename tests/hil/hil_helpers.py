"""Paths and helpers of the HIL tests (a module of its own: several test folders have a conftest.py, so
`from conftest import` would be ambiguous in a whole-project pytest run)."""
import os
import subprocess
import sys
import tomllib

from taohil import env
from taohil.env import build_dir, in_netns  # noqa: F401 (in_netns: for conftest.py)

ROOT = str(env.ROOT)
FIRMWARE = os.path.join(build_dir(), "firmware", "tao_firmware")
SIM = os.path.join(build_dir(), "sim_ode", "tao_sim")
CONFIG = os.path.join(ROOT, "config", "default.toml")
TOOLS = os.path.join(ROOT, "tools")
HIL_RUN = os.path.join(TOOLS, "hil_run.py")


def config():
    with open(CONFIG, "rb") as f:
        return tomllib.load(f)


def run_episode(out_dir, *args, timeout=150):
    """tools/hil_run.py with `args` (by path, as people run it); returns (exit code, stdout+stderr, summary)."""
    import json
    p = subprocess.run([sys.executable, HIL_RUN, "--out", str(out_dir), *args],
                       capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    summary_path = os.path.join(str(out_dir), "summary.json")
    summary = json.load(open(summary_path)) if os.path.exists(summary_path) else {}
    return p.returncode, p.stdout + p.stderr, summary
