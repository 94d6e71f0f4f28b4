"""A synthetic demonstration set in the §5 schema, written through lerobot's LeRobotDataset, for the tests and for
sizing the training (`make train-synth`). Not the emulator: a generator whose frames carry the structure the
policy has to learn, so that a falling loss means something.

    python -m host_policy.data.synthetic OUT_DIR [--episodes-per-task 4] [--frames 90] [--image 48x64] [--seed 0]

Per episode (seeded): a target position (x, y) in [-1, 1]^2 drawn as a task-coloured square in the head camera;
the joint trajectory approaches a pose that is a function of (x, y) (so the images decide the action), holds
contact over an interval [t_on, t_off) with a task-dependent force profile (c_t = 1 there, the 1 kHz wrench
generated at 1 kHz with sensor noise), and retreats. The wrist cameras show a bar whose length is the distance to
contact. blind_box: the gripper closes on a can at t_on, lifts it (a load change: F_z = -m g), and the route after
the lift (joint 2 up or down) is decided by the can's mass alone (full 0.45 kg / empty 0.1 kg): every image is
the same for both, only the wrench tells them apart. force_critical marks the frames around the contact onset
and the lift.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import warnings

import numpy as np

from . import schema

TASKS = {  # task -> (instruction, colour of its object in the head camera, normal force in contact [N])
    "blind_box": ("sort the can into the bin for its weight", (200, 60, 40), 0.0),
    "peel": ("peel the cucumber", (40, 170, 60), 6.0),
    "pump": ("press the pump head", (60, 80, 210), 12.0),
    "wipe": ("wipe the marks off the whiteboard", (220, 200, 40), 8.0),
    "cut": ("cut the cucumber", (160, 60, 200), 15.0),
}
CYCLES_PER_FRAME = 33  # firmware cycles (1 kHz) per 30 Hz state: k % 33 == 0
G = 9.81  # [m/s^2]
CAN_MASS = {True: 0.45, False: 0.10}  # [kg] full / empty
GRIPPER_OPEN, GRIPPER_CLOSED = 0.04, 0.012  # [m]
F_NOISE = 0.08  # [N] std of the 1 kHz force noise (torque noise a tenth of it, in Nm)
Q_HOME = np.array([0.0, -0.6, 0.0, -1.4, 0.0, 0.5, 0.0])  # [rad]


def _smooth(u):
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def episode(task: str, seed: int, frames: int, image_hw: tuple[int, int]) -> dict:
    """One synthetic episode: per-frame arrays of every §5 feature and the instruction."""
    r = np.random.default_rng(seed)
    instruction, colour, f_n = TASKS[task]
    h, w = image_hw
    n = frames
    t = np.arange(n)
    xy = r.uniform(-1.0, 1.0, 2)
    t_on = int(r.uniform(0.3, 0.4) * n)
    t_off = int(r.uniform(0.7, 0.8) * n)
    full = bool(r.integers(2)) if task == "blind_box" else False
    # joint trajectory [rad]: approach to a pose set by (x, y), a task motion in contact, retreat
    reach = np.zeros(7)
    reach[0], reach[1], reach[3] = 0.5 * xy[0], 0.3 * xy[1], 0.4
    approach = _smooth(t / max(t_on, 1))
    retreat = _smooth((t - t_off) / max(n - 1 - t_off, 1))
    q = Q_HOME + np.outer(approach * (1.0 - retreat), reach)
    in_contact = (t >= t_on) & (t < t_off)
    if task in ("wipe", "peel", "cut"):  # strokes along the surface while in contact
        stroke = np.where(in_contact, np.sin(2 * np.pi * (t - t_on) / 30.0), 0.0)
        q[:, 4] += 0.15 * stroke
    t_lift = t_on + 6
    if task == "blind_box":  # after the lift, the route depends on the mass only
        route = (1.0 if full else -1.0) * 0.5 * _smooth((t - t_lift) / 20.0)
        q[:, 1] += route
    q += r.normal(0.0, 2e-4, q.shape)  # encoder noise
    qd = np.gradient(q, 1.0 / schema.FPS, axis=0)
    gripper = np.full(n, GRIPPER_OPEN)
    if task == "blind_box":
        gripper[in_contact] = GRIPPER_CLOSED
    # desired and measured wrench at 1 kHz [N, Nm]; frame t is cycle 33 t
    n_cyc = (n - 1) * CYCLES_PER_FRAME + 1 + schema.WINDOW_LEN
    k = np.arange(n_cyc) - schema.WINDOW_LEN  # cycle index of each sample (the first 64 precede frame 0)
    tf = k / CYCLES_PER_FRAME  # time in frames
    ramp = _smooth((tf - t_on) / 4.0) * (1.0 - _smooth((tf - t_off + 2) / 2.0))
    wd = np.zeros((n_cyc, 6))
    if task == "blind_box":
        lift = _smooth((tf - t_lift) / 3.0) * (1.0 - _smooth((tf - t_off + 2) / 2.0))
        wd[:, 2] = -CAN_MASS[full] * G * lift
        wd[:, 0] = 1.5 * ramp  # grasp squeeze seen on the sensor
    else:
        wd[:, 2] = -f_n * ramp
        if task in ("wipe", "peel", "cut"):
            wd[:, 0] = 0.3 * f_n * ramp * np.sin(2 * np.pi * (tf - t_on) / 30.0)
        wd[:, 4] = 0.02 * wd[:, 2]  # lever arm of the tool [m]
    noise = r.normal(0.0, F_NOISE, (n_cyc, 6)) * np.array([1, 1, 1, 0.1, 0.1, 0.1])
    wrench_1k = wd + noise
    cyc = schema.WINDOW_LEN + t * CYCLES_PER_FRAME  # sample index of each frame's cycle
    window = np.stack([wrench_1k[c - schema.WINDOW_LEN + 1:c + 1] for c in cyc])
    critical = (np.abs(t - t_on - 2) <= 4)
    if task == "blind_box":
        critical |= (t >= t_lift) & (t < t_lift + 8)
    action = np.concatenate([np.vstack([q[1:], q[-1:]]), np.r_[gripper[1:], gripper[-1:]][:, None]], axis=1)
    images = _render(task, colour, xy, approach * (1.0 - retreat), in_contact, (h, w))
    return {
        "task": task, "instruction": instruction, "seed": seed, "full": full,
        schema.STATE: np.concatenate([q, qd, gripper[:, None]], axis=1).astype(np.float32),
        schema.WRENCH: wrench_1k[cyc].astype(np.float32),
        schema.WINDOW: window.astype(np.float32),
        schema.ACTION: action.astype(np.float32),
        schema.WRENCH_D: wd[cyc].astype(np.float32),
        schema.CONTACT: in_contact.astype(np.float32)[:, None],
        schema.FORCE_CRITICAL: critical.astype(np.float32)[:, None],
        schema.CYCLE: (t * CYCLES_PER_FRAME).astype(np.int64)[:, None],
        **images,
    }


def _render(task, colour, xy, progress, in_contact, hw):
    """uint8 frames [T, h, w, 3] per camera: the task's object in the head camera at (x, y); wrist cameras a bar
    of length 1 - progress (distance to the object), turning white in contact."""
    h, w = hw
    n = len(progress)
    head = np.full((n, h, w, 3), 90, np.uint8)
    s = max(2, h // 6)
    cy, cx = int((0.5 + 0.35 * xy[1]) * (h - s)), int((0.5 + 0.35 * xy[0]) * (w - s))
    head[:, cy:cy + s, cx:cx + s] = colour
    out = {schema.IMAGE_KEYS[0]: head}
    for i, key in enumerate(schema.IMAGE_KEYS[1:]):
        img = np.full((n, h, w, 3), 40 + 30 * i, np.uint8)
        length = ((1.0 - progress) * (w - 2)).astype(int) + 2
        for j in range(n):
            img[j, h // 2 - 2:h // 2 + 2, :length[j]] = 255 if in_contact[j] else (200, 120, 60)
        out[key] = img
    return out


def write_dataset(root: str, episodes_per_task: int = 4, frames: int = 90, image_hw=(48, 64), seed: int = 0,
                  tasks=tuple(TASKS), failed_every: int = 0, frames_jitter: int = 0) -> str:
    """Write the dataset under root (replaced if present) and meta/tao_episodes.jsonl; returns root.
    failed_every > 0 flags every failed_every-th episode as failed (the training filter must drop them)."""
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from tqdm import tqdm

    shutil.rmtree(root, ignore_errors=True)
    ds = LeRobotDataset.create("local/tao_synthetic", fps=schema.FPS, features=schema.lerobot_features(image_hw),
                               root=root, use_videos=True, robot_type="agibot_g1")
    records, r = [], np.random.default_rng(seed)
    order = [(task, i) for i in range(episodes_per_task) for task in tasks]
    with warnings.catch_warnings():
        # datasets converts the schema's (1,)-shaped features to scalars with a numpy deprecation warning per frame
        warnings.filterwarnings("ignore", category=DeprecationWarning, module="datasets")
        _write_episodes(ds, order, records, r, seed, frames, frames_jitter, image_hw, failed_every, tqdm)
    ds.finalize()
    with open(os.path.join(root, schema.EPISODES_FILE), "w") as f:
        f.writelines(json.dumps(rec) + "\n" for rec in records)
    return root


def _write_episodes(ds, order, records, r, seed, frames, frames_jitter, image_hw, failed_every, tqdm):
    for ep_index, (task, i) in enumerate(tqdm(order, desc="synthetic episodes", leave=False)):
        ep_seed = int(seed * 100_000 + ep_index)
        n = frames + (int(r.integers(-frames_jitter, frames_jitter + 1)) if frames_jitter else 0)
        e = episode(task, ep_seed, n, image_hw)
        keys = list(schema.VECTOR_FEATURES) + list(schema.IMAGE_KEYS)
        for j in range(n):
            ds.add_frame({**{key: e[key][j] for key in keys}, "task": e["instruction"]})
        ds.save_episode(parallel_encoding=False)
        failed = failed_every > 0 and ep_index % failed_every == failed_every - 1
        records.append({"episode_index": ep_index, "task": task, "variant": "id", "seed": ep_seed,
                        "expert": "synthetic", "success": not failed, "failed": failed,
                        "outcome": {"can_full": e["full"]} if task == "blind_box" else {}})


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m host_policy.data.synthetic", description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--episodes-per-task", type=int, default=4)
    ap.add_argument("--frames", type=int, default=90, help="frames per episode (30 Hz)")
    ap.add_argument("--frames-jitter", type=int, default=0, help="episode lengths vary by up to this many frames")
    ap.add_argument("--image", default="48x64", help="camera resolution HxW [px]")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--failed-every", type=int, default=0, help="flag every N-th episode as failed")
    a = ap.parse_args(argv)
    h, w = (int(v) for v in a.image.split("x"))
    write_dataset(a.out, a.episodes_per_task, a.frames, (h, w), a.seed, failed_every=a.failed_every,
                  frames_jitter=a.frames_jitter)
    print(f"{a.out}: {a.episodes_per_task * len(TASKS)} episodes of ~{a.frames} frames, cameras {h}x{w}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
