"""One HIL episode: the ODE emulator (the robot), the firmware and a chunk source (the scripted policy), wired by
CAN FD (udp bus on loopback, or socketcan) and LCM, inside a private network namespace. Front end:
tools/hil_run.py (`make run`).

    tools/hil_run.py                       the embedded default: lockstep, udp bus, scripted press episode
    tools/hil_run.py --realtime            firmware and emulator on their own 1 kHz clocks
    tools/hil_run.py --out DIR --seed 7    where to write, which emulator seed
    tools/hil_run.py --policy-cmd "python -m host_policy.runtime.scripted --seed 7"   another chunk source

Recorded demonstrations (taohil.demos) run it once per episode, each in a fresh network namespace
(:func:`taohil.env.fresh_netns`), and convert its logs into a LeRobot episode afterwards (host_policy.data.record).

It starts the processes (policy, LCM recorder, firmware, emulator, in that order: each waits for the next),
watches them, stops all of them as soon as one fails, and writes into --out:
    firmware.lcmlog   the firmware's record + telemetry log (tools/replay.py, lcm-logplayer, lcm-spy)
    all.lcmlog        every LCM message of the run (taohil.lcm_record), the emulator's ground truth included
    *.out             each process's stdout/stderr
    summary.json/.txt metrics: force tracking in contact, command steps at contact entry/exit, faults
    wrench_right.png, transitions_right.png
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

from . import hil_log
from .env import LCM_URL, ROOT, build_dir, ensure_netns, fresh_netns

SCENES = os.path.join(ROOT, "tools", "hil_scenes")
DEFAULT_SCENE = os.path.join(SCENES, "press_pad.toml")
DEFAULT_CONFIG = os.path.join(ROOT, "config", "default.toml")


def surface_top(scene_path: str) -> float | None:
    """z of the highest fixed object's top face in the scene [m] (the surface the script presses)."""
    with open(scene_path, "rb") as f:
        sc = tomllib.load(f)
    tops = [o["xyz"][2] + o["size"][2] / 2 for o in sc.get("object", []) if o.get("kind") == "box"]
    return max(tops) if tops else None


def scene_duration(scene_path: str) -> float:
    with open(scene_path, "rb") as f:
        return float(tomllib.load(f).get("episode", {}).get("duration_s", 12.0))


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


def sim_argv(a, scene: str, out_dir: str) -> list[str]:
    exe = os.path.join(build_dir(), "sim_ode", "tao_sim")
    return [exe, "--scene", scene, "--seed", str(a.seed), "--can", a.can, "--mode",
            "realtime" if a.realtime else "lockstep", "--lcm", LCM_URL, "--duration", str(a.duration),
            # Lockstep: the emulator waits for each command longer than the firmware waits for a chunk.
            "--lockstep-timeout-ms", str(a.chunk_wait_ms + 2000), "--truth-every", str(a.truth_every),
            "--quiet"] + a.sim_arg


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
        if f.endswith((".lcmlog", ".out", ".png", ".json", ".txt")):
            os.remove(os.path.join(out, f))
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    z = a.surface_z if a.surface_z is not None else surface_top(a.scene)
    procs: list[Proc] = []
    policy = [sys.executable, "-m", "host_policy.runtime.scripted"]
    policy_argv = policy + ["--arm", "right", "--tool", a.tool]
    policy_argv += (["--surface-z", str(z)] if z is not None else []) + (["--realtime"] if a.realtime else [])
    policy_argv += ["--die-at", str(a.policy_die_at)] if a.policy_die_at is not None else []
    if a.policy_cmd:  # another chunk source (an expert, the learned policy's node): its command line as given
        policy_argv = [sys.executable if w == "python" else w for w in shlex.split(a.policy_cmd)]
    left_policy_argv = policy + ["--arm", "left", "--tool", a.tool_left] + (["--realtime"] if a.realtime else [])
    t0 = time.monotonic()
    status = {"ok": True, "failed": None, "reason": ""}
    try:
        procs.append(Proc("policy", policy_argv, out, env))
        if a.arms == "both":
            procs.append(Proc("policy-left", left_policy_argv, out, env))
            wait_for_line(procs[-1], "listening on", 20.0)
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
    finally:
        # The firmware first (SIGTERM: safe HOLD command, flushes its log), then the rest.
        order = sorted(procs, key=lambda p: 0 if p.name == "firmware" else 1)
        codes = {p.name: p.stop() for p in order}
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
    with open(os.path.join(out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=2, default=str)
    with open(os.path.join(out, "summary.txt"), "w") as f:
        f.write(render(summary))
    return summary


def render(s: dict) -> str:
    lines = [f"HIL episode ({s['mode']}, bus {s['can']}, seed {s['seed']}): "
             f"{'OK' if s['status']['ok'] else 'FAILED: ' + s['status']['reason']}  ({s['status']['wall_s']} s wall)"]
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
    ap.add_argument("--scene", default=DEFAULT_SCENE)
    ap.add_argument("--arms", choices=["right", "both"], default="right")
    ap.add_argument("--can-left", default="udp:vcan1", help="bus of the left arm (--arms both)")
    ap.add_argument("--scene-left", default=os.path.join(SCENES, "left_free.toml"))
    ap.add_argument("--tool-left", default="gripper")
    ap.add_argument("--config", default=DEFAULT_CONFIG)
    ap.add_argument("--tool", default="eraser")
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
    ap.add_argument("--sim-arg", action="append", default=[],
                    help="extra emulator argument (repeatable; --sim-arg=--flag for one that starts with -)")
    ap.add_argument("--policy-cmd", default=None,
                    help="the chunk source's command line (a leading 'python' is this interpreter; default: the "
                         "scripted press with --tool and the scene's surface)")
    ap.add_argument("--truth-every", type=int, default=10,
                    help="the emulator publishes TAO_SIM_TRUTH every N periods (recordings: a divisor of the 33-cycle "
                         "state period)")
    ap.add_argument("--no-plots", dest="plots", action="store_false", help="skip the PNG plots of the summary")
    a = ap.parse_args(argv)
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
