"""cffi (ABI mode) binding of the C inference engine libtao_infer.so (host_policy/cengine/).

The cdef is read from the public header itself, so the binding and the C API cannot drift apart. The library is
found in <build>/host_policy/ (taohil.env.build_dir(): $TAO_BUILD_DIR, default build/release), or at
$TAO_INFER_LIB.
"""
from __future__ import annotations

import functools
import os
import re

import numpy as np
from cffi import FFI

from taohil.env import build_dir

# host_policy/model/c_backend.py -> host_policy/cengine/include/tao/infer.h
_HEADER = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "cengine", "include", "tao",
                       "infer.h")


class EngineError(RuntimeError):
    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = status


def _cdef_from_header(path: str) -> str:
    text = open(path, encoding="utf-8").read()
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    text = re.sub(r'extern "C" \{|^\}\s*$', "", text, flags=re.M)
    return "\n".join(line for line in text.splitlines() if not line.lstrip().startswith("#"))


@functools.lru_cache(maxsize=1)
def _lib():
    ffi = FFI()
    ffi.cdef(_cdef_from_header(_HEADER))
    path = os.environ.get("TAO_INFER_LIB", os.path.join(build_dir(), "host_policy", "libtao_infer.so"))
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path} not found: build host_policy first (cmake --build <build dir>)")
    return ffi, ffi.dlopen(path)


def noise(seed: int, n: int) -> np.ndarray:
    ffi, lib = _lib()
    out = np.empty(n, dtype=np.float32)
    lib.tao_infer_noise(seed, ffi.from_buffer("float[]", out), n)
    return out


def crc32(buf: bytes) -> int:
    ffi, lib = _lib()
    return int(lib.tao_infer_crc32(ffi.from_buffer("uint8_t[]", buf), len(buf)))


class Engine:
    """One loaded network. run(obs, seed) -> {"actions" [K, act_dim], "forces" [K, 6], "p_contact" float}."""

    def __init__(self, weights: bytes, expect=None):
        ffi, lib = self._ffi, self._lib = _lib()
        err = ffi.new("char[]", 512)
        status = ffi.new("tao_infer_status_t *")
        exp = ffi.NULL
        if expect is not None:
            exp = ffi.new("tao_infer_config_t *")
            for name, value in zip(_config_fields(), expect.to_words()):
                setattr(exp, name, value)
        self._buf = bytes(weights)
        eng = lib.tao_infer_load(ffi.from_buffer("uint8_t[]", self._buf), len(self._buf), exp, status, err, 512)
        if eng == ffi.NULL:
            raise EngineError(int(status[0]), ffi.string(err).decode("utf-8", "replace"))
        self._eng = ffi.gc(eng, lib.tao_infer_free)
        c = lib.tao_infer_config(self._eng)
        self.cfg = {name: int(getattr(c, name)) for name in _config_fields()}
        k = self.cfg["chunk_k"]
        self._actions = np.zeros((k, self.cfg["act_dim"]), dtype=np.float32)
        self._forces = np.zeros((k, self.cfg["wrench_dim"]), dtype=np.float32)
        self._p = ffi.new("float[1]")

    @property
    def nbytes(self) -> int:
        return int(self._lib.tao_infer_bytes(self._eng))

    def run(self, obs: dict, seed: int) -> dict:
        ffi, lib = self._ffi, self._lib
        arrs = {k: np.ascontiguousarray(obs[k], dtype=np.float32) for k in ("images", "wrench", "wrench_hist", "state")}
        text = np.ascontiguousarray(obs["text"], dtype=np.int32)
        o = ffi.new("tao_infer_obs_t *")
        keep = []
        for k, a in arrs.items():
            ptr = ffi.from_buffer("float[]", a)
            keep.append(ptr)
            setattr(o, k, ptr)
            setattr(o, k + "_len", a.size)
        o.text = ffi.from_buffer("int32_t[]", text)
        o.text_len = text.size
        out = ffi.new("tao_infer_out_t *")
        out.actions = ffi.from_buffer("float[]", self._actions)
        out.actions_len = self._actions.size
        out.forces = ffi.from_buffer("float[]", self._forces)
        out.forces_len = self._forces.size
        out.p_contact = self._p
        st = lib.tao_infer_run(self._eng, o, seed, out)
        if st != 0:
            raise EngineError(int(st), ffi.string(lib.tao_infer_status_str(st)).decode())
        return {"actions": self._actions.copy(), "forces": self._forces.copy(), "p_contact": float(self._p[0])}


@functools.lru_cache(maxsize=1)
def _config_fields():
    from .config import CONFIG_FIELDS
    return CONFIG_FIELDS
