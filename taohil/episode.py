"""One HIL episode: the ODE emulator (the robot), the firmware and a chunk source (the scripted policy), wired by
CAN FD (udp bus on loopback, or socketcan) and LCM, inside a private network namespace. Front end:
tools/hil_run.py (`make run`).

    tools/hil_run.py                       the embedded default: lockstep, udp bus, scripted press episode
    tools/hil_run.py --realtime            firmware and emulator on their own 1 kHz clocks
    tools/hil_run.py --out DIR --seed 7    where to write, which emulator seed
    tools/hil_run.py --task wipe --variant ood --seed 4
                                           a task of the paper (sim_ode/scenes/tasks/<task>.toml) under its ID
                                           conditions drawn from the seed (or OOD), run by the task's expert
                                           (tao_experts.<task>) unless --policy names another chunk source

It starts the processes (policy, lcm-logger, firmware, emulator, in that order: each waits for the next),
watches them, stops all of them as soon as one fails, and writes into --out:
    firmware.lcmlog   the firmware's record + telemetry log (tools/replay.py, lcm-logplayer, lcm-spy)
    all.lcmlog        every LCM message of the run (lcm-logger), the emulator's ground truth included
    *.out             each process's stdout/stderr
    summary.json/.txt metrics: force tracking in contact, command steps at contact entry/exit, faults; for a
                      task its `outcome` (the emulator's: success, criterion, value, failure code, conditions)
    firmware.toml     the firmware's configuration, where a task's tool differs from --config's
    wrench_right.png, transitions_right.png
Fault injection (tests): --kill-policy-at S, --kill-sim-at S (wall seconds after start).
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import tomllib

import lcm
import numpy as np

from . import hil_log
from .env import LCM_URL, ROOT, build_dir, ensure_netns

SCENES = os.path.join(ROOT, "tools", "hil_scenes")
DEFAULT_SCENE = os.path.join(SCENES, "press_pad.toml")
DEFAULT_CONFIG = os.path.join(ROOT, "config", "default.toml")
TASK_SCENES = os.path.join(ROOT, "sim_ode", "scenes", "tasks")
TASKS = ("blind_box", "peel", "pump", "wipe", "cut")  # CONTRACTS.md section 3; a scene file each when it exists
STATE_EVERY = 33  # the firmware's state period [cycles]: the emulator's truth on the same cycles (experts, labels)


def surface_top(scene_path: str) -> float | None:
    """z of the highest fixed object's top face in the scene [m] (the surface the script presses)."""
    with open(scene_path, "rb") as f:
        sc = tomllib.load(f)
    tops = [o["xyz"][2] + o["size"][2] / 2 for o in sc.get("object", []) if o.get("kind") == "box"]
    return max(tops) if tops else None


def scene_duration(scene_path: str) -> float:
    with open(scene_path, "rb") as f:
        return float(tomllib.load(f).get("episode", {}).get("duration_s", 12.0))


def task_scene(task: str) -> str:
    return os.path.join(TASK_SCENES, f"{task}.toml")


def scene_task(scene_path: str) -> dict:
    """The scene's [task] table ({} for a physics scene)."""
    with open(scene_path, "rb") as f:
        return tomllib.load(f).get("task", {})


def config_with_tool(config_path: str, arm: str, tool: str, out_dir: str) -> str:
    """The firmware config with [arm.<arm>] tool = `tool`: --config itself if it says so already, else a copy in
    out_dir (the one line changed) that the run uses and keeps."""
    with open(config_path, "rb") as f:
        if tomllib.load(f)["arm"][arm]["tool"] == tool:
            return config_path
    lines, section, done = open(config_path).read().splitlines(keepends=True), None, False
    for i, line in enumerate(lines):
        stripped = line.strip()
        if stripped.startswith("["):
            section = stripped.split("#")[0].strip()
        elif section == f"[arm.{arm}]" and stripped.split("=")[0].strip() == "tool" and not done:
            lines[i] = f'tool = "{tool}"             # set by hil_run for the task\n'
            done = True
    if not done:
        raise ValueError(f"{config_path}: no tool key in [arm.{arm}]")
    out = os.path.join(out_dir, "firmware.toml")
    with open(out, "w") as f:
        f.writelines(lines)
    return out


def read_outcome(all_log: str) -> dict | None:
    """The task's outcome from the emulator's TAO_SIM_EPISODE events in the run's LCM log: the last event's
    status (END carries the final one), the reason of the last success/failure, the START's conditions; plus
    the fraction of truth samples with the task's contact c_t."""
    from tao import sim_episode_t, sim_truth_t
    if not os.path.exists(all_log):
        return None
    events, contact = [], []
    for ev in lcm.EventLog(all_log, "r"):
        if ev.channel == "TAO_SIM_EPISODE":
            events.append(sim_episode_t.decode(ev.data))
        elif ev.channel == "TAO_SIM_TRUTH":
            contact.append(bool(sim_truth_t.decode(ev.data).task_contact))
    if not events or not events[0].task:
        return None
    last, start = events[-1], events[0]
    decided = [e for e in events if e.kind in (sim_episode_t.KIND_SUCCESS, sim_episode_t.KIND_FAILURE)]
    status = {sim_episode_t.STATUS_PENDING: "pending", sim_episode_t.STATUS_SUCCESS: "success",
              sim_episode_t.STATUS_FAILURE: "failure"}[last.status]
    return {"task": last.task, "variant": last.variant, "seed": last.seed, "instruction": start.instruction,
            "status": status, "success": status == "success", "final": bool(last.final), "code": last.code,
            "criterion": last.criterion, "value": last.value, "threshold": last.threshold,
            "reason": decided[-1].reason if decided else "", "ended": last.kind == sim_episode_t.KIND_END,
            "end_cycle": last.cycle, "conditions": [c for c in start.conditions.split("; ") if c],
            "contact_fraction": float(np.mean(contact)) if contact else 0.0}


class Proc:
    def __init__(self, name: str, argv: list[str], out_dir: str, env=None):
        self.name, self.argv = name, argv
        self.log_path = os.path.join(out_dir, f"{name}.out")
        self.log = open(self.log_path, "w")
        self.p = subprocess.Popen(argv, stdout=self.log, stderr=subprocess.STDOUT, env=env, cwd=ROOT,
                                  start_new_session=True)

    def poll(self):
        return self.p.poll()

    def stop(self, sig=signal.SIGTERM, wait_s=5.0) -> int:
        if self.p.poll() is None:
            try:
                self.p.send_signal(sig)
                self.p.wait(wait_s)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait()
        self.log.close()
        return self.p.returncode

    def tail(self, n=15) -> str:
        try:
            with open(self.log_path) as f:
                return "".join(f.readlines()[-n:])
        except OSError:
            return ""


def wait_for_line(p: "Proc", text: str, timeout_s: float) -> None:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if p.poll() is not None:
            raise RuntimeError(f"{p.name} exited {p.poll()} during start-up:\n{p.tail()}")
        with open(p.log_path) as f:
            if text in f.read():
                return
        time.sleep(0.05)
    raise RuntimeError(f"{p.name} not ready within {timeout_s} s:\n{p.tail()}")


def sim_argv(a, scene: str, out_dir: str) -> list[str]:
    exe = os.path.join(build_dir(), "sim_ode", "tao_sim")
    task = scene_task(scene).get("name")
    return [exe, "--scene", scene, "--seed", str(a.seed), "--can", a.can, "--mode",
            "realtime" if a.realtime else "lockstep", "--lcm", LCM_URL, "--duration", str(a.duration),
            # Lockstep: the emulator waits for each command longer than the firmware waits for a chunk.
            "--lockstep-timeout-ms", str(a.chunk_wait_ms + 2000),
            # A task's truth on the states' cycles: the expert plans from exactly the state's physics.
            "--truth-every", str(STATE_EVERY if task else 10), "--quiet"] + \
        (["--task", task, "--variant", a.variant] if task else []) + \
        (["--cameras", a.cameras] if a.cameras else [])


def policy_argv(a, out_dir: str) -> list[str]:
    """The chunk source: --policy MODULE (python -m), default the task's expert or the scripted press."""
    task = scene_task(a.scene).get("name")
    module = a.policy or (f"tao_experts.{task}" if task else "host_policy.runtime.scripted")
    argv = [sys.executable, "-m", module, "--arm", "right", "--tool", a.tool]
    if module.startswith("tao_experts."):
        argv += ["--seed", str(a.expert_seed if a.expert_seed is not None else a.seed), "--config", a.config]
        argv += ["--mistake", a.mistake] if a.mistake else []
    elif module == "host_policy.runtime.scripted":
        z = a.surface_z if a.surface_z is not None else surface_top(a.scene)
        argv += (["--surface-z", str(z)] if z is not None else [])
        argv += ["--die-at", str(a.policy_die_at)] if a.policy_die_at is not None else []
    return argv + (["--realtime"] if a.realtime else []) + a.policy_arg


def firmware_argv(a, out_dir: str) -> list[str]:
    exe = os.path.join(build_dir(), "firmware", "tao_firmware")
    argv = [exe, "--config", a.config, "--arms", a.arms, "--can", a.can, "--can-left", a.can_left, "--lcm", LCM_URL,
            "--log", os.path.join(out_dir, "firmware.lcmlog")]
    if a.realtime:
        argv += ["--realtime"]
    else:
        # Lockstep: the firmware stops by itself after the emulator's last period, so that the end of the
        # record does not depend on when the runner's SIGTERM lands.
        argv += ["--lockstep", "--chunk-wait-ms", str(a.chunk_wait_ms), "--cycles", str(round(a.duration * 1000))]
    return argv + a.firmware_arg


def run(a) -> dict:
    out = os.path.abspath(a.out)
    os.makedirs(out, exist_ok=True)
    for f in os.listdir(out):
        if f.endswith((".lcmlog", ".out", ".png", ".json", ".txt")) or f == "firmware.toml":
            os.remove(os.path.join(out, f))
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    procs: list[Proc] = []
    a.config = config_with_tool(a.config, "right", a.tool, out)
    left_policy_argv = [sys.executable, "-m", "host_policy.runtime.scripted", "--arm", "left", "--tool",
                        a.tool_left] + (["--realtime"] if a.realtime else [])
    logger = shutil.which("lcm-logger") or os.path.join(os.path.dirname(sys.executable), "lcm-logger")
    t0 = time.monotonic()
    status = {"ok": True, "failed": None, "reason": ""}
    try:
        procs.append(Proc("policy", policy_argv(a, out), out, env))
        if a.arms == "both":
            procs.append(Proc("policy-left", left_policy_argv, out, env))
            wait_for_line(procs[-1], "listening on", 20.0)
        procs.append(Proc("lcm-logger", [logger, f"--lcm-url={LCM_URL}", "-f", "-q", os.path.join(out, "all.lcmlog")],
                          out, env))
        wait_for_line(procs[0], "listening on", 20.0)  # the firmware's first state asks the policy for a chunk
        procs.append(Proc("firmware", firmware_argv(a, out), out, env))
        time.sleep(0.3)  # lockstep: the firmware must be listening before the emulator's first SYNC
        if a.arms == "both":  # the left arm's robot on its own bus (one emulator per arm, like one CAN bus per arm)
            left = dict(vars(a), can=a.can_left)
            procs.append(Proc("sim-left", sim_argv(argparse.Namespace(**left), a.scene_left, out), out, env))
        sim = Proc("sim", sim_argv(a, a.scene, out), out, env)
        procs.append(sim)
        t_sim = time.monotonic()
        killed = set()
        if a.policy_die_at is not None:
            killed.add("policy")  # it kills itself at that episode time: its death is expected
        while True:
            time.sleep(0.05)
            now = time.monotonic() - t_sim
            for name, at in (("policy", a.kill_policy_at), ("sim", a.kill_sim_at)):
                if at is not None and now >= at and name not in killed:
                    next(p for p in procs if p.name == name).p.kill()
                    killed.add(name)
            if sim.poll() is not None and "sim" not in killed:
                if sim.poll() != 0:
                    status = {"ok": False, "failed": "sim", "reason": f"emulator exited {sim.poll()}"}
                break  # the episode is over (the emulator is the clock)
            dead = [p for p in procs if p.poll() is not None and p.name not in killed and p is not sim
                    and not (p.name in ("firmware", "sim-left") and p.poll() == 0 and not a.realtime)]
            if dead:
                status = {"ok": False, "failed": dead[0].name, "reason": f"{dead[0].name} exited {dead[0].poll()}"}
                break
            kills = [v for v in (a.kill_policy_at, a.kill_sim_at) if v is not None]
            if kills and now >= max(kills) + a.linger:
                break
            if now > a.timeout:
                status = {"ok": False, "failed": "runner", "reason": f"episode did not end within {a.timeout} s"}
                break
    except (OSError, RuntimeError) as e:  # a process that could not start (missing or busy binary, no "listening")
        status = {"ok": False, "failed": procs[-1].name if procs else "runner", "reason": f"start-up: {e}"}
    finally:
        # The firmware first (SIGTERM: safe HOLD command, flushes its log), then the rest.
        order = sorted(procs, key=lambda p: 0 if p.name == "firmware" else 1)
        codes = {}
        for p in order:
            if p.name == "lcm-logger":
                time.sleep(0.3)  # it has the emulator's last events (END with the outcome) before it stops
            codes[p.name] = p.stop()
    status["exit_codes"] = codes
    status["wall_s"] = round(time.monotonic() - t0, 2)
    if status["ok"] and codes.get("firmware") not in (0, None):
        status.update(ok=False, failed="firmware", reason=f"firmware exited {codes['firmware']}")
    if not status["ok"]:
        p = next((p for p in procs if p.name == status["failed"]), None)
        status["tail"] = p.tail() if p else ""
    return status


def summarize(a, status: dict) -> dict:
    from . import plots  # matplotlib: only once the episode is over
    out = os.path.abspath(a.out)
    log_path = os.path.join(out, "firmware.lcmlog")
    summary = {"status": status, "out": out, "mode": "realtime" if a.realtime else "lockstep", "can": a.can,
               "scene": a.scene, "config": a.config, "seed": a.seed}
    outcome = read_outcome(os.path.join(out, "all.lcmlog"))
    if outcome is not None:
        summary["outcome"] = outcome
        summary["policy"] = a.policy or f"tao_experts.{outcome['task']}"
    if os.path.exists(log_path):
        log = hil_log.read(log_path)
        with open(a.config, "rb") as f:
            cfg = tomllib.load(f)
        qd_max = min(cfg["common"]["safety"]["qd_max"])
        summary["metrics"] = {arm: hil_log.episode_metrics(tel, qd_max) for arm, tel in log.telemetry.items()}
        summary["events"] = [f"cycle {e.cycle}: {e.text}" for e in log.events]
        if log.stats:
            s = log.stats[-1]
            summary["io"] = {k: getattr(s, k) for k in s.__slots__ if k not in ("utime", "seq")}
        summary["plots"] = plots.make_plots(log, out)
        summary["digest"] = hil_log.record_digest(log_path)[0]
    with open(os.path.join(out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=2, default=str)
    with open(os.path.join(out, "summary.txt"), "w") as f:
        f.write(render(summary))
    return summary


def render(s: dict) -> str:
    lines = [f"HIL episode ({s['mode']}, bus {s['can']}, seed {s['seed']}): "
             f"{'OK' if s['status']['ok'] else 'FAILED: ' + s['status']['reason']}  ({s['status']['wall_s']} s wall)"]
    if "outcome" in s:
        o = s["outcome"]
        lines.append(f"  task {o['task']} ({o['variant']}, seed {o['seed']}, {s.get('policy', '')}): "
                     f"{o['status'].upper()} {o['code']}: {o['criterion']} = {o['value']:.4g} (threshold "
                     f"{o['threshold']:.4g}); c_t {100 * o['contact_fraction']:.0f} % of the states")
        if o["reason"]:
            lines.append(f"    {o['reason']}")
    for arm, m in s.get("metrics", {}).items():
        lines.append(f"  {arm}: {m['cycles']} cycles ({m['duration_s']:.2f} s), {m['contact_entries']} contact "
                     f"entr{'y' if m['contact_entries'] == 1 else 'ies'}, {m['contact_s']:.2f} s in contact")
        lines.append(f"    force tracking in the plateaus: max |F_z - F_d,z| = {m['force_err_max_N']:.3f} N, "
                     f"rms {m['force_err_rms_N']:.3f} N over {len(m['plateaus'])} plateaus")
        lines.append(f"    command step: max {m['step_max_rad']:.5f} rad/cycle, at entry {m['step_entry_rad']:.5f}, "
                     f"at exit {m['step_exit_rad']:.5f} (limit qd_max*dt = {m['step_limit_rad']:.5f})")
        lines.append(f"    modes {m['modes_seen']}, fault bits seen 0x{m['faults_seen']:x}")
    if "io" in s:
        io = s["io"]
        lines.append(f"  io: chunks ok {io['chunks_ok']}, rejected decode/size/nonfinite/range/time/overflow "
                     f"{io['rej_decode']}/{io['rej_size']}/{io['rej_nonfinite']}/{io['rej_range']}/"
                     f"{io['rej_time']}/{io['rej_overflow']}; CAN ok {io['can_rx_ok']} bad {io['can_rx_bad']}")
    for e in s.get("events", [])[:20]:
        lines.append(f"  event {e}")
    if not s["status"]["ok"] and s["status"].get("tail"):
        lines.append("  last output of " + str(s["status"]["failed"]) + ":\n" + s["status"]["tail"])
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--realtime", action="store_true", help="real-time mode (default: lockstep)")
    ap.add_argument("--can", default="udp:vcan0", help="bus of the right arm (default udp:vcan0)")
    ap.add_argument("--scene", default=None, help="scene file (default: the task's, or the press-pad scene)")
    ap.add_argument("--task", choices=TASKS, default=None,
                    help="a task of the paper: its scene sim_ode/scenes/tasks/<task>.toml, its expert")
    ap.add_argument("--variant", choices=["id", "ood", "nominal"], default="id",
                    help="a task's conditions: in-domain drawn from --seed (default), out-of-domain, or as written")
    ap.add_argument("--policy", default=None,
                    help="chunk source module (python -m MODULE --arm ...); default: the task's expert "
                         "tao_experts.<task>, or host_policy.runtime.scripted without a task")
    ap.add_argument("--policy-arg", action="append", default=[], help="extra argument of the chunk source (repeatable)")
    ap.add_argument("--expert-seed", type=int, default=None, help="the expert's variation seed (default --seed)")
    ap.add_argument("--mistake", default=None, help="the expert's deliberately wrong motion (tests; tao_experts)")
    ap.add_argument("--cameras", default=None,
                    help="the emulator's cameras: 'all', 'off' or a list (default: tao_sim's, all); off when only "
                         "the outcome matters (the physics does not depend on them)")
    ap.add_argument("--arms", choices=["right", "both"], default="right")
    ap.add_argument("--can-left", default="udp:vcan1", help="bus of the left arm (--arms both)")
    ap.add_argument("--scene-left", default=os.path.join(SCENES, "left_free.toml"))
    ap.add_argument("--tool-left", default="gripper")
    ap.add_argument("--config", default=DEFAULT_CONFIG)
    ap.add_argument("--tool", default=None, help="the right arm's tool as the firmware knows it (default: the "
                    "task's [task] firmware_tool, else eraser)")
    ap.add_argument("--surface-z", type=float, default=None, help="override the surface height [m]")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=None, help="episode length [s] (default: the scene's)")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "hil"))
    ap.add_argument("--timeout", type=float, default=120.0, help="wall-clock limit [s]")
    ap.add_argument("--kill-policy-at", type=float, default=None, help="SIGKILL the policy [s wall after the sim start]")
    ap.add_argument("--kill-sim-at", type=float, default=None, help="SIGKILL the emulator [s wall after its start]")
    ap.add_argument("--policy-die-at", type=float, default=None,
                    help="the policy SIGKILLs itself at this episode time [s] (deterministic fault injection)")
    ap.add_argument("--linger", type=float, default=2.0, help="after a kill, run on this long [s]")
    ap.add_argument("--chunk-wait-ms", type=int, default=3000,
                    help="lockstep: how long the firmware waits for a requested chunk before running on [ms]")
    ap.add_argument("--firmware-arg", action="append", default=[], help="extra firmware argument (repeatable)")
    a = ap.parse_args(argv)
    if a.task and not os.path.exists(task_scene(a.task)):
        ap.error(f"--task {a.task}: no scene {task_scene(a.task)} yet")
    a.scene = a.scene or (task_scene(a.task) if a.task else DEFAULT_SCENE)
    if a.task and scene_task(a.scene).get("name") != a.task:
        ap.error(f"--scene {a.scene} is not task {a.task}'s")
    a.tool = a.tool or scene_task(a.scene).get("firmware_tool", "eraser")
    a.duration = a.duration if a.duration is not None else scene_duration(a.scene)
    ensure_netns()
    missing = [p for p in (os.path.join(build_dir(), "firmware", "tao_firmware"),
                           os.path.join(build_dir(), "sim_ode", "tao_sim")) if not os.path.exists(p)]
    if missing:
        print("hil_run: not built: " + ", ".join(missing) + " (make build)", file=sys.stderr)
        return 2
    status = run(a)
    s = summarize(a, status)
    sys.stdout.write(render(s))
    print(f"logs:    {os.path.join(s['out'], 'firmware.lcmlog')} (firmware record + telemetry), "
          f"{os.path.join(s['out'], 'all.lcmlog')} (all LCM)")
    print(f"summary: {os.path.join(s['out'], 'summary.txt')}")
    for p in s.get("plots", []):
        print(f"plot:    {p}")
    return 0 if status["ok"] else 1

