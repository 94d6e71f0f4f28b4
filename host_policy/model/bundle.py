"""A trained policy as shipped: the weight file and the two files beside it, and the one way to load them.

    <name>.taow            the network (weights.py format; the C engine's input)
    <name>.stats.json      what the observation builder needs: its spec (image size, history stride, cameras...)
                           and the normalisation statistics of the training split; the sha256 of the .taow it
                           belongs to; the variant's name and how the HIL executes it ("control")
    <name>.manifest.json   provenance: dataset hash, commit, command, seed, configuration, final validation
                           metrics, the C-vs-torch parity measured at export

Use (the policy node):
    pol = TrainedPolicy.load("weights/tao_force.taow", backend="c")     # or "torch"
    obs = pol.builder.build(state, wrench, wrench_window, images, instruction)   # host_policy.data.observation
    chunk = pol.predict(obs, seed)      # Chunk: q_target [K, 7] rad, gripper [K] m, wrench_d [K, 6] N/Nm, p_contact
With backend "c" nothing here imports torch.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os

import numpy as np

from host_policy.data.normalize import Stats
from host_policy.data.observation import ObservationBuilder, ObservationSpec

from .weights import from_bytes

BUNDLE_VERSION = 1


@dataclasses.dataclass
class Chunk:
    """One chunk in physical units (paper eq. 3), for the chunk interface (runtime.Prediction)."""

    q_target: np.ndarray  # [K, 7] joint targets [rad], 30 Hz frames
    gripper: np.ndarray  # [K] finger opening targets [m]
    wrench_d: np.ndarray  # [K, 6] desired wrench F^d, controller frame [N, Nm]
    p_contact: float  # predicted contact probability p^c_t


def side_paths(weights_path: str) -> tuple[str, str]:
    stem = weights_path[:-5] if weights_path.endswith(".taow") else weights_path
    return f"{stem}.stats.json", f"{stem}.manifest.json"


def stats_document(weights: bytes, spec: ObservationSpec, stats: Stats, name: str, control: str) -> dict:
    return {"version": BUNDLE_VERSION, "name": name, "control": control,
            "weights_sha256": hashlib.sha256(weights).hexdigest(),
            "observation": spec.to_dict(), "normalisation": stats.to_dict()}


class TrainedPolicy:
    def __init__(self, weights: bytes, side: dict, manifest: dict | None = None, backend: str = "c"):
        if backend not in ("c", "torch"):
            raise ValueError(f"backend must be 'c' or 'torch', got {backend!r}")
        if side.get("version") != BUNDLE_VERSION:
            raise ValueError(f"stats file version {side.get('version')!r}, this reader knows {BUNDLE_VERSION}")
        if side.get("weights_sha256") != hashlib.sha256(weights).hexdigest():
            raise ValueError("the stats file belongs to another weight file (sha256 differs)")
        self.cfg, _ = from_bytes(weights)
        self.name, self.control = str(side["name"]), str(side["control"])
        self.spec = ObservationSpec.from_dict(side["observation"])
        self.spec.check_policy(self.cfg)
        self.stats = Stats.from_dict(side["normalisation"])
        self.builder = ObservationBuilder(self.spec, self.stats)
        self.manifest = manifest or {}
        self.backend = backend
        if backend == "c":
            from .c_backend import Engine
            self._engine = Engine(weights, expect=self.cfg)
            self._run = self._engine.run
        else:
            from .policy import Runner, TaoForcePolicy
            from .weights import load_into
            pol = TaoForcePolicy(self.cfg)
            load_into(pol, weights)
            self.policy = pol.eval()
            self._run = Runner(self.policy, "torch").predict

    @classmethod
    def load(cls, weights_path: str, backend: str = "c") -> "TrainedPolicy":
        """Load <name>.taow with its <name>.stats.json (required) and <name>.manifest.json (optional)."""
        stats_path, manifest_path = side_paths(weights_path)
        with open(weights_path, "rb") as f:
            weights = f.read()
        if not os.path.exists(stats_path):
            raise FileNotFoundError(f"{stats_path} missing: a weight file is used with the stats it was trained with")
        with open(stats_path) as f:
            side = json.load(f)
        manifest = None
        if os.path.exists(manifest_path):
            with open(manifest_path) as f:
                manifest = json.load(f)
        return cls(weights, side, manifest, backend)

    def predict_normalised(self, obs: dict, seed: int) -> dict:
        """The network's own outputs (normalised actions / forces, p_contact) for builder output `obs`."""
        return self._run(obs, seed)

    def predict(self, obs: dict, seed: int) -> Chunk:
        out = self._run(obs, seed)
        q, grip, wd = self.builder.decode_chunk(out["actions"], out["forces"])
        return Chunk(q_target=q.astype(np.float64), gripper=grip.astype(np.float64), wrench_d=wd.astype(np.float64),
                     p_contact=float(out["p_contact"]))
