"""The one observation builder (wave-2 contract §6): a frame -> the policy's input arrays. Training (dataset rows,
`build_batch`) and the policy node (live LCM messages, `build`) call this same code, so what the network sees at
run time is computed exactly as in training. numpy and Pillow only: the node's C-engine path loads no torch.

Inputs of one frame (units of the §5 schema and of tao.state_t / tao.image_t / the 1 kHz telemetry):
  state         [15]        q [rad] (7), qd [rad/s] (7), gripper opening [m] (1)   (`state_vector` stacks them)
  wrench        [6]         compensated F_ext at the frame's cycle, controller frame [N, Nm]
  wrench_window [N >= H*s, 6] the 1 kHz compensated wrench up to that cycle, oldest first (the dataset keeps 64)
  images        {camera: uint8 [h, w, 3] rgb8} for the cameras of the spec (any resolution)
  instruction   str
Model inputs (`host_policy.model` conventions; what `Runner.predict` / the C engine take):
  images [cams, 3, img_h, img_w] float32 in [0, 1], text [text_len] int64, wrench [6], wrench_hist [H, 6],
  state [15], the last three normalised with the Stats shipped with the weights (normalize.py).

Preprocessing, fixed here:
- image: Pillow's bilinear resize to img_w x img_h (its filter support widens when downscaling, i.e. antialiased;
  integer arithmetic on uint8, so deterministic), kept as uint8 (training caches these bytes), then / 255.
- wrench history: the last H * hist_stride samples of the 1 kHz stream, each block of hist_stride consecutive
  samples averaged (a box filter before decimation: no aliasing of the 1 kHz noise), H samples oldest first,
  spanning H * hist_stride ms.
- instruction: its UTF-8 bytes, truncated / zero-padded to text_len (the vocabulary is the 256 byte values).
"""
from __future__ import annotations

import dataclasses

import numpy as np
from PIL import Image

from .normalize import Stats
from .schema import CAMERAS


@dataclasses.dataclass(frozen=True)
class ObservationSpec:
    """What the builder produces; every field but hist_stride is the policy's (PolicyConfig) own size."""

    img_h: int = 64  # [px]
    img_w: int = 64  # [px]
    text_len: int = 32  # [bytes]
    vocab: int = 256
    hist_h: int = 32  # H: history samples fed to g^hist
    hist_stride: int = 2  # 1 kHz samples averaged into one history sample (H * stride ms of history)
    state_dim: int = 15
    act_dim: int = 8  # joint targets (act_dim - 1) + gripper target (1)
    cameras: tuple[str, ...] = CAMERAS

    def __post_init__(self):
        object.__setattr__(self, "cameras", tuple(self.cameras))
        for f in ("img_h", "img_w", "text_len", "vocab", "hist_h", "hist_stride", "state_dim", "act_dim"):
            v = getattr(self, f)
            if not isinstance(v, int) or v < 1:
                raise ValueError(f"ObservationSpec.{f} must be a positive int, got {v!r}")
        if not self.cameras:
            raise ValueError("ObservationSpec.cameras is empty")

    @property
    def window_samples(self) -> int:
        """1 kHz samples the history needs."""
        return self.hist_h * self.hist_stride

    @classmethod
    def for_policy(cls, cfg, hist_stride: int, cameras=CAMERAS) -> "ObservationSpec":
        """The spec matching a PolicyConfig (sizes) and the training config's history stride."""
        if cfg.n_cams != len(cameras) or cfg.img_c != 3:
            raise ValueError(f"policy has {cfg.n_cams} cameras x {cfg.img_c} channels, spec {len(cameras)} x 3")
        return cls(img_h=cfg.img_h, img_w=cfg.img_w, text_len=cfg.text_len, vocab=cfg.vocab, hist_h=cfg.hist_h,
                   hist_stride=hist_stride, state_dim=cfg.state_dim, act_dim=cfg.act_dim, cameras=tuple(cameras))

    def check_policy(self, cfg) -> None:
        """Raise ValueError when a weight file's configuration does not take what this spec builds."""
        want = dict(img_h=cfg.img_h, img_w=cfg.img_w, text_len=cfg.text_len, vocab=cfg.vocab, hist_h=cfg.hist_h,
                    state_dim=cfg.state_dim, act_dim=cfg.act_dim)
        bad = {k: (getattr(self, k), v) for k, v in want.items() if getattr(self, k) != v}
        if cfg.n_cams != len(self.cameras):
            bad["n_cams"] = (len(self.cameras), cfg.n_cams)
        if bad:
            raise ValueError(f"observation spec and policy disagree (spec, policy): {bad}")

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["cameras"] = list(self.cameras)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "ObservationSpec":
        return cls(**d)


def resize_image(rgb: np.ndarray, h: int, w: int) -> np.ndarray:
    """uint8 [H, W, 3] -> uint8 [h, w, 3] (Pillow bilinear, antialiased when shrinking); identity at equal size."""
    if rgb.shape[:2] == (h, w):
        return np.ascontiguousarray(rgb)
    return np.asarray(Image.fromarray(np.ascontiguousarray(rgb)).resize((w, h), Image.Resampling.BILINEAR))


def tokenize(instruction: str, text_len: int, vocab: int = 256) -> np.ndarray:
    """UTF-8 bytes of the instruction, truncated / zero-padded -> int64 [text_len]."""
    raw = np.frombuffer(instruction.encode("utf-8"), dtype=np.uint8)[:text_len].astype(np.int64)
    if raw.size and raw.max() >= vocab:
        raise ValueError(f"instruction has bytes >= vocab {vocab}")
    return np.pad(raw, (0, text_len - raw.size))


def state_vector(q, qd, gripper: float) -> np.ndarray:
    """The 15-vector of §5 from tao.state_t's q [rad] (7), qd [rad/s] (7) and gripper opening [m]."""
    return np.concatenate([np.asarray(q, np.float64).reshape(-1), np.asarray(qd, np.float64).reshape(-1),
                           [float(gripper)]]).astype(np.float32)


class ObservationBuilder:
    def __init__(self, spec: ObservationSpec, stats: Stats):
        if stats.state_mean.shape != (spec.state_dim,) or stats.action_mean.shape != (spec.act_dim,):
            raise ValueError(f"stats are for state {stats.state_mean.shape} / action {stats.action_mean.shape}, "
                             f"the spec has state_dim {spec.state_dim}, act_dim {spec.act_dim}")
        self.spec, self.stats = spec, stats

    # -- per modality (leading batch axes allowed everywhere) ----------------------------------------------
    def image(self, rgb: np.ndarray) -> np.ndarray:
        """One camera frame uint8 [H, W, 3] -> the uint8 [img_h, img_w, 3] the network sees (and training caches)."""
        return resize_image(rgb, self.spec.img_h, self.spec.img_w)

    @staticmethod
    def images_to_model(images_u8: np.ndarray) -> np.ndarray:
        """uint8 [..., cams, h, w, 3] -> float32 [..., cams, 3, h, w] in [0, 1]."""
        return np.moveaxis(images_u8, -1, -3).astype(np.float32) / np.float32(255.0)

    def state(self, s: np.ndarray) -> np.ndarray:
        return ((np.asarray(s, np.float32) - self.stats.state_mean) / self.stats.state_std).astype(np.float32)

    def wrench(self, w: np.ndarray) -> np.ndarray:
        return (np.asarray(w, np.float32) / self.stats.wrench_scale).astype(np.float32)

    def history(self, window: np.ndarray) -> np.ndarray:
        """[..., N, 6] 1 kHz samples (oldest first, N >= H * stride) -> normalised [..., H, 6]."""
        sp = self.spec
        n = sp.window_samples
        window = np.asarray(window, np.float32)
        if window.shape[-2] < n:
            raise ValueError(f"wrench window has {window.shape[-2]} samples, the history needs {n}")
        tail = window[..., window.shape[-2] - n:, :]
        blocks = tail.reshape(*tail.shape[:-2], sp.hist_h, sp.hist_stride, tail.shape[-1]).mean(axis=-2)
        return self.wrench(blocks)

    def actions(self, a: np.ndarray) -> np.ndarray:
        """Physical action rows [..., act_dim] -> normalised (training targets)."""
        return ((np.asarray(a, np.float32) - self.stats.action_mean) / self.stats.action_std).astype(np.float32)

    # -- whole frames --------------------------------------------------------------------------------------
    def build_batch(self, state, wrench, wrench_window, images_u8, text) -> dict:
        """Frames whose images are already at model size (the training cache, or `image` applied):
        state [B, 15], wrench [B, 6], wrench_window [B, N, 6], images_u8 [B, cams, img_h, img_w, 3] uint8,
        text [B, text_len] int64 -> the model's input arrays with a leading batch axis."""
        return {"images": self.images_to_model(images_u8), "text": np.asarray(text, np.int64),
                "wrench": self.wrench(wrench), "wrench_hist": self.history(wrench_window), "state": self.state(state)}

    def build(self, state, wrench, wrench_window, images: dict, instruction: str) -> dict:
        """One live frame (the policy node's entry point) -> the inputs of Runner.predict / the C engine (no
        batch axis). Raises ValueError (with the reason) on a missing camera, a wrong shape or dtype, a window
        shorter than the history, or a non-finite value: the caller publishes nothing for such a frame."""
        sp = self.spec
        state, wrench, win = (np.asarray(a, np.float32) for a in (state, wrench, wrench_window))
        for name, a, shape in (("state", state, (sp.state_dim,)), ("wrench", wrench, (6,))):
            if a.shape != shape:
                raise ValueError(f"{name} has shape {a.shape}, expected {shape}")
        if win.ndim != 2 or win.shape[1] != 6:
            raise ValueError(f"wrench window has shape {win.shape}, expected (N, 6)")
        for name, a in (("state", state), ("wrench", wrench), ("wrench window", win[-sp.window_samples:])):
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name} has non-finite values")
        frames = []
        for cam in sp.cameras:
            img = images.get(cam)
            if img is None:
                raise ValueError(f"no image from camera {cam!r}")
            img = np.asarray(img)
            if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 3:
                raise ValueError(f"camera {cam!r}: {img.dtype} {img.shape}, expected uint8 (H, W, 3) rgb8")
            frames.append(self.image(img))
        out = self.build_batch(state[None], wrench[None], win[None], np.stack(frames)[None],
                               tokenize(instruction, sp.text_len, sp.vocab)[None])
        return {k: v[0] for k, v in out.items()}

    # -- outputs -------------------------------------------------------------------------------------------
    def decode_chunk(self, actions: np.ndarray, forces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Normalised network outputs actions [..., K, act_dim], forces [..., K, 6] -> physical
        (q_target [..., K, act_dim - 1] [rad], gripper [..., K] [m], wrench_d [..., K, 6] [N, Nm])."""
        a = np.asarray(actions, np.float32) * self.stats.action_std + self.stats.action_mean
        f = np.asarray(forces, np.float32) * self.stats.wrench_scale
        return a[..., :-1], a[..., -1], f
