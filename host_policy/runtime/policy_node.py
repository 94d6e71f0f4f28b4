"""The learned policy in the loop: a trained TAO-Force bundle as a chunk source (one process per arm).

    python -m host_policy.runtime.policy_node --arm right --weights out/train/tao_force.taow --backend c \
        --seed 7 --task pump [--realtime]
    tools/hil_run.py --task pump --seed 7 --policy out/train/tao_force.taow --backend c     (the usual way)

It is a :class:`~host_policy.runtime.chunk_source.Policy` behind the same :func:`serve` as the scripted press
and the experts: 30 Hz ``TAO_STATE_<ARM>`` in, 5 Hz ``TAO_CHUNK_<ARM>`` out. Besides the state it listens (own
LCM instance and thread, :class:`NodeInputs`) to the 1 kHz telemetry ``TAO_TELEMETRY_<ARM>`` (the compensated
wrench F_ext of every cycle: the history window) and the three cameras ``TAO_CAMERA_HEAD / _WRIST_RIGHT /
_WRIST_LEFT`` (tao.image_t). One observation = the state of cycle k, the images of cycle k and the 64 wrench
samples of cycles k-63..k (cycles before 0 repeat cycle 0's), built into the network's inputs by
host_policy.data.observation's ObservationBuilder with the spec and normalisation shipped beside the weights:
the code and numbers training used (the demonstration recorder assembles its frames by the same rule).

Lockstep (the state carries chunk_request): the node waits (bounded, --input-timeout) for exactly cycle k's
images and telemetry, and samples the flow-matching noise from ``chunk_seed(episode seed, k)``: a run with a
given seed is a function of the seed alone, bit for bit (tools/replay.py, two runs compare identical).
Real time: each camera's newest frame, arrived at most 100 ms ago (the emulator's cycles run on its own clock, not
the firmware's), and the telemetry up to k; the noise seed is the same function of (seed, k); chunk latency
(state received -> chunk published) is logged at exit.

Bad input publishes nothing (the firmware's own watchdog then holds the arm) and says why on TAO_POLICY_EVENT:
a camera without its frame, a telemetry gap, a non-finite wrench or state, a stale state, a non-finite output.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time
import tomllib
from collections import OrderedDict

import lcm
import numpy as np

from tao import chunk_t, image_t, telemetry_batch_t
from taohil import camera
from taohil.env import LCM_URL, ROOT

from host_policy.data.observation import state_vector
from host_policy.data.schema import WINDOW_LEN

from .chunk_source import ARM_NAMES, FRAME_PERIOD_US, NoChunk, Policy, Prediction, serve

INPUT_TIMEOUT_S = 1.0  # lockstep: how long a request waits for its cycle's images and telemetry [s]
                       # (below hil_run's --chunk-wait-ms 3000: a refusal happens before the firmware gives up)
TELEMETRY_WAIT_RT_S = 0.02  # real time: the telemetry up to k precedes the state; allow for the other socket [s]
MAX_IMAGE_AGE_S = 0.1  # real time: the newest frame of each camera arrived at most this long ago [s] (3 frames)
KEEP_SAMPLES = 4096  # telemetry samples kept (4 s at 1 kHz)
KEEP_FRAMES = 16  # frames kept per camera
RECV_BUF_BYTES = 4 << 20  # the inputs' socket receive buffer (capped by net.core.rmem_max)


# The gripper column's physical range (the firmware refuses a chunk outside 0 .. TAO_CHUNK_GRIPPER_MAX_M, refproc.h):
# a regressed opening a hair below 0 means "closed", not a chunk to throw away with its joint targets.
GRIPPER_MAX_M = 0.2

# A chunk must last from its request until the next chunk is in: one request per 6 states (198 ms) plus the
# firmware's policy latency (--policy-latency-ms, default 50 ms). The training's tiny preset (K = 4, 133 ms) is
# for offline tests only.
MIN_CHUNK_SPAN_S = 0.198 + 0.050


def chunk_seed(episode_seed: int, cycle: int) -> int:
    """The flow-matching noise stream of the chunk answering the observation of `cycle` in episode `episode_seed`:
    the seed in the high 32 bits, the cycle in the low 32 (host_policy/model/noise.py mixes it; distinct pairs
    give distinct streams)."""
    return ((int(episode_seed) & 0xFFFFFFFF) << 32) | (int(cycle) & 0xFFFFFFFF)


def task_instruction(task: str) -> str:
    """The instruction text of a task's scene (sim_ode/scenes/tasks/<task>.toml, [task] instruction)."""
    with open(os.path.join(ROOT, "sim_ode", "scenes", "tasks", f"{task}.toml"), "rb") as f:
        return tomllib.load(f)["task"]["instruction"]


class NodeInputs:
    """The node's inputs besides the state: the 1 kHz wrench (cycle -> F_ext) and the cameras' frames
    (camera -> cycle -> Frame). Fed message by message (:meth:`feed`) from its own LCM thread (:meth:`start`)
    or from a log (tests, offline parity), read under a condition variable."""

    def __init__(self, arm: int, cameras, keep_samples: int = KEEP_SAMPLES, keep_frames: int = KEEP_FRAMES):
        self.arm_name = ARM_NAMES[arm]
        self.cameras = tuple(cameras)
        self.tel_channel = f"TAO_TELEMETRY_{self.arm_name}"
        self.cam_channels = {camera.CHANNELS[c]: c for c in self.cameras}
        self.wrench: OrderedDict[int, np.ndarray] = OrderedDict()
        self.frames: dict[str, OrderedDict[int, camera.Frame]] = {c: OrderedDict() for c in self.cameras}
        self.rx_time: dict[str, float] = {}  # camera -> when its newest frame arrived (monotonic [s])
        self.keep_samples, self.keep_frames = keep_samples, keep_frames
        self.bad = 0  # undecodable messages
        self.last_error = ""
        self._cv = threading.Condition()
        self._stop = False
        self._thread = None

    def channels(self) -> list[str]:
        return [self.tel_channel, *self.cam_channels]

    def feed(self, channel: str, data: bytes) -> None:
        try:
            if channel == self.tel_channel:
                b = telemetry_batch_t.decode(data)
                with self._cv:
                    for m in b.samples:
                        self.wrench[int(m.cycle)] = np.asarray(m.wrench_ext, np.float64)
                    while len(self.wrench) > self.keep_samples:
                        self.wrench.popitem(last=False)
                    self._cv.notify_all()
            elif channel in self.cam_channels:
                f = camera.Frame.from_msg(image_t.decode(data))
                if f.camera != self.cam_channels[channel]:
                    raise ValueError(f"camera {f.camera!r} on {channel}")
                with self._cv:
                    per = self.frames[f.camera]
                    per.pop(f.cycle, None)  # a re-sent cycle becomes the newest
                    per[f.cycle] = f
                    self.rx_time[f.camera] = time.monotonic()
                    while len(per) > self.keep_frames:
                        per.popitem(last=False)
                    self._cv.notify_all()
        except (ValueError, IndexError, KeyError) as e:
            self.bad += 1
            self.last_error = f"{channel}: {e}"

    def start(self, url: str = LCM_URL) -> "NodeInputs":
        # Three 96x96 frames arrive in one burst per 33 ms: LCM's default per-subscription queue (30 messages,
        # the excess silently dropped) and socket buffer lose some on a busy machine; neither bound here.
        lc = lcm.LCM(f"{url}{'&' if '?' in url else '?'}recv_buf_size={RECV_BUF_BYTES}")
        for ch in self.channels():
            lc.subscribe(ch, self.feed).set_queue_capacity(0)  # 0: unbounded

        def loop():
            while not self._stop:
                try:
                    lc.handle_timeout(50)
                except OSError:  # EINTR (a signal landed on this thread): go on until close()
                    pass
        self._thread = threading.Thread(target=loop, name="node-inputs", daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop = True
        if self._thread is not None:
            self._thread.join(timeout=1.0)

    # -- look-ups (under the lock) ----------------------------------------------------------------------
    def _window(self, cycle: int, n: int) -> tuple[np.ndarray | None, str]:
        need = [max(k, 0) for k in range(cycle - n + 1, cycle + 1)]
        missing = [k for k in need if k not in self.wrench]
        if missing:
            have = (f"has cycles {next(iter(self.wrench))}..{next(reversed(self.wrench))}" if self.wrench
                    else "has none")
            return None, (f"telemetry: {len(set(missing))} of the wrench samples of cycles {need[0]}..{cycle} "
                          f"missing (the node {have})")
        return np.stack([self.wrench[k] for k in need]), ""

    def _exact_images(self, cycle: int) -> tuple[dict | None, str]:
        got = {c: self.frames[c].get(cycle) for c in self.cameras}
        miss = [c for c, f in got.items() if f is None]
        if miss:
            last = {c: (next(reversed(self.frames[c])) if self.frames[c] else None) for c in miss}
            return None, "camera: no frame of cycle %d from %s" % (
                cycle, ", ".join(f"{c} (newest {'none' if v is None else f'cycle {v}'})" for c, v in last.items()))
        return {c: f.rgb for c, f in got.items()}, ""

    def _newest_images(self, max_age_s: float) -> tuple[dict | None, str]:
        # Real time: the emulator's cycles (its own clock) are not the firmware's, so freshness is judged by
        # arrival: each camera's newest frame, received at most max_age_s ago.
        out, bad, now = {}, [], time.monotonic()
        for c in self.cameras:
            per = self.frames[c]
            if not per:
                bad.append(f"{c} (no frame)")
                continue
            k = next(reversed(per))
            age = now - self.rx_time[c]
            if age > max_age_s:
                bad.append(f"{c} (newest, cycle {k}, arrived {age * 1e3:.0f} ms ago)")
            else:
                out[c] = per[k].rgb
        if bad:
            return None, f"camera: no frame in the last {max_age_s * 1e3:.0f} ms from " + ", ".join(bad)
        return out, ""

    def wait(self, cycle: int, exact_images: bool, timeout_s: float, tel_timeout_s: float | None = None,
             max_age_s: float = MAX_IMAGE_AGE_S) -> tuple[np.ndarray, dict]:
        """(wrench window [WINDOW_LEN, 6], images {camera: rgb}) of `cycle`, waiting at most timeout_s (the
        telemetry at most tel_timeout_s); NoChunk saying what is missing."""
        t0 = time.monotonic()
        with self._cv:
            while True:
                win, why_w = self._window(cycle, WINDOW_LEN)
                imgs, why_i = self._exact_images(cycle) if exact_images else self._newest_images(max_age_s)
                if win is not None and imgs is not None:
                    return win, imgs
                left = t0 + timeout_s - time.monotonic()
                if win is None and tel_timeout_s is not None:
                    left = min(left, t0 + tel_timeout_s - time.monotonic())
                if imgs is None and not exact_images:
                    left = min(left, 0.0)  # real time: take what is there
                if left <= 0:
                    raise NoChunk(why_w or why_i)
                self._cv.wait(min(left, 0.05))


class LearnedPolicy(Policy):
    """A TrainedPolicy bundle (host_policy.model.bundle) answering states with chunks."""

    def __init__(self, bundle, inputs: NodeInputs, instruction: str, seed: int, realtime: bool = False,
                 input_timeout_s: float = INPUT_TIMEOUT_S, die_at: float | None = None):
        self.bundle, self.inputs, self.instruction = bundle, inputs, instruction
        self.seed, self.realtime, self.input_timeout_s, self.die_at = int(seed), realtime, input_timeout_s, die_at
        sha = bundle.manifest.get("weights", {}).get("sha256", "")
        self.model_id = f"{bundle.name}-{bundle.backend}" + (f"-{sha[:12]}" if sha else "")
        self.num_frames = bundle.cfg.chunk_k
        span_s = self.num_frames * FRAME_PERIOD_US * 1e-6
        if span_s < MIN_CHUNK_SPAN_S:
            raise ValueError(f"{bundle.name}: a chunk of {self.num_frames} frames spans {span_s * 1e3:.0f} ms, less than "
                             f"the {MIN_CHUNK_SPAN_S * 1e3:.0f} ms from one chunk request to the next chunk's arrival: "
                             "the firmware would run out of reference between chunks")

    def observe(self, state) -> dict:
        """The network's inputs for `state` (waits for its images and telemetry); NoChunk when unusable."""
        win, imgs = self.inputs.wait(int(state.cycle), exact_images=not self.realtime, timeout_s=self.input_timeout_s,
                                     tel_timeout_s=TELEMETRY_WAIT_RT_S if self.realtime else None)
        s = state_vector(state.q, state.qd, getattr(state, "gripper_opening", 0.0))
        try:
            return self.bundle.builder.build(s, np.asarray(state.wrench_ext), win, imgs, self.instruction)
        except ValueError as e:
            raise NoChunk(f"observation: {e}") from None

    def predict(self, state) -> Prediction:
        if self.die_at is not None and state.utime * 1e-6 >= self.die_at:
            os.kill(os.getpid(), signal.SIGKILL)  # fault injection: an abrupt death at a set episode time
        obs = self.observe(state)
        c = self.bundle.predict(obs, chunk_seed(self.seed, state.cycle))
        if not all(np.all(np.isfinite(a)) for a in (c.q_target, c.wrench_d, c.gripper, c.p_contact)):
            raise NoChunk("output: the network produced non-finite values")
        return Prediction(q_target=c.q_target, wrench_d=c.wrench_d, p_contact=executed_p_contact(self.bundle.control,
                                                                                                  c.p_contact),
                          gripper=np.clip(c.gripper, 0.0, GRIPPER_MAX_M))


def executed_p_contact(control: str, p_contact: float) -> float:
    """The contact probability the firmware's gate receives. A bundle whose `control` is "position" (the base,
    base + F-FiLM: no force control, Tables III/IV) is tracked by position whatever its contact head says (0: the
    gate stays in the position branch); "force" passes the head's estimate on, clamped to [0, 1]."""
    if control == "position":
        return 0.0
    if control != "force":
        raise ValueError(f"bundle control {control!r}: not position or force")
    return min(max(float(p_contact), 0.0), 1.0)


def lockstep_observations(log_path: str, arm: int, cameras) -> tuple[list, NodeInputs]:
    """Offline: the chunk requests of a run's log (all.lcmlog), each cycle once, and a NodeInputs fed with every
    telemetry and camera message of the log. Inputs are looked up by cycle, so LearnedPolicy.observe(state) on
    them rebuilds exactly what the node computed live for that state."""
    from tao import state_t
    name = ARM_NAMES[arm]
    inputs = NodeInputs(arm, cameras, keep_samples=10 ** 9, keep_frames=10 ** 9)
    wanted = set(inputs.channels())
    states, seen = [], set()
    for ev in lcm.EventLog(log_path, "r"):
        if ev.channel in wanted:
            inputs.feed(ev.channel, ev.data)
        elif ev.channel == f"TAO_STATE_{name}":
            s = state_t.decode(ev.data)
            if s.chunk_request and s.cycle not in seen:
                seen.add(s.cycle)
                states.append(s)
    return states, inputs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m host_policy.runtime.policy_node",
                                 description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--arm", choices=["right", "left"], default="right")
    ap.add_argument("--weights", required=True, help="<name>.taow (with <name>.stats.json beside it)")
    ap.add_argument("--backend", choices=["c", "torch"], default="c")
    ap.add_argument("--seed", type=int, default=0, help="episode seed: the noise of chunk k is chunk_seed(seed, k)")
    ap.add_argument("--task", default=None, help="take the instruction from this task's scene")
    ap.add_argument("--instruction", default=None, help="the instruction text (default: the task's)")
    ap.add_argument("--realtime", action="store_true", help="own 5 Hz clock (else: answer lockstep chunk requests)")
    ap.add_argument("--input-timeout", type=float, default=INPUT_TIMEOUT_S,
                    help="lockstep: wait at most this long for a cycle's images and telemetry [s]")
    ap.add_argument("--duration", type=float, default=None, help="stop after this many wall seconds")
    ap.add_argument("--stats", default=None, help="write chunk count, latency p50/p99/max and refusals as JSON")
    ap.add_argument("--die-at", type=float, default=None,
                    help="fault injection: kill this process (SIGKILL) at the first request at or after this "
                         "episode time [s]")
    ap.add_argument("--lcm", default=LCM_URL)
    ap.add_argument("--tool", default=None, help="ignored (the runner passes every chunk source its tool)")
    a = ap.parse_args(argv)
    if a.instruction is None and a.task is None:
        ap.error("--instruction or --task: the policy is conditioned on the instruction")
    instruction = a.instruction if a.instruction is not None else task_instruction(a.task)
    from host_policy.model.bundle import TrainedPolicy
    if a.backend == "torch":
        import torch
        torch.set_num_threads(1)  # one chunk at a time on a shared machine: threads add jitter, not speed
    try:
        bundle = TrainedPolicy.load(a.weights, backend=a.backend)
    except (OSError, ValueError, RuntimeError) as e:
        print(f"policy_node: cannot load {a.weights}: {e}", file=sys.stderr)
        return 2
    arm = chunk_t.ARM_RIGHT if a.arm == "right" else chunk_t.ARM_LEFT
    inputs = NodeInputs(arm, bundle.spec.cameras).start(a.lcm)
    pol = LearnedPolicy(bundle, inputs, instruction, a.seed, realtime=a.realtime, input_timeout_s=a.input_timeout,
                        die_at=a.die_at)
    print(f"[policy_node] {a.arm} arm, {pol.model_id} ({bundle.control}), K = {pol.num_frames}, cameras "
          f"{','.join(bundle.spec.cameras)}, seed {a.seed}, {'real time' if a.realtime else 'lockstep requests'}, "
          f"instruction {instruction!r}", flush=True)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())  # the runner's stop: a clean exit with the figures
    serve(pol, arm, a.lcm, realtime=a.realtime, duration_s=a.duration, log=lambda m: print(m, flush=True),
          stats_path=a.stats, stop=stop)
    inputs.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
