"""Normalisation statistics of the policy's inputs and outputs, computed from the training split only and shipped
with the weights (`<name>.stats.json` beside `<name>.taow`), so training and the policy node scale alike.

- state s_t (q [rad], qd [rad/s], gripper [m]) and action (joint targets [rad], gripper target [m]):
  x_n = (x - mean) / std per dimension, std floored at STD_FLOOR (a dimension that never moves stays finite).
- wrench (the current F_ext, the history window and the force chunk F* alike): scale only, x_n = x / scale per
  axis, scale = RMS over the training frames in contact (c_t = 1; all frames when there are none), floored at
  WRENCH_FLOOR. No shift, on purpose: a zero wrench stays exactly zero, so the contact-causal target c_t F*
  (eq. 4) is zero in normalised units too, and "no load" reads as 0 to the encoders.
"""
from __future__ import annotations

import dataclasses
import json

import numpy as np

STD_FLOOR = 1e-3  # [rad], [rad/s], [m]: below any motion a demonstration has
WRENCH_FLOOR = np.array([0.1, 0.1, 0.1, 0.01, 0.01, 0.01])  # [N] x3, [Nm] x3: below the F/T sensor's noise
STATS_VERSION = 1


@dataclasses.dataclass
class Stats:
    state_mean: np.ndarray  # [state_dim]
    state_std: np.ndarray
    action_mean: np.ndarray  # [act_dim]
    action_std: np.ndarray
    wrench_scale: np.ndarray  # [6] force [N], torque [Nm]
    n_frames: int = 0  # training frames the statistics come from
    n_episodes: int = 0

    def __post_init__(self):
        for f in ("state_mean", "state_std", "action_mean", "action_std", "wrench_scale"):
            a = np.asarray(getattr(self, f), dtype=np.float32)
            if a.ndim != 1 or not np.all(np.isfinite(a)):
                raise ValueError(f"Stats.{f} must be a finite vector, got {a!r}")
            setattr(self, f, a)
        for f in ("state_std", "action_std", "wrench_scale"):
            if np.any(getattr(self, f) <= 0):
                raise ValueError(f"Stats.{f} must be positive, got {getattr(self, f)}")
        if self.state_mean.shape != self.state_std.shape or self.action_mean.shape != self.action_std.shape:
            raise ValueError("Stats: mean and std shapes differ")
        if self.wrench_scale.shape != (6,):
            raise ValueError(f"Stats.wrench_scale must have 6 entries, got {self.wrench_scale.shape}")

    @classmethod
    def compute(cls, state: np.ndarray, action: np.ndarray, wrench: np.ndarray, contact: np.ndarray,
                n_episodes: int = 0) -> "Stats":
        """state [N, S], action [N, A], wrench [N, 6] (observation.wrench), contact [N] of the training frames."""
        state, action, wrench = (np.asarray(a, dtype=np.float64) for a in (state, action, wrench))
        in_contact = np.asarray(contact).reshape(-1) > 0.5
        w = wrench[in_contact] if in_contact.any() else wrench
        return cls(state_mean=state.mean(0), state_std=np.maximum(state.std(0), STD_FLOOR),
                   action_mean=action.mean(0), action_std=np.maximum(action.std(0), STD_FLOOR),
                   wrench_scale=np.maximum(np.sqrt((w ** 2).mean(0)), WRENCH_FLOOR),
                   n_frames=int(len(state)), n_episodes=int(n_episodes))

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        return {"version": STATS_VERSION, **{k: v.tolist() if isinstance(v, np.ndarray) else v for k, v in d.items()}}

    @classmethod
    def from_dict(cls, d: dict) -> "Stats":
        if d.get("version") != STATS_VERSION:
            raise ValueError(f"normalisation stats version {d.get('version')!r}, this reader knows {STATS_VERSION}")
        names = {f.name for f in dataclasses.fields(cls)}
        missing = names - set(d)
        if missing:
            raise ValueError(f"normalisation stats lack {sorted(missing)}")
        return cls(**{k: d[k] for k in names})

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1)
