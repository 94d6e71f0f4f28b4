"""The demonstration dataset's schema (wave-2 contract §5): LeRobot v3 features written by the recorder and read by
training, the policy node's tests and evaluation. One frame per 30 Hz robot state (fps 30).

| key                                  | shape   | unit / meaning                                                   |
| observation.images.<camera>          | (H,W,3) | rgb8 video frame of that cycle (head, wrist_right, wrist_left)   |
| observation.state                    | (15,)   | q [rad] (7), qd [rad/s] (7), gripper opening [m] (1)             |
| observation.wrench                   | (6,)    | compensated F_ext, controller frame, at that cycle [N, Nm]       |
| observation.wrench_window            | (64,6)  | last 64 samples of the 1 kHz compensated wrench, oldest first    |
| action                               | (8,)    | 30 Hz joint targets [rad] (7) + gripper opening target [m] (1)   |
| action.wrench_desired                | (6,)    | desired wrench F_d the source commanded [N, Nm]                  |
| contact                              | (1,)    | c_t, task-relevant contact label (0/1, emulator truth)           |
| force_critical                       | (1,)    | 1 inside force-critical segments (contact onsets, load changes)  |
| observation.cycle                    | (1,)    | firmware cycle of the frame (int64)                              |
The instruction is LeRobot's per-frame `task` string. Per-episode metadata lives in meta/tao_episodes.jsonl.
"""
from __future__ import annotations

FPS = 30
CAMERAS = ("head", "wrist_right", "wrist_left")  # the model's camera order (image tokens are camera-major)
IMAGE_KEYS = tuple(f"observation.images.{c}" for c in CAMERAS)
STATE, WRENCH, WINDOW = "observation.state", "observation.wrench", "observation.wrench_window"
ACTION, WRENCH_D, CONTACT, FORCE_CRITICAL, CYCLE = "action", "action.wrench_desired", "contact", "force_critical", \
    "observation.cycle"
STATE_DIM = 15  # q (7), qd (7), gripper opening (1)
ACT_DIM = 8  # joint targets (7), gripper opening target (1)
WRENCH_DIM = 6
WINDOW_LEN = 64  # samples of the 1 kHz stream per frame
EPISODES_FILE = "meta/tao_episodes.jsonl"

# Non-image features: key -> (dtype, shape).
VECTOR_FEATURES = {
    STATE: ("float32", (STATE_DIM,)),
    WRENCH: ("float32", (WRENCH_DIM,)),
    WINDOW: ("float32", (WINDOW_LEN, WRENCH_DIM)),
    ACTION: ("float32", (ACT_DIM,)),
    WRENCH_D: ("float32", (WRENCH_DIM,)),
    CONTACT: ("float32", (1,)),
    FORCE_CRITICAL: ("float32", (1,)),
    CYCLE: ("int64", (1,)),
}


def lerobot_features(image_hw: tuple[int, int]) -> dict:
    """The `features` argument of LeRobotDataset.create for cameras of image_hw = (height, width) pixels."""
    h, w = image_hw
    feats = {k: {"dtype": "video", "shape": (h, w, 3), "names": ["height", "width", "channels"]} for k in IMAGE_KEYS}
    for k, (dtype, shape) in VECTOR_FEATURES.items():
        feats[k] = {"dtype": dtype, "shape": shape, "names": None}
    return feats


def check_features(features: dict) -> None:
    """Raise ValueError naming every key of §5 that a dataset's info.json lacks or holds with another dtype/shape."""
    problems = []
    for k in IMAGE_KEYS:
        f = features.get(k)
        if f is None:
            problems.append(f"{k}: missing")
        elif f["dtype"] not in ("video", "image") or len(f["shape"]) != 3 or f["shape"][-1] != 3:
            problems.append(f"{k}: {f['dtype']} {tuple(f['shape'])}, expected an (H, W, 3) video")
    for k, (dtype, shape) in VECTOR_FEATURES.items():
        f = features.get(k)
        if f is None:
            problems.append(f"{k}: missing")
        elif f["dtype"] != dtype or tuple(f["shape"]) != shape:
            problems.append(f"{k}: {f['dtype']} {tuple(f['shape'])}, expected {dtype} {shape}")
    if problems:
        raise ValueError("dataset does not follow the §5 schema: " + "; ".join(problems))
