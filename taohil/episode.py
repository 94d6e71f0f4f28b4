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
    tools/hil_run.py --policy host_policy.runtime.scripted --policy-arg=--seed=7   another chunk source
    tools/hil_run.py --task pump --seed 3 --policy out/train/tao_force.taow [--backend c|torch]
                                           the same episode driven by a trained policy (the policy node)

Recorded demonstrations (taohil.demos) run it once per episode, each in a fresh network namespace
(:func:`run_isolated`), and convert its logs into a LeRobot episode afterwards (host_policy.data.record).

It starts the processes (policy, LCM recorder, firmware, emulator, in that order: each waits for the next),
watches them, stops all of them as soon as one fails, and writes into --out:
    firmware.lcmlog   the firmware's record + telemetry log (tools/replay.py, lcm-logplayer, lcm-spy)
    all.lcmlog        every LCM message of the run (taohil.lcm_record), the emulator's ground truth included
    *.out             each process's stdout/stderr
    summary.json/.txt metrics: force tracking in contact, command steps at contact entry/exit, faults, cameras;
                      for a task its `outcome` (the emulator's: success, criterion, value, failure code, conditions)
    firmware.toml     the firmware's configuration, where a task's tool differs from --config's
    wrench_right.png, transitions_right.png
    cameras.png       a contact sheet of the three cameras over the episode (unless --cameras off)
Fault injection (tests): --kill-policy-at S, --kill-sim-at S (wall seconds after start).
"""
from __future__ import annotations

import argparse
import json
import os
import shlex
import signal
import subprocess
import sys
import time
import tomllib

import lcm
import numpy as np

from . import camera, hil_log
from .env import LCM_URL, ROOT, build_dir, ensure_netns, fresh_netns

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
    """The task's outcome (:func:`task_outcome`) from the run's LCM log; None without a log or a task."""
    from tao import sim_episode_t, sim_truth_t
    if not os.path.exists(all_log):
        return None
    events, contact = [], []
    for ev in lcm.EventLog(all_log, "r"):
        if ev.channel == "TAO_SIM_EPISODE":
            events.append(sim_episode_t.decode(ev.data))
        elif ev.channel == "TAO_SIM_TRUTH":
            contact.append(bool(sim_truth_t.decode(ev.data).task_contact))
    return task_outcome(events, contact)


def task_outcome(events: list, contact: list) -> dict | None:
    """The task's outcome from the emulator's TAO_SIM_EPISODE events (tao.sim_episode_t, in order): the last
    event's status (END carries the final one), the reason of the last success/failure, the START's conditions;
    plus the fraction of truth samples with the task's contact c_t (`contact`: one flag per sample). None for a
    physics scene (no task)."""
    from tao import sim_episode_t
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
            "faults": [e.reason for e in events if e.kind == sim_episode_t.KIND_FAULT],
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


def udp_counters() -> dict:
    """The network namespace's UDP counters (/proc/net/snmp): RcvbufErrors / SndbufErrors say whether a
    datagram of the run (LCM, the udp bus) was dropped for want of socket buffer."""
    try:
        with open("/proc/net/snmp") as f:
            rows = [line.split()[1:] for line in f if line.startswith("Udp:")]
        return {k: int(v) for k, v in zip(rows[0], rows[1])}
    except (OSError, IndexError, ValueError):
        return {}


def sim_cameras(a, arm: str) -> str:
    """The emulator's --cameras for the process of `arm`: with two arms (two emulators) the left one renders its
    wrist camera and the right one the head and its wrist, so that each channel has one publisher."""
    want = list(camera.CHANNELS) if a.cameras == "all" else [] if a.cameras == "off" else a.cameras.split(",")
    if a.arms == "both":
        want = [c for c in want if (c == "wrist_left") == (arm == "left")]
    return ",".join(want) or "off"


def sim_argv(a, scene: str, out_dir: str, arm: str = "right") -> list[str]:
    exe = os.path.join(build_dir(), "sim_ode", "tao_sim")
    task = scene_task(scene).get("name")
    return [exe, "--scene", scene, "--seed", str(a.seed), "--can", a.can, "--mode",
            "realtime" if a.realtime else "lockstep", "--lcm", LCM_URL, "--duration", str(a.duration),
            # Lockstep: the emulator waits for each command longer than the firmware waits for a chunk.
            "--lockstep-timeout-ms", str(a.chunk_wait_ms + 2000),
            # A task's truth on the states' cycles: the expert plans from exactly the state's physics.
            "--truth-every", str(a.truth_every or (STATE_EVERY if task else 10)), "--quiet"] + \
        (["--task", task, "--variant", a.variant] if task else []) + \
        ["--cameras", sim_cameras(a, arm)]


def is_weights(policy: str | None) -> bool:
    """--policy names a trained bundle (<name>.taow) rather than a chunk-source module."""
    return bool(policy) and (policy.endswith(".taow") or os.path.isfile(policy))


def policy_argv(a, out_dir: str) -> list[str]:
    """The chunk source: --policy MODULE (python -m), or --policy WEIGHTS (the learned policy's node,
    host_policy.runtime.policy_node, on --backend); default the task's expert or the scripted press."""
    task = scene_task(a.scene).get("name")
    if is_weights(a.policy):
        argv = [sys.executable, "-m", "host_policy.runtime.policy_node", "--arm", "right",
                "--weights", os.path.abspath(a.policy), "--backend", a.backend, "--seed", str(a.seed),
                "--stats", os.path.join(out_dir, "policy_stats.json")]
        argv += ["--task", task] if task else ["--instruction", ""]
        argv += ["--die-at", str(a.policy_die_at)] if a.policy_die_at is not None and not a.restarted else []
        return argv + (["--realtime"] if a.realtime else []) + a.policy_arg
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
    t0 = time.monotonic()
    status = {"ok": True, "failed": None, "reason": ""}
    try:
        procs.append(Proc("policy", policy_argv(a, out), out, env))
        if a.arms == "both":
            procs.append(Proc("policy-left", left_policy_argv, out, env))
            wait_for_line(procs[-1], "listening on", 20.0)
        for i, cmd in enumerate(a.with_):  # side processes in the same namespace (e.g. tools/set_gains.py)
            procs.append(Proc(f"with-{i}", [sys.executable] + shlex.split(cmd), out, env))
        # Every channel into all.lcmlog (taohil.lcm_record: lcm-logger discards messages when it falls behind);
        # recordings convert this log, and host_policy.data.record checks that it holds every period they need.
        procs.append(Proc("lcm-record", [sys.executable, "-m", "taohil.lcm_record", os.path.join(out, "all.lcmlog")],
                          out, env))
        wait_for_line(procs[-1], "recording every channel", 20.0)
        wait_for_line(procs[0], "listening on", 20.0)  # the firmware's first state asks the policy for a chunk
        procs.append(Proc("firmware", firmware_argv(a, out), out, env))
        time.sleep(0.3)  # lockstep: the firmware must be listening before the emulator's first SYNC
        if a.arms == "both":  # the left arm's robot on its own bus (one emulator per arm, like one CAN bus per arm)
            left = dict(vars(a), can=a.can_left)
            procs.append(Proc("sim-left", sim_argv(argparse.Namespace(**left), a.scene_left, out, "left"), out, env))
        sim = Proc("sim", sim_argv(a, a.scene, out), out, env)
        procs.append(sim)
        t_sim = time.monotonic()
        killed = set()
        if a.policy_die_at is not None:
            killed.add("policy")  # it kills itself at that episode time: its death is expected
        policy_down_at = None
        while True:
            time.sleep(0.05)
            now = time.monotonic() - t_sim
            for name, at in (("policy", a.kill_policy_at), ("sim", a.kill_sim_at)):
                if at is not None and now >= at and name not in killed:
                    next(p for p in procs if p.name == name).p.kill()
                    killed.add(name)
            if a.restart_policy_after is not None and not a.restarted and "policy" in killed:
                # A supervisor's restart of the dead chunk source, once, after a delay (fault tests).
                old = next(p for p in procs if p.name == "policy")
                if old.poll() is not None:
                    policy_down_at = now if policy_down_at is None else policy_down_at
                    if now - policy_down_at >= a.restart_policy_after:
                        a.restarted = True
                        os.replace(os.path.join(out, "policy.out"), os.path.join(out, "policy-1.out"))
                        procs[procs.index(old)] = Proc("policy", policy_argv(a, out), out, env)
                        killed.discard("policy")
            if sim.poll() is not None and "sim" not in killed:
                if sim.poll() != 0:
                    status = {"ok": False, "failed": "sim", "reason": f"emulator exited {sim.poll()}"}
                break  # the episode is over (the emulator is the clock)
            dead = [p for p in procs if p.poll() is not None and p.name not in killed and p is not sim
                    and not p.name.startswith("with-")
                    and not (p.name in ("firmware", "sim-left") and p.poll() == 0 and not a.realtime)]
            if dead:
                status = {"ok": False, "failed": dead[0].name, "reason": f"{dead[0].name} exited {dead[0].poll()}"}
                break
            kills = [v for v in (a.kill_policy_at, a.kill_sim_at) if v is not None]
            if kills and now >= max(kills) + a.linger and a.restart_policy_after is None:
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
            if p.name == "lcm-record":
                time.sleep(0.3)  # it has the emulator's last events (END with the outcome) before it stops
            codes[p.name] = p.stop()
    status["exit_codes"] = codes
    status["udp"] = udp_counters()
    status["wall_s"] = round(time.monotonic() - t0, 2)
    if status["ok"] and codes.get("firmware") not in (0, None):
        status.update(ok=False, failed="firmware", reason=f"firmware exited {codes['firmware']}")
    if not status["ok"]:
        p = next((p for p in procs if p.name == status["failed"]), None)
        status["tail"] = p.tail() if p else ""
    return status


def run_isolated(args: list[str], out: str, timeout_s: float = 900.0) -> dict:
    """One episode (this runner's command line `args`, without --out) in a network namespace of its own, from
    any process, also one inside a namespace (taohil.pool's workers): its summary.json as a dict. The runner's
    own output goes to <out>/runner.log. Raises when the runner wrote no summary (it did not start)."""
    out = os.path.abspath(out)
    os.makedirs(out, exist_ok=True)
    argv, env = fresh_netns([sys.executable, "-m", "taohil.episode", "--out", out, *args])
    p = subprocess.run(argv, env=env, cwd=ROOT, capture_output=True, text=True, timeout=timeout_s)
    with open(os.path.join(out, "runner.log"), "w") as f:
        f.write(p.stdout + p.stderr)
    path = os.path.join(out, "summary.json")
    if not os.path.exists(path):
        raise RuntimeError(f"the episode runner wrote no summary (exit {p.returncode}):\n{(p.stdout + p.stderr)[-2000:]}")
    with open(path) as f:
        return json.load(f)


def summarize(a, status: dict) -> dict:
    from . import plots  # matplotlib: only once the episode is over
    out = os.path.abspath(a.out)
    log_path = os.path.join(out, "firmware.lcmlog")
    summary = {"status": status, "out": out, "mode": "realtime" if a.realtime else "lockstep", "can": a.can,
               "scene": a.scene, "config": a.config, "seed": a.seed}
    outcome = read_outcome(os.path.join(out, "all.lcmlog"))
    if outcome is not None:
        summary["outcome"] = outcome
        summary["policy"] = (f"{a.policy} ({a.backend})" if is_weights(a.policy)
                             else a.policy or f"tao_experts.{outcome['task']}")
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
        summary["plots"] = plots.make_plots(log, out) if a.plots else []
        summary["digest"] = hil_log.record_digest(log_path)[0]
    all_log = os.path.join(out, "all.lcmlog")
    stats_path = os.path.join(out, "policy_stats.json")
    if is_weights(a.policy) and os.path.exists(stats_path):  # the policy node's chunk count, latency, refusals
        with open(stats_path) as f:
            summary["policy_node"] = json.load(f)
        if os.path.exists(log_path) and os.path.exists(all_log):
            p = plots.plot_contact(log, all_log, "RIGHT", os.path.join(out, "contact_right.png"))
            summary.setdefault("plots", []).extend([p] if p else [])
    if a.cameras != "off" and os.path.exists(all_log):
        cams = camera_summary(all_log, out, a.plots, f"{summary['mode']}, seed {a.seed}, {os.path.basename(a.scene)}")
        summary["cameras"] = cams
        if cams["sheet"]:
            summary.setdefault("plots", []).append(cams["sheet"])
    with open(os.path.join(out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=2, default=str)
    with open(os.path.join(out, "summary.txt"), "w") as f:
        f.write(render(summary))
    return summary


def camera_summary(all_log: str, out: str, sheet: bool, title: str) -> dict:
    """Per camera: frames, first and last cycle, rendered cycles missing between them (real time: dropped by a
    busy renderer); and the contact sheet cameras.png."""
    frames = camera.read_log(all_log)
    per = {}
    for cam, fs in frames.items():
        cycles = sorted({f.cycle for f in fs})
        step = min((b - a for a, b in zip(cycles, cycles[1:])), default=0)
        span = (cycles[-1] - cycles[0]) // step + 1 if step else len(cycles)
        per[cam] = {"frames": len(fs), "first_cycle": cycles[0] if cycles else None,
                    "last_cycle": cycles[-1] if cycles else None, "missing": span - len(cycles),
                    "size": list(fs[0].rgb.shape[:2]) if fs else None}
    if not sheet:
        return {"per_camera": per, "sheet": None}
    path = os.path.join(out, "cameras.png")
    try:
        camera.contact_sheet(frames, path, title=title)
    except ValueError as e:
        per["error"] = str(e)
        path = None
    return {"per_camera": per, "sheet": path}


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
                     f"entr{'y' if m['contact_entries'] == 1 else 'ies'}, {m['contact_s']:.2f} s in contact, "
                     f"peak |F| {m['force_peak_N']:.1f} N")
        lines.append(f"    force tracking in the plateaus: max |F_z - F_d,z| = {m['force_err_max_N']:.3f} N, "
                     f"rms {m['force_err_rms_N']:.3f} N over {len(m['plateaus'])} plateaus")
        lines.append(f"    command step: max {m['step_max_rad']:.5f} rad/cycle, at entry {m['step_entry_rad']:.5f}, "
                     f"at exit {m['step_exit_rad']:.5f} (limit qd_max*dt = {m['step_limit_rad']:.5f})")
        lines.append(f"    modes {m['modes_seen']}, fault bits seen 0x{m['faults_seen']:x}")
    if "io" in s:
        io = s["io"]
        lines.append(f"  io: chunks ok {io['chunks_ok']}, rejected decode/size/nonfinite/range/time/overflow "
                     f"{io['rej_decode']}/{io['rej_size']}/{io['rej_nonfinite']}/{io['rej_range']}/"
                     f"{io['rej_time']}/{io['rej_overflow']}, repeats {io.get('rej_repeat', 0)}; "
                     f"CAN ok {io['can_rx_ok']} bad {io['can_rx_bad']}"
                     + (f"; cycles without their feedback {io['feedback_missed']}" if io.get("feedback_missed") else ""))
    if "policy_node" in s:
        n = s["policy_node"]
        lat, cpu = n["latency_ms"], n.get("cpu_ms", {})
        lines.append(f"  policy node {n['model_id']}: {n['chunks']} chunks"
                     + (f", latency state -> chunk p50 {lat['p50']:.1f} ms p99 {lat['p99']:.1f} ms (CPU p50 "
                        f"{cpu['p50']:.1f} ms)" if lat.get("n") and cpu.get("n") else "")
                     + (f"; refused {n['no_chunk']}" if n["no_chunk"] else ""))
    if "cameras" in s:
        per = s["cameras"]["per_camera"]
        lines.append("  cameras: " + ", ".join(f"{c} {v['frames']} frames (cycles {v['first_cycle']}..{v['last_cycle']}, "
                                               f"{v['missing']} missing)" for c, v in per.items() if c != "error")
                     + (f"; {per['error']}" if "error" in per else ""))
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
                    help="chunk source module (python -m MODULE --arm ...), or a trained policy's weights "
                         "(<name>.taow: the learned policy's node); default: the task's expert "
                         "tao_experts.<task>, or host_policy.runtime.scripted without a task")
    ap.add_argument("--backend", choices=["c", "torch"], default="c",
                    help="--policy WEIGHTS: run the network on the C engine (default) or in torch")
    ap.add_argument("--restart-policy-after", type=float, default=None,
                    help="after the policy died (--kill-policy-at, --policy-die-at), start it again once, "
                         "this many wall seconds later")
    ap.add_argument("--policy-arg", action="append", default=[], help="extra argument of the right arm's chunk source (repeatable), e.g. --policy-arg=--time-scale=0.1")
    ap.add_argument("--expert-seed", type=int, default=None, help="the expert's variation seed (default --seed)")
    ap.add_argument("--mistake", default=None, help="the expert's deliberately wrong motion (tests; tao_experts)")
    ap.add_argument("--arms", choices=["right", "both"], default="right")
    ap.add_argument("--can-left", default="udp:vcan1", help="bus of the left arm (--arms both)")
    ap.add_argument("--scene-left", default=os.path.join(SCENES, "left_free.toml"))
    ap.add_argument("--tool-left", default="gripper")
    ap.add_argument("--config", default=DEFAULT_CONFIG)
    ap.add_argument("--tool", default=None, help="the right arm's tool as the firmware knows it (default: the "
                    "task's [task] firmware_tool, else eraser)")
    ap.add_argument("--with", dest="with_", action="append", default=[], metavar="CMD",
                    help="also run this Python script or -m module with its arguments inside the episode's "
                         "namespace, e.g. \"tools/set_gains.py --at 7 --set admittance.D[2]=400\" (with-N.out)")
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
    ap.add_argument("--cameras", default="all",
                    help="cameras the emulator renders and publishes: all (default), off, or names (head,wrist_right)")
    ap.add_argument("--truth-every", type=int, default=None,
                    help="the emulator publishes TAO_SIM_TRUTH every N periods (default: a task's on the 33-cycle "
                         "states, else every 10; recordings: a divisor of 33)")
    ap.add_argument("--no-plots", dest="plots", action="store_false",
                    help="skip the PNG plots and the camera sheet of the summary (recordings make their own)")
    a = ap.parse_args(argv)
    a.restarted = False
    if a.policy and is_weights(a.policy) and not os.path.isfile(a.policy):
        ap.error(f"--policy {a.policy}: no such weight file")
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


if __name__ == "__main__":
    sys.exit(main())
