"""Training configuration: one TOML file per variant (configs/*.toml), every field below with its unit.

A file may name `extends = "other.toml"` (relative to itself); tables merge key by key, the extending file wins.
A preset (configs/presets/*.toml: tiny for tests and smoke runs, gpu for bigger runs) is merged over every variant
of a suite, and `--set section.key=value` (a TOML value) over that. Unknown sections or keys are errors that name
the key, as are values out of range.
"""
from __future__ import annotations

import dataclasses
import os
import tomllib

from host_policy.data.schema import WINDOW_LEN
from host_policy.model.config import CONFIG_FIELDS, Fusion, PolicyConfig

CONFIG_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "configs")
STAGES = ("base", "adapt")
CONTROLS = ("position", "force")


@dataclasses.dataclass(frozen=True)
class DataConfig:
    val_fraction: float = 0.1  # share of each task's episodes held out for validation
    split_seed: int = 0  # hash seed of the episode split
    hist_stride: int = 2  # 1 kHz samples averaged per history sample (H * stride ms of wrench history)
    variants: tuple[str, ...] = ("id",)  # episode variants trained on (tao_episodes.jsonl "variant")


@dataclasses.dataclass(frozen=True)
class OptimConfig:
    steps: int = 3000  # optimiser steps
    steps_scale: float = 1.0  # multiplies steps (presets scale every variant alike: gpu.toml)
    batch_size: int = 64  # samples per step and process (global batch = batch_size x world size)
    lr: float = 3e-4  # AdamW peak learning rate
    weight_decay: float = 1e-4
    betas: tuple[float, float] = (0.9, 0.95)
    warmup_steps: int = 100  # linear warm-up, then cosine decay to lr * min_lr_ratio at `steps`
    min_lr_ratio: float = 0.1
    grad_clip: float = 1.0  # max global gradient norm

    @property
    def total_steps(self) -> int:
        return max(1, round(self.steps * self.steps_scale))


@dataclasses.dataclass(frozen=True)
class LossConfig:
    lambda_force: float = 1.0  # lambda_force of eq. 8 (0: the force head is not trained)
    lambda_contact: float = 0.1  # lambda_contact of eq. 8 (0: the contact head is not trained)


@dataclasses.dataclass(frozen=True)
class DropoutConfig:
    """Force-attentive modality dropout (paper Sec. IV-C), applied only to frames with force_critical = 1."""

    apply_prob: float = 0.0  # probability that a force-critical frame is masked at all
    visual_rate: float = 0.0  # share of its image tokens zeroed (each independently)
    state_rate: float = 0.0  # share of its state dimensions zeroed (each independently; 0 = the training mean)


@dataclasses.dataclass(frozen=True)
class RunConfig:
    seed: int = 0  # initialisation, data order, noise, dropout
    threads: int = 1  # torch CPU threads per process (1 on a loaded 2-core machine: see README)
    log_every: int = 10  # steps between progress-bar updates of the running means
    eval_every: int = 500  # steps between validations (also at every epoch end and the last step)
    eval_frames: int = 1024  # validation frames per validation (a fixed, evenly spaced subset)
    eval_batch: int = 128
    ckpt_every: int = 500  # steps between checkpoints (and the last step)
    amp: str = "none"  # "bf16": autocast on CUDA (ignored on CPU)


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    name: str
    stage: str  # "base": stage 1 (backbone trained, no force input); "adapt": stage 2 (backbone frozen)
    control: str  # how the HIL executes this variant: "force" (contact-gated admittance) or "position" (gate open)
    model: PolicyConfig
    init_from: str | None = None  # adapt: the base run's name (under the output root) or a checkpoint path
    description: str = ""
    data: DataConfig = DataConfig()
    optim: OptimConfig = OptimConfig()
    loss: LossConfig = LossConfig()
    dropout: DropoutConfig = DropoutConfig()
    run: RunConfig = RunConfig()

    def __post_init__(self):
        if self.stage not in STAGES:
            raise ValueError(f"stage must be one of {STAGES}, got {self.stage!r}")
        if self.control not in CONTROLS:
            raise ValueError(f"control must be one of {CONTROLS}, got {self.control!r}")
        if self.stage == "adapt" and not self.init_from:
            raise ValueError("an adapt stage needs init_from (the base run)")
        if self.stage == "base" and self.model.variant != Fusion.NOFORCE:
            raise ValueError("the base stage trains the no-force network (model.variant = NOFORCE)")
        checks = [  # (name, value, lowest, highest)
            ("data.val_fraction", self.data.val_fraction, 0.0, 0.9),
            ("data.hist_stride", self.data.hist_stride, 1, 64),
            ("optim.steps", self.optim.steps, 1, 10**8),
            ("optim.steps_scale", self.optim.steps_scale, 1e-6, 1e4),
            ("optim.batch_size", self.optim.batch_size, 1, 65536),
            ("optim.lr", self.optim.lr, 1e-9, 1.0),
            ("optim.warmup_steps", self.optim.warmup_steps, 0, 10**8),
            ("optim.min_lr_ratio", self.optim.min_lr_ratio, 0.0, 1.0),
            ("optim.grad_clip", self.optim.grad_clip, 0.0, 1e6),
            ("loss.lambda_force", self.loss.lambda_force, 0.0, 1e4),
            ("loss.lambda_contact", self.loss.lambda_contact, 0.0, 1e4),
            ("dropout.apply_prob", self.dropout.apply_prob, 0.0, 1.0),
            ("dropout.visual_rate", self.dropout.visual_rate, 0.0, 1.0),
            ("dropout.state_rate", self.dropout.state_rate, 0.0, 1.0),
            ("run.threads", self.run.threads, 1, 1024),
            ("run.eval_every", self.run.eval_every, 1, 10**8),
            ("run.eval_frames", self.run.eval_frames, 1, 10**8),
            ("run.eval_batch", self.run.eval_batch, 1, 65536),
            ("run.ckpt_every", self.run.ckpt_every, 1, 10**8),
            ("run.log_every", self.run.log_every, 1, 10**8),
        ]
        for name, v, lo, hi in checks:
            if not lo <= v <= hi:
                raise ValueError(f"{name} = {v!r} is outside [{lo}, {hi}]")
        if self.run.amp not in ("none", "bf16"):
            raise ValueError(f"run.amp must be 'none' or 'bf16', got {self.run.amp!r}")
        if self.model.hist_h * self.data.hist_stride > WINDOW_LEN:
            raise ValueError(f"model.hist_h {self.model.hist_h} x data.hist_stride {self.data.hist_stride} exceeds "
                             f"the dataset's {WINDOW_LEN}-sample wrench window")
        if self.model.act_dim < 2:
            raise ValueError("model.act_dim must hold the joint targets and the gripper")

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["model"] = {f: int(getattr(self.model, f)) for f in CONFIG_FIELDS}
        d["model"]["variant"] = self.model.variant.name
        return d


_SECTIONS = {"data": DataConfig, "optim": OptimConfig, "loss": LossConfig, "dropout": DropoutConfig,
             "run": RunConfig}
_TOP = {"name", "stage", "control", "init_from", "description", "model", "extends", *_SECTIONS}


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _read(path: str, seen=()) -> dict:
    path = os.path.abspath(path)
    if path in seen:
        raise ValueError(f"{path}: `extends` loops back to itself")
    try:
        with open(path, "rb") as f:
            d = tomllib.load(f)
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{path}: {e}") from e
    parent = d.pop("extends", None)
    if parent:
        d = _merge(_read(os.path.join(os.path.dirname(path), parent), seen + (path,)), d)
    return d


def parse_override(text: str) -> dict:
    """'section.key=value' (value in TOML syntax; a bare word is a string) -> nested dict."""
    if "=" not in text:
        raise ValueError(f"--set {text!r}: expected section.key=value")
    key, value = text.split("=", 1)
    try:
        v = tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        v = value
    d: dict = {}
    cur = d
    parts = key.strip().split(".")
    for p in parts[:-1]:
        cur = cur.setdefault(p, {})
    cur[parts[-1]] = v
    return d


def resolve(name_or_path: str, directory: str = CONFIG_DIR) -> str:
    """A config name ("tao_force") or path -> the file."""
    if os.path.exists(name_or_path):
        return name_or_path
    path = os.path.join(directory, name_or_path if name_or_path.endswith(".toml") else f"{name_or_path}.toml")
    if not os.path.exists(path):
        raise FileNotFoundError(f"no training config {name_or_path!r} (looked for {path})")
    return path


def load(path: str, preset: str | None = None, overrides=()) -> TrainConfig:
    d = _read(resolve(path))
    if preset:
        d = _merge(d, _read(resolve(preset, os.path.join(CONFIG_DIR, "presets"))))
    for o in overrides:
        d = _merge(d, parse_override(o) if isinstance(o, str) else o)
    return from_dict(d, source=path)


def from_dict(d: dict, source: str = "config") -> TrainConfig:
    unknown = set(d) - _TOP
    if unknown:
        raise ValueError(f"{source}: unknown keys {sorted(unknown)}")
    kw = {k: d[k] for k in ("name", "stage", "control", "init_from", "description") if k in d}
    for k in ("name", "stage", "control"):
        if k not in kw:
            raise ValueError(f"{source}: `{k}` missing")
    model = dict(d.get("model", {}))
    bad = set(model) - set(CONFIG_FIELDS)
    if bad:
        raise ValueError(f"{source}: unknown [model] keys {sorted(bad)}")
    if "variant" in model:
        v = model["variant"]
        try:
            model["variant"] = Fusion[v] if isinstance(v, str) else Fusion(v)
        except (KeyError, ValueError) as e:
            raise ValueError(f"{source}: model.variant {v!r} is not one of {[f.name for f in Fusion]}") from e
    kw["model"] = PolicyConfig(**model)
    for sec, cls in _SECTIONS.items():
        vals = dict(d.get(sec, {}))
        names = {f.name for f in dataclasses.fields(cls)}
        bad = set(vals) - names
        if bad:
            raise ValueError(f"{source}: unknown [{sec}] keys {sorted(bad)}")
        for f in dataclasses.fields(cls):
            if f.name in vals and isinstance(vals[f.name], list):
                vals[f.name] = tuple(vals[f.name])
        kw[sec] = cls(**vals)
    return TrainConfig(**kw)
