"""tao_firmware: the firmware's C core, kinematics and config loader from Python, through cffi (ABI mode).

The very code the firmware runs: ``libtao_core.so`` (core + kinematics + config, built by CMake) is opened from
``<build>/firmware/config/`` (``taohil.env.build_dir()``: $TAO_BUILD_DIR, default build/release); its declarations
are generated at build time from the C headers (``<build>/firmware/python/tao_core_cdef.h``), so nothing here
restates a struct.

    from tao_firmware import load_config, Core, make_chunk
    cfg = load_config("config/default.toml")
    core = Core(cfg.arm[0])
    out = core.step(cycle=0, t_us=0, q=q, wrench_raw=w)      # -> cdata tao_core_output_t (a copy)
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Optional, Sequence

import cffi

from taohil.env import ROOT as _ROOT
from taohil.env import build_dir

__all__ = ["ffi", "lib", "ConfigError", "load_config", "Core", "make_chunk", "make_gains", "fault_names",
           "mode_name", "build_dir"]


def _open():
    bd = build_dir()
    cdef = bd / "firmware" / "python" / "tao_core_cdef.h"
    so = bd / "firmware" / "config" / "libtao_core.so"
    if not cdef.exists() or not so.exists():
        raise ImportError(f"tao_firmware: {so} / {cdef} not built (cmake --build {bd} --target tao_core_shared)")
    f = cffi.FFI()
    f.cdef(cdef.read_text())
    return f, f.dlopen(str(so))


ffi, lib = _open()
NJ = lib.TAO_CORE_NJ if hasattr(lib, "TAO_CORE_NJ") else 7


class ConfigError(ValueError):
    """A configuration file was rejected; the message names the field and its allowed range."""


def load_config(path: Optional[os.PathLike] = None, text: Optional[str] = None):
    """Load and validate a TOML config (a file path, or the text itself). Returns cdata ``tao_config_t *``."""
    cfg = ffi.new("tao_config_t *")
    err = ffi.new("char[512]")
    if text is not None:
        data = text.encode()
        rc = lib.tao_config_load_string(data, len(data), b"<text>", cfg, err, 512)
    else:
        p = Path(path) if path is not None else _ROOT / "config" / "default.toml"
        rc = lib.tao_config_load_file(str(p).encode(), cfg, err, 512)
    if rc != 0:
        raise ConfigError(ffi.string(err).decode(errors="replace"))
    return cfg


def fault_names(bits: int) -> list[str]:
    """Names of the set fault bits, e.g. ['CHUNK_STALE']."""
    return [ffi.string(lib.tao_fault_name(1 << i)).decode() for i in range(32) if bits & (1 << i)]


def mode_name(mode: int) -> str:
    return ffi.string(lib.tao_mode_name(mode)).decode()


def make_chunk(seq: int, t_obs_us: int, q_target, wrench_d, p_contact: float, frame_period_us: int = 33333,
               gripper=None):
    """A chunk (cdata ``tao_core_chunk_t *``): q_target K x 7 [rad], wrench_d K x 6 [N, Nm], the gripper column
    K [m] (default 0: closed), frame k at t_obs_us + k * frame_period_us."""
    c = ffi.new("tao_core_chunk_t *")
    k = len(q_target)
    if k != len(wrench_d):
        raise ValueError("q_target and wrench_d need the same number of frames")
    c.seq, c.t_obs_us, c.obs_cycle = int(seq), int(t_obs_us), int(t_obs_us) // 1000
    c.frame_period_us, c.num_frames, c.num_joints = int(frame_period_us), k, NJ
    for i in range(k):
        c.q_target[i][0:NJ] = [float(v) for v in q_target[i]]
        c.wrench_d[i][0:6] = [float(v) for v in wrench_d[i]]
    if gripper is not None:
        c.gripper[0:k] = [float(v) for v in gripper]
    c.p_contact = float(p_contact)
    return c


def make_gains(seq: int, M, D, K, eta: float, blend_time: float, ramp_time: float):
    """An online gain change (cdata ``tao_core_gains_t *``, tao/gains.h): M, D, K 6 values each, the gate's eta and
    blend_time [s], ramped in over ramp_time [s]."""
    g = ffi.new("tao_core_gains_t *")
    g.seq = int(seq)
    g.set.M[0:6], g.set.D[0:6], g.set.K[0:6] = ([float(v) for v in x] for x in (M, D, K))
    g.set.eta, g.set.blend_time, g.ramp_time = float(eta), float(blend_time), float(ramp_time)
    return g


class Core:
    """One arm's control core. Holds the C state (caller-owned memory, as on the firmware)."""

    def __init__(self, params):
        self._state = ffi.new("tao_core_t *")
        err = ffi.new("char[256]")
        p = params if ffi.typeof(params) is ffi.typeof("tao_core_params_t *") else ffi.addressof(params)
        if lib.tao_core_init(self._state, p, err, 256) != 0:
            raise ConfigError(ffi.string(err).decode(errors="replace"))
        self._in = ffi.new("tao_core_input_t *")
        self._out = ffi.new("tao_core_output_t *")

    def step(self, cycle: int, t_us: int, q: Sequence[float], wrench_raw: Sequence[float],
             qd: Optional[Sequence[float]] = None, tau: Optional[Sequence[float]] = None,
             feedback_fresh: bool = True, commands: int = 0, chunk=None, num_joints: int = NJ, gains=None,
             gripper_opening: Optional[float] = None):
        """One control cycle; returns a copy of the output (cdata ``tao_core_output_t *``). gripper_opening: the
        measured opening [m] (None: no gripper feedback)."""
        i = self._in
        i.cycle, i.t_us = int(cycle), int(t_us)
        i.joints.num_joints = num_joints
        i.joints.q[0:NJ] = [float(v) for v in q]
        i.joints.qd[0:NJ] = [float(v) for v in qd] if qd is not None else [0.0] * NJ
        i.joints.tau[0:NJ] = [float(v) for v in tau] if tau is not None else [0.0] * NJ
        i.wrench_raw[0:6] = [float(v) for v in wrench_raw]
        i.feedback_fresh = 1 if feedback_fresh else 0
        i.commands = int(commands)
        i.chunk = chunk if chunk is not None else ffi.NULL
        i.gains = gains if gains is not None else ffi.NULL
        i.gripper_fresh = 0 if gripper_opening is None else 1
        i.gripper_opening = 0.0 if gripper_opening is None else float(gripper_opening)
        lib.tao_core_step(self._state, i, self._out)
        out = ffi.new("tao_core_output_t *")
        out[0] = self._out[0]
        return out

    @property
    def state(self):
        """The raw C state (cdata ``tao_core_t *``): chain, stage states, counters."""
        return self._state

    def output_bytes(self, out) -> bytes:
        """The output struct's bytes (for hashes and replay comparison)."""
        return bytes(ffi.buffer(out))
