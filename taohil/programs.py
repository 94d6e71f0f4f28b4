"""One lockstep HIL episode driven by a segment program (host_policy.runtime.program) with a given config: the
episode runner of the calibration and tuning tools (taohil.ftcalib, taohil.tuning).

    log = run_program("step_contact", out_dir, config_text, scene, program, duration_s)

The config and the program are written beside the run's folder (<out_dir>/<name>.toml, <name>.program.json; the
runner clears its own folder), the episode runs as tools/hil_run.py by path with --policy, in its own network
namespace when the caller is not inside one already (so several may run at once), and the firmware's record log
is returned.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

from .env import ROOT

HIL_RUN = os.path.join(ROOT, "tools", "hil_run.py")


def run_program(name: str, out_dir: str, config_text: str, scene: str, program: dict, duration_s: float,
                seed: int = 1, require_ok: bool = False) -> str:
    """Run the episode; returns <out_dir>/<name>/firmware.lcmlog. RuntimeError (with the runner's output) when it
    wrote no log, or with require_ok when it did not end cleanly (a fault of the arm is a result, not an error)."""
    os.makedirs(out_dir, exist_ok=True)
    cfg_path = os.path.join(out_dir, f"{name}.toml")
    prog_path = os.path.join(out_dir, f"{name}.program.json")
    with open(cfg_path, "w") as f:
        f.write(config_text)
    with open(prog_path, "w") as f:
        json.dump(program, f, indent=1)
    run_dir = os.path.join(out_dir, name)
    cmd = [sys.executable, HIL_RUN, "--out", run_dir, "--scene", scene, "--config", cfg_path, "--seed", str(seed),
           "--duration", f"{duration_s:.3f}", "--policy", "host_policy.runtime.program", f"--policy-arg=--program={prog_path}"]
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    log = os.path.join(run_dir, "firmware.lcmlog")
    if not os.path.exists(log) or (require_ok and p.returncode != 0):
        raise RuntimeError(f"{name}: the HIL episode failed ({' '.join(cmd)}):\n{p.stdout[-3000:]}{p.stderr[-3000:]}")
    return log
