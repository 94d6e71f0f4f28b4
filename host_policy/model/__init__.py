"""The TAO-Force network in torch (config, backbone, force encoders, fusion, DiT, policy), its weight file
(weights, export), the cffi binding of the C engine (c_backend), random-weight fixtures, and the trained-policy
bundle (bundle: weight file + normalisation stats + manifest, for the policy node).

The names below load lazily, so `host_policy.model.bundle` with the C backend (and `config`, `c_backend`) never
imports torch."""
import importlib

_LAZY = {"Fusion": "config", "PolicyConfig": "config", "tiny_config": "config", "TaoForcePolicy": "policy",
         "Runner": "policy", "batch_obs": "policy"}
__all__ = list(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
