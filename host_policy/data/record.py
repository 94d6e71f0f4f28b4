"""Recorded HIL episodes -> LeRobot datasets in the schema of CONTRACTS.md §5 (the recorder of issue 16).

An episode is recorded as what the robot side saw, then converted after the run (deterministic, and nothing
on the 1 kHz path waits for a recorder):

- during the run (taohil.episode): the firmware writes ``firmware.lcmlog`` itself (every 30 Hz state, every
  1 kHz telemetry sample, every chunk it accepted and the cycle it took effect; nothing is lost there: the
  firmware counts ``out_dropped``), and ``taohil.lcm_record`` in the same network namespace writes ``all.lcmlog``
  (every channel: the emulator's TAO_SIM_TRUTH and TAO_SIM_EPISODE, the cameras' TAO_CAMERA_*);
- after it, :func:`episode_from_logs` builds one frame per 30 Hz state (cycle k with k % 33 == 0, from the
  first state to the last one the emulator ran) and refuses a recording that has a gap anywhere
  (:class:`RecordingIncomplete`: a missing state, telemetry sample, truth sample or image);
- :func:`write_dataset` writes the episodes through lerobot's own ``LeRobotDataset`` (create / add_frame /
  save_episode / finalize; camera images as its video features) plus ``meta/tao_episodes.jsonl`` (one JSON per
  episode: task, variant, seed, instruction, expert, outcome, success, failed) and the full-rate compensated
  wrench of each episode in ``meta/tao_wrench_1khz/episode_NNNNNN.npy``.

What a frame at cycle c holds (§5): the state of cycle c (q, qd, gripper opening), its compensated wrench,
the 64 telemetry samples of cycles c-63..c (oldest first; at the start of an episode the first sample is
repeated), the action the chunk source commanded for this frame (the chunk computed from the newest
observation at or before c, at its frame j = round((c - obs_cycle) / frame period)): 7 joint targets, the
gripper target and the desired wrench; the contact label; the force-critical flag; the cycle. LeRobot's
timestamp is frame_index / 30 s; the states are 33 cycles (33 ms) apart, so the firmware time of a frame is
observation.cycle x 1 ms, not its timestamp (1 % apart).

Contact label c_t (emulator truth, allowed in labels, never in observations): 1 when the task-relevant pair
touched in any truth sample of the frame's period (c - 33, c]; the emulator publishes truth every
``truth_every`` cycles (a divisor of 33; a task's runs publish it on the states' cycles, 33, so c_t is the
truth of the frame's own cycle). The pair comes from the task's ``contact`` setting: ``"field:task_contact"``
= the task's own flag in sim_truth_t (CONTRACTS §3: pad on the pump head, eraser on the board, ...; the
default), or ``"object:NAME"`` = sim_object_t.robot_contact of that scene object. Frame 0 shows the state
before the first period: c_0 = 0.

Expert success (the episode's ``success``; ``failed`` = not success): the emulator's final task outcome is a
success (its END event's status, tao.sim_episode_t), no robot FAULT event, and the firmware never faulted.

Force-critical flag (the segments force-attentive modality dropout masks, paper eq. 8): see
:class:`ForceCriticalRule` (contact onsets and load changes, from c_t and the recorded wrench only).

Training uses the episodes that :func:`training_episodes` returns: the expert succeeded (``failed`` false).
Failed expert episodes stay in the dataset, flagged, so the success rate is measured on everything recorded.
"""
from __future__ import annotations

import dataclasses
import json
import logging
import os
import shutil
import warnings

import numpy as np

# lerobot would look its datasets up on the Hugging Face hub; these are local files only. SVT-AV1 (the video
# encoder) logs its configuration at info level for every video: errors only.
os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("SVT_LOG", "1")

from . import schema

FPS = schema.FPS
STATE_EVERY = 33            # the firmware's state period [cycles] (CONTRACTS §1)
WINDOW = schema.WINDOW_LEN  # samples of the 1 kHz wrench in observation.wrench_window
SCHEMA_VERSION = 1
EPISODES_FILE = schema.EPISODES_FILE
WRENCH_DIR = "meta/tao_wrench_1khz"
# The chunk's gripper column (CONTRACTS §2); a chunk record of the layout before the gripper reads as 0.
CHUNK_GRIPPER = "gripper"   # chunk_t: finger opening target per frame [m]
WRENCH_NAMES = ["fx", "fy", "fz", "tx", "ty", "tz"]
JOINTS = [f"joint{i}" for i in range(1, 8)]


class RecordingIncomplete(RuntimeError):
    """The run's logs miss something a frame needs (the run is retried, never half-recorded)."""


@dataclasses.dataclass(frozen=True)
class ForceCriticalRule:
    """Frames inside force-critical segments (the paper: contact onsets and load changes, e.g. the lift of a can).

    A frame t is force-critical when
      (a) a contact onset (c 0 -> 1 at frame o) lies within o - onset_before_s <= t <= o + onset_after_s, or
      (b) it lies within dilate_s of a load change: |F_t - F_{t-h}| > load_step_N with h = load_horizon_s, where
          F_t is the compensated force (x, y, z) averaged over the 1 kHz samples of the smooth_s before frame
          t's cycle. (A full 0.4 kg can lifted adds 3.9 N; a 10 N press ramp over 0.8 s changes up to 2.3 N per
          100 ms; the 100 ms average removes the ~10 Hz stick-slip of a tool sliding at the friction limit.)
    Load changes are looked for only once the firmware's F/T bias capture at start-up is over (before it the
    compensated wrench is not yet compensated). From c_t and the recorded wrench only; per task overridable
    (config/demos.toml)."""

    onset_before_s: float = 0.1
    onset_after_s: float = 0.3
    load_step_N: float = 1.0
    load_horizon_s: float = 0.1
    smooth_s: float = 0.1
    dilate_s: float = 0.1

    def __call__(self, contact: np.ndarray, frame_cycles: np.ndarray, force_1khz: np.ndarray,
                 valid_from_cycle: int, fps: float = FPS, dt_s: float = 1e-3) -> np.ndarray:
        """contact (N,) per frame; force_1khz (M, 3) indexed by cycle; the flag (N,) bool."""
        n = len(contact)
        c = contact.astype(bool)
        flag = np.zeros(n, bool)
        for o in np.nonzero(c[1:] & ~c[:-1])[0] + 1:
            flag[max(0, o - round(self.onset_before_s * fps)):o + round(self.onset_after_s * fps) + 1] = True
        m = max(1, round(self.smooth_s / dt_s))
        csum = np.concatenate([np.zeros((1, 3)), np.cumsum(force_1khz, axis=0, dtype=np.float64)])
        lo = np.clip(frame_cycles - m + 1, 0, None)
        f_avg = (csum[frame_cycles + 1] - csum[lo]) / (frame_cycles + 1 - lo)[:, None]
        h = max(1, round(self.load_horizon_s * fps))
        step = np.zeros(n, bool)
        if n > h:
            valid = frame_cycles[:-h] - m + 1 >= valid_from_cycle
            step[h:] = valid & (np.linalg.norm(f_avg[h:] - f_avg[:-h], axis=1) > self.load_step_N)
        d = round(self.dilate_s * fps)
        for i in np.nonzero(step)[0]:
            flag[max(0, i - h - d):i + d + 1] = True  # the change spans frames i-h..i
        return flag


@dataclasses.dataclass
class RecordConfig:
    """What the converter needs to know about the run (from the task's entry in config/demos.toml)."""

    task: str
    variant: str
    seed: int
    instruction: str = ""                # "" = the scene's (the START event's)
    contact: str = "field:task_contact"  # "field:NAME" or "object:NAME"
    cameras: tuple = ()                 # camera names (TAO_CAMERA_<NAME>); () = no image features
    truth_every: int = STATE_EVERY
    arm: str = "RIGHT"
    force_critical: ForceCriticalRule = ForceCriticalRule()


@dataclasses.dataclass
class Episode:
    frames: dict          # feature key -> (N, ...) array (images: uint8 (N, H, W, 3))
    wrench_1khz: np.ndarray  # structured (M,): cycle int64, wrench (6,) float32: the whole compensated stream
    meta: dict            # one line of meta/tao_episodes.jsonl (without episode_index)

    @property
    def num_frames(self) -> int:
        return len(self.frames["observation.cycle"])

    def save(self, path: str) -> None:
        """Into one .npz (the pool's cache of a converted episode; compressed: 96x96 images of three cameras are
        ~40 MB an episode raw) + its meta as JSON beside it."""
        np.savez_compressed(path, wrench_1khz=self.wrench_1khz,
                            **{k.replace(".", "__"): v for k, v in self.frames.items()})
        with open(path + ".json", "w") as f:
            json.dump(self.meta, f, indent=1, sort_keys=True)

    @classmethod
    def load(cls, path: str) -> "Episode":
        with np.load(path) as z:
            frames = {k.replace("__", "."): z[k] for k in z.files if k != "wrench_1khz"}
            w = z["wrench_1khz"]
        with open(path + ".json") as f:
            return cls(frames, w, json.load(f))


# --------------------------------------------------------------------------------------------- reading a run
def _events(path: str, decoders: dict) -> dict:
    import lcm
    out = {ch: [] for ch in decoders}
    for ev in lcm.EventLog(path, "r"):
        dec = decoders.get(ev.channel)
        if dec is not None:
            out[ev.channel].append(dec.decode(ev.data))
    return out


def _fields(msg) -> dict:
    return {k: getattr(msg, k) for k in msg.__slots__ if k not in ("utime", "seq")}


EPISODE_KINDS = {0: "START", 1: "SUCCESS", 2: "FAILURE", 3: "FAULT", 4: "END"}


def outcome(events: list, contact: np.ndarray) -> tuple[bool, dict]:
    """(success, the outcome record) from the emulator's TAO_SIM_EPISODE events (the module doc's rule); the
    record is taohil.episode.task_outcome's (summary.json's ``outcome``) plus every event."""
    from taohil.episode import task_outcome
    out = task_outcome(events, list(contact))
    if out is None:
        raise RecordingIncomplete("the emulator ran no task (TAO_SIM_EPISODE START without a task name): "
                                  "demonstrations record the tasks of sim_ode/scenes/tasks")
    out["events"] = [dict(_fields(e), kind=EPISODE_KINDS.get(e.kind, str(e.kind))) for e in events]
    ok = out["success"] and out["ended"] and not out["faults"]
    if out["faults"]:
        out["reason"] = "; ".join([out["reason"]] * bool(out["reason"]) + out["faults"])
    return ok, out


def contact_from_truth(truths: list, spec: str) -> np.ndarray:
    """The task-relevant contact flag of each truth sample (see the module doc for `spec`)."""
    kind, _, name = spec.partition(":")
    if kind == "field":
        if not truths or not hasattr(truths[0], name):
            raise ValueError(f"contact {spec!r}: sim_truth_t has no field {name!r}")
        return np.array([bool(getattr(t, name)) for t in truths])
    if kind == "object":
        flags = []
        for t in truths:
            o = next((o for o in t.objects if o.name == name), None)
            if o is None:
                raise ValueError(f"contact {spec!r}: no object {name!r} in the emulator's truth "
                                 f"(objects: {[o.name for o in t.objects]})")
            flags.append(bool(o.robot_contact))
        return np.array(flags)
    raise ValueError(f"contact {spec!r}: want 'object:NAME' or 'field:NAME'")


def frame_contact(frame_cycles: np.ndarray, truth_cycles: np.ndarray, flags: np.ndarray,
                  truth_every: int, state_every: int = STATE_EVERY) -> np.ndarray:
    """c_t per frame: any flagged truth sample in (c - state_every, c]; every such sample must be there."""
    if state_every % truth_every:
        raise ValueError(f"truth_every {truth_every} does not divide the state period {state_every}")
    by_cycle = dict(zip(truth_cycles.tolist(), flags.tolist()))
    out = np.zeros(len(frame_cycles), np.float32)
    for i, c in enumerate(frame_cycles.tolist()):
        want = [k for k in range(c - state_every + 1, c + 1) if k > 0 and k % truth_every == 0]
        missing = [k for k in want if k not in by_cycle]
        if missing:
            raise RecordingIncomplete(f"no emulator truth for cycles {missing[:5]} (frame at cycle {c})")
        out[i] = float(any(by_cycle[k] for k in want))
    return out


def _images(msgs: list, name: str, frame_cycles: np.ndarray) -> np.ndarray:
    """(N, H, W, 3) uint8 of one camera: the image rendered at each frame's cycle (lockstep, CONTRACTS §1)."""
    by_cycle = {m.cycle: m for m in msgs}
    missing = [c for c in frame_cycles.tolist() if c not in by_cycle]
    if missing:
        raise RecordingIncomplete(f"camera {name}: no image for cycles {missing[:5]} ({len(missing)} frames)"
                                  + ("; is the emulator rendering cameras (issue 14)?" if not msgs else ""))
    imgs = []
    for c in frame_cycles.tolist():
        m = by_cycle[c]
        if m.encoding != "rgb8" or m.size != m.width * m.height * 3:
            raise ValueError(f"camera {name} cycle {c}: encoding {m.encoding!r} size {m.size} for {m.width}x{m.height}")
        imgs.append(np.frombuffer(bytes(m.data), np.uint8).reshape(m.height, m.width, 3))
    return np.stack(imgs)


def wrench_valid_from(run_dir: str) -> int:
    """The first cycle whose compensated wrench is compensated: after the F/T bias capture at start-up
    (ftcomp.rezero_samples of the config the firmware ran, from its record log) and one frame period for the
    30 Hz low-pass to settle."""
    import tomllib

    import lcm
    from tao import rec_meta_t
    for ev in lcm.EventLog(os.path.join(run_dir, "firmware.lcmlog"), "r"):
        if ev.channel == "TAO_REC_META":
            cfg = tomllib.loads(rec_meta_t.decode(ev.data).config_text)
            return int(cfg["common"]["ftcomp"]["rezero_samples"]) + STATE_EVERY
    raise RecordingIncomplete("firmware.lcmlog has no TAO_REC_META (the config the firmware ran)")


def lockstep_broken(fw_events: list, sim_events: list, end_cycle: int) -> str | None:
    """Why a lockstep run is not a function of its seed, or None. Its watchdogs are wall-clock timeouts: the
    firmware running on without the requested chunk (--chunk-wait-ms), without a period's joint state + wrench
    after its SYNC (--feedback-timeout-ms) or without the robot's SYNC before the emulator ended
    (--sync-timeout-ms), the emulator faulting a period whose command never came. A recording with any of them
    is refused (and recorded again), not kept as an expert failure."""
    from taohil.hil_log import LOCKSTEP_WATCHDOG_TEXTS
    for e in fw_events:
        if e.kind == 5 and (any(t in e.text for t in LOCKSTEP_WATCHDOG_TEXTS)
                            or ("bus silence" in e.text and e.cycle < end_cycle)):
            return f"firmware, cycle {e.cycle}: {e.text}"
    for e in sim_events:
        if e.kind == 3 and "LOCKSTEP_TIMEOUT" in e.reason:
            return f"emulator, cycle {e.cycle}: {e.reason}"
    return None


def episode_from_logs(run_dir: str, cfg: RecordConfig) -> Episode:
    """One recorded run (taohil.episode's --out folder) -> an Episode (module doc). Raises RecordingIncomplete
    when a log misses anything a frame needs."""
    from tao import sim_episode_t, sim_truth_t
    from taohil import hil_log

    log = hil_log.read(os.path.join(run_dir, "firmware.lcmlog"))
    if cfg.arm not in log.telemetry or not log.states.get(cfg.arm):
        raise RecordingIncomplete(f"firmware.lcmlog has no telemetry/states of the {cfg.arm} arm")
    decoders = {"TAO_SIM_TRUTH": sim_truth_t, "TAO_SIM_EPISODE": sim_episode_t}
    cams = {f"TAO_CAMERA_{c.upper()}": c for c in cfg.cameras}
    if cams:
        try:
            from tao import image_t  # the cameras' type (issue 14)
        except ImportError:
            raise RecordingIncomplete(f"cameras {list(cfg.cameras)} configured, but this build has no tao.image_t "
                                      "(the emulator's cameras, issue 14)") from None
        decoders.update({ch: image_t for ch in cams})
    ev = _events(os.path.join(run_dir, "all.lcmlog"), decoders)
    truths = [t for t in ev["TAO_SIM_TRUTH"] if t.arm == {"RIGHT": 0, "LEFT": 1}[cfg.arm]]
    episode_events = ev["TAO_SIM_EPISODE"]
    if not truths or not any(e.kind == 4 for e in episode_events):
        raise RecordingIncomplete("all.lcmlog has no emulator truth or no END event: the run did not finish")
    end_cycle = next(e.cycle for e in episode_events if e.kind == 4)

    broken = lockstep_broken(log.events, episode_events, end_cycle)
    if broken:
        raise RecordingIncomplete(f"the lockstep run lost its determinism ({broken}): machine overloaded?")
    tel = log.telemetry[cfg.arm]
    if len(tel.cycle) == 0 or tel.cycle[0] != 0 or np.any(np.diff(tel.cycle) != 1):
        raise RecordingIncomplete("the 1 kHz telemetry does not run without a gap from cycle 0")
    # In lockstep the firmware re-publishes a state (same cycle, new seq) when its chunk request went unanswered
    # for a while (io_stats_t.chunk_retries): one frame per cycle, the first copy.
    last = min(end_cycle, int(tel.cycle[-1]))
    first_copy: dict = {}
    for s in log.states[cfg.arm]:
        if s.cycle <= last:
            first_copy.setdefault(s.cycle, s)
    states = list(first_copy.values())
    cycles = np.array([s.cycle for s in states], np.int64)
    if len(cycles) < 2 or cycles[0] != 0 or np.any(np.diff(cycles) != STATE_EVERY):
        raise RecordingIncomplete(f"the 30 Hz states are not every {STATE_EVERY} cycles from cycle 0")
    n = len(cycles)

    # The 1 kHz window of each frame: samples of cycles c-63..c (telemetry index = cycle).
    w_ext = tel.wrench_ext.astype(np.float32)
    idx = np.clip(cycles[:, None] + np.arange(-WINDOW + 1, 1)[None, :], 0, None)
    window = w_ext[idx]                                                      # (N, 64, 6)
    wrench = np.array([s.wrench_ext for s in states], np.float32)
    grip = np.array([s.gripper_opening for s in states], np.float32)   # what the node's state_vector reads
    state = np.concatenate([np.array([s.q for s in states]), np.array([s.qd for s in states]), grip[:, None]],
                           axis=1).astype(np.float32)

    # The action of each frame: the newest chunk computed from an observation at or before it.
    chunks = sorted((r.chunk for r in log.chunks), key=lambda c: c.obs_cycle)
    obs = np.array([c.obs_cycle for c in chunks], np.int64)
    action = np.zeros((n, 8), np.float32)
    wrench_d = np.zeros((n, 6), np.float32)
    period_us = 1000
    for i, c in enumerate(cycles.tolist()):
        k = int(np.searchsorted(obs, c, side="right")) - 1
        if k < 0:
            raise RecordingIncomplete(f"no chunk computed from an observation at or before cycle {c}")
        ch = chunks[k]
        j = round((c - ch.obs_cycle) * period_us / ch.frame_period_us)
        if j >= ch.num_frames:
            raise RecordingIncomplete(f"cycle {c}: the newest chunk (obs {ch.obs_cycle}) has {ch.num_frames} frames,"
                                      f" frame {j} wanted")
        g = getattr(ch, CHUNK_GRIPPER, None)
        action[i, :7] = ch.q_target[j]
        action[i, 7] = float(g[j]) if g is not None else 0.0
        wrench_d[i] = ch.wrench_d[j]

    flags = contact_from_truth(truths, cfg.contact)
    contact = frame_contact(cycles, np.array([t.cycle for t in truths]), flags, cfg.truth_every)
    critical = cfg.force_critical(contact, cycles, w_ext[:, :3], wrench_valid_from(run_dir)).astype(np.float32)

    frames = {
        "observation.state": state,
        "observation.wrench": wrench,
        "observation.wrench_window": window,
        "action": action,
        "action.wrench_desired": wrench_d,
        "contact": contact[:, None],
        "force_critical": critical[:, None],
        "observation.cycle": cycles[:, None],
    }
    for ch, name in cams.items():
        frames[f"observation.images.{name}"] = _images(ev[ch], name, cycles)

    last = int(cycles[-1])
    w1k = np.zeros(last + 1, dtype=[("cycle", np.int64), ("wrench", np.float32, (6,))])
    w1k["cycle"], w1k["wrench"] = tel.cycle[:last + 1], w_ext[:last + 1]
    success, out = outcome(episode_events, flags)
    fw_fault = any(s.mode == 3 for s in states)  # event_t.MODE_FAULT: the firmware stopped the arm
    if fw_fault:
        success, out["reason"] = False, (out["reason"] + "; " if out["reason"] else "") + "firmware fault"
    out["firmware_fault"] = fw_fault
    meta = {"task": cfg.task, "variant": cfg.variant, "seed": cfg.seed,
            "instruction": cfg.instruction or out["instruction"],
            "expert": chunks[0].model_id if chunks else "", "success": success, "failed": not success,
            "outcome": out, "frames": n, "cycles": [0, last], "contact_fraction": float(contact.mean()),
            "force_critical_fraction": float(critical.mean()), "cameras": list(cfg.cameras),
            "schema_version": SCHEMA_VERSION}
    return Episode(frames, w1k, meta)


# ------------------------------------------------------------------------------------------- the dataset
FEATURE_NAMES = {  # LeRobot's per-axis names of the schema's vector features
    schema.STATE: [f"{j}.q" for j in JOINTS] + [f"{j}.qd" for j in JOINTS] + ["gripper"],
    schema.WRENCH: WRENCH_NAMES, schema.WINDOW: ["sample", "axis"],
    schema.ACTION: [f"{j}.q_target" for j in JOINTS] + ["gripper_target"], schema.WRENCH_D: WRENCH_NAMES,
    schema.CONTACT: ["c"], schema.FORCE_CRITICAL: ["force_critical"], schema.CYCLE: ["cycle"],
}


def features(cameras: dict[str, tuple[int, int]]) -> dict:
    """The LeRobot feature spec of §5 (host_policy.data.schema); cameras: name -> (height, width)."""
    feats = {f"observation.images.{c}": {"dtype": "video", "shape": (h, w, 3), "names": ["height", "width", "channels"]}
             for c, (h, w) in cameras.items()}
    feats.update({k: {"dtype": dtype, "shape": shape, "names": FEATURE_NAMES[k]}
                  for k, (dtype, shape) in schema.VECTOR_FEATURES.items()})
    return feats


def _embed_images_batched(dataset):
    """lerobot 0.4.4's embed_images maps datasets' embed_table_storage over an episode row by row (~15 ms a
    frame here, most of a dataset's write time, even without image columns: the videos are separate files).
    The same function over whole batches gives the same table; without image/audio columns (ours: the cameras
    are video features) it is the identity and is skipped, so the parquet's schema metadata lacks the
    fingerprint datasets records for a map (checked: equal tables, the same bytes from run to run)."""
    import datasets
    from datasets.table import embed_table_storage

    stored = tuple(getattr(datasets, n) for n in ("Image", "Audio", "Video", "Pdf") if hasattr(datasets, n))

    def embeds(ft) -> bool:
        if isinstance(ft, stored):
            return True
        if isinstance(ft, dict):
            return any(embeds(v) for v in ft.values())
        if isinstance(ft, (list, tuple)):
            return any(embeds(v) for v in ft)
        inner = getattr(ft, "feature", None)
        return inner is not None and embeds(inner)

    if not embeds(dataset.features):
        return dataset
    fmt = dataset.format
    return dataset.with_format("arrow").map(embed_table_storage, batched=True).with_format(**fmt)


_U8 = np.arange(256, dtype=np.int64)
_U8_SQUARED = (_U8 * _U8) % 256  # what batch ** 2 is in uint8


def _running_stats_update_by_value(self, batch: np.ndarray) -> None:
    """lerobot 0.4.4's RunningQuantileStats.update, for the uint8 frames its video encoder threads feed it (one
    call per camera frame: its column-wise means, min/max and a sort-based histogram per channel took ~4.6 ms
    of a 96 x 96 frame, more than encoding it). The same statistics from each channel's count of every byte
    value: the sums of integers are exact in float64 in any order, so the means are the same numbers (the
    squares wrap in uint8 as lerobot's batch ** 2 does), min/max are the extreme values present, and the
    histogram of the distinct values weighted by their counts puts each pixel in the bin np.histogram put it
    in. Other dtypes go to lerobot's own update. tests/demos/test_record.py holds the two equal."""
    batch = batch.reshape(-1, batch.shape[-1])
    if batch.dtype != np.uint8 or batch.shape[0] == 0:
        return _RUNNING_STATS_UPDATE(self, batch)
    n, d = batch.shape
    counts = [np.bincount(batch[:, i], minlength=256) for i in range(d)]
    present = [np.flatnonzero(c) for c in counts]
    new_min = np.array([p[0] for p in present], dtype=np.uint8)
    new_max = np.array([p[-1] for p in present], dtype=np.uint8)
    mean = np.array([float(c @ _U8) for c in counts]) / n
    mean_sq = np.array([float(c @ _U8_SQUARED) for c in counts]) / n
    if self._count == 0:
        self._mean, self._mean_of_squares = mean.copy(), mean_sq.copy()
        self._min, self._max = new_min, new_max
        self._histograms = [np.zeros(self._num_quantile_bins) for _ in range(d)]
        self._bin_edges = [np.linspace(self._min[i] - 1e-10, self._max[i] + 1e-10, self._num_quantile_bins + 1)
                           for i in range(d)]
    else:
        if d != self._mean.size:
            raise ValueError("The length of new vectors does not match the initialized vector length.")
        changed = np.any(new_max > self._max) or np.any(new_min < self._min)
        self._max = np.maximum(self._max, new_max)
        self._min = np.minimum(self._min, new_min)
        if changed:
            self._adjust_histograms()
    self._count += n
    self._mean += (mean - self._mean) * (n / self._count)
    self._mean_of_squares += (mean_sq - self._mean_of_squares) * (n / self._count)
    for i in range(d):
        hist, _ = np.histogram(present[i], bins=self._bin_edges[i], weights=counts[i][present[i]])
        self._histograms[i] += hist


def _patch_running_stats() -> None:
    global _RUNNING_STATS_UPDATE
    from lerobot.datasets.compute_stats import RunningQuantileStats
    if RunningQuantileStats.update is not _running_stats_update_by_value:
        _RUNNING_STATS_UPDATE = RunningQuantileStats.update
        RunningQuantileStats.update = _running_stats_update_by_value


_RUNNING_STATS_UPDATE = None


def write_dataset(root: str, repo_id: str, episodes, progress=None) -> int:
    """Write `episodes` (an iterable of Episode, in this order; consumed one at a time) as a LeRobot dataset at
    `root`, replacing what is there once it is complete. Returns the number of episodes. Deterministic: the same
    episodes give the same bytes (meta/stats.json is rewritten with sorted keys: lerobot orders it by a set of
    strings, i.e. by the interpreter's hash seed). Camera frames go straight to lerobot's streaming encoder
    threads (SVT-AV1, its defaults), not through a PNG per frame: a third of the wall time, the same CPU."""
    import itertools

    import datasets
    import lerobot.datasets.lerobot_dataset as lerobot_dataset
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    lerobot_dataset.embed_images = _embed_images_batched  # the name save_episode calls (see the function)
    _patch_running_stats()  # the encoder threads' per-frame image statistics (see the function)
    datasets.disable_progress_bars()  # one "Map" bar per episode otherwise
    # The mp4 muxer's info lines ("second pass: moving the moov atom", per video) where logging is at INFO (Ray).
    logging.getLogger("libav").setLevel(logging.WARNING)

    it = iter(episodes)
    first = next(it, None)
    if first is None:
        raise ValueError("no episodes to write")
    cams = {k.split(".", 2)[2]: v.shape[1:3] for k, v in first.frames.items() if k.startswith("observation.images.")}
    feats = features(cams)
    root = os.path.abspath(root)
    tmp = f"{root}.partial"
    shutil.rmtree(tmp, ignore_errors=True)
    ds = LeRobotDataset.create(repo_id, fps=FPS, features=feats, root=tmp, robot_type="agibot_g1_arm",
                               use_videos=bool(cams), streaming_encoding=True,
                               # Unbounded: lerobot's encoder drops a frame whose queue stays full for 0.1 s (live
                               # recording); on a loaded machine it did. An episode's frames are in memory anyway.
                               encoder_queue_maxsize=0)
    lines = []
    os.makedirs(os.path.join(tmp, WRENCH_DIR))
    e_idx = -1
    for e_idx, ep in enumerate(itertools.chain([first], it)):
        if set(ep.frames) != set(feats):
            raise ValueError(f"episode {ep.meta.get('seed')}: features {sorted(ep.frames)} differ from {sorted(feats)}")
        with warnings.catch_warnings():  # datasets turns the (1,)-shaped features into scalars, warning per frame
            warnings.filterwarnings("ignore", category=DeprecationWarning, module="datasets")
            for i in range(ep.num_frames):
                ds.add_frame({k: ep.frames[k][i] for k in feats} | {"task": ep.meta["instruction"]})
            ds.save_episode()
        np.save(os.path.join(tmp, WRENCH_DIR, f"episode_{e_idx:06d}.npy"), ep.wrench_1khz)
        lines.append(json.dumps({"episode_index": e_idx, **ep.meta}, sort_keys=True))
        if progress:
            progress(e_idx + 1)
    ds.finalize()
    check_video_frames(tmp)
    stats_path = os.path.join(tmp, "meta", "stats.json")
    with open(stats_path) as f:
        stats = json.load(f)
    with open(stats_path, "w") as f:
        json.dump(stats, f, indent=4, sort_keys=True)
    with open(os.path.join(tmp, EPISODES_FILE), "w") as f:
        f.write("\n".join(lines) + "\n")
    if os.path.exists(root):
        shutil.rmtree(root)
    os.replace(tmp, root)
    return e_idx + 1


def check_video_frames(root: str) -> None:
    """Every camera's videos hold exactly the dataset's frames (the encoder must have dropped none)."""
    import glob

    import av
    with open(os.path.join(root, "meta", "info.json")) as f:
        info = json.load(f)
    for key, ft in info["features"].items():
        if ft["dtype"] != "video":
            continue
        n = 0
        for path in sorted(glob.glob(os.path.join(root, "videos", key, "**", "*.mp4"), recursive=True)):
            with av.open(path) as c:
                n += sum(1 for _ in c.demux(c.streams.video[0]) if _.size)
        if n != info["total_frames"]:
            raise RuntimeError(f"{root}: {key} videos hold {n} frames, the dataset {info['total_frames']}")


def file_digests(root: str) -> dict:
    """SHA-256 of every file of a dataset, by path relative to its root: two generations compare equal."""
    import hashlib
    out = {}
    for folder, _, names in os.walk(root):
        for name in names:
            path = os.path.join(folder, name)
            with open(path, "rb") as f:
                out[os.path.relpath(path, root)] = hashlib.sha256(f.read()).hexdigest()
    return out


def read_episodes(root: str) -> list[dict]:
    """meta/tao_episodes.jsonl of a dataset: one dict per episode, in episode order."""
    with open(os.path.join(root, EPISODES_FILE)) as f:
        return [json.loads(line) for line in f if line.strip()]


def training_episodes(root: str) -> list[int]:
    """The documented training filter: the episode indices whose expert succeeded (failed is false)."""
    return [e["episode_index"] for e in read_episodes(root) if not e["failed"]]


def load(root: str, repo_id: str | None = None, **kw):
    """The dataset through lerobot (``LeRobotDataset(repo_id, root=root)``), local files only."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    return LeRobotDataset(repo_id or f"tao-force/{os.path.basename(os.path.normpath(root))}", root=root, **kw)
