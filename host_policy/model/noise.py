"""The seedable noise of flow-matching sampling, defined bit for bit so that torch and C draw the same chunk.

Counter-based (no hidden state, any element computable alone): pair j of a chunk's standard normals comes from
    r      = mix64(seed + (j + 1) * 0x9E3779B97F4A7C15)          (SplitMix64's increment and finaliser)
    u1     = ((r >> 40) + 0.5) / 2^24       in (0, 1), exact in float32
    u2     =  ((r >> 16) & 0xFFFFFF) / 2^24 in [0, 1)
    n[2j]  = sqrt(-2 ln u1) cos(2 pi u2),  n[2j+1] = sqrt(-2 ln u1) sin(2 pi u2)   (Box-Muller, in float64,
             rounded once to float32)
mix64(z): z ^= z >> 30; z *= 0xBF58476D1CE4E5B9; z ^= z >> 27; z *= 0x94D049BB133111EB; z ^= z >> 31 (mod 2^64).
A chunk uses n[0 : K*act_dim] for the action stream (row-major [K, act_dim]) then the next K*wrench_dim for the
force stream. The C twin is host_policy/cengine/src/noise.c. torch.randn is deliberately not used: its stream is
an implementation detail of torch.
"""
from __future__ import annotations

import numpy as np

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


def _mix64(z: np.ndarray) -> np.ndarray:
    z = z ^ (z >> np.uint64(30))
    z = z * _M1
    z = z ^ (z >> np.uint64(27))
    z = z * _M2
    return z ^ (z >> np.uint64(31))


def standard_normal(seed: int, n: int) -> np.ndarray:
    """The first n standard normals of stream `seed` (0 <= seed < 2^64), float32, shape [n]."""
    if not 0 <= int(seed) < 2**64:
        raise ValueError(f"seed must be in [0, 2^64), got {seed}")
    pairs = (n + 1) // 2
    with np.errstate(over="ignore"):
        j = np.arange(1, pairs + 1, dtype=np.uint64)
        r = _mix64(np.uint64(seed) + j * _GOLDEN)
    u1 = ((r >> np.uint64(40)).astype(np.float64) + 0.5) / 16777216.0
    u2 = ((r >> np.uint64(16)) & np.uint64(0xFFFFFF)).astype(np.float64) / 16777216.0
    rad = np.sqrt(-2.0 * np.log(u1))
    out = np.empty(2 * pairs, dtype=np.float64)
    out[0::2] = rad * np.cos(2.0 * np.pi * u2)
    out[1::2] = rad * np.sin(2.0 * np.pi * u2)
    return out[:n].astype(np.float32)


def chunk_noise(seed: int, chunk_k: int, act_dim: int, wrench_dim: int) -> tuple[np.ndarray, np.ndarray]:
    """Initial noise x^a(0) [K, act_dim] and x^f(0) [K, wrench_dim] of one chunk."""
    na, nf = chunk_k * act_dim, chunk_k * wrench_dim
    z = standard_normal(seed, na + nf)
    return z[:na].reshape(chunk_k, act_dim), z[na:].reshape(chunk_k, wrench_dim)
