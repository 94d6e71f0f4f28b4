"""tests/kinematics: the kinematics library through cffi (ABI mode) against TAO_BUILD_DIR, Pinocchio as oracle."""
import os
import subprocess

import cffi
import numpy as np
import pytest

from taohil import env

ROOT = str(env.ROOT)
BUILD = str(env.build_dir())
KIN_DIR = os.path.join(BUILD, "firmware", "kinematics")
SO = os.path.join(KIN_DIR, "libtao_kin_shared.so")
HEADER = os.path.join(ROOT, "firmware", "kinematics", "include", "tao", "kin.h")
URDF = os.path.join(ROOT, "urdf")
COMPOSED = os.path.join(BUILD, "urdf")
ARMS = ("right", "left")                                   # tao_arm_t order
TOOLS = ("none", "gripper", "peeler", "eraser", "knife")   # tao_tool_t order
FRAMES = ("flange", "sensor", "tool")                      # tao_frame_t order

if not os.path.exists(SO):
    pytest.skip(f"{SO} not built (cmake --build {BUILD} --target tao_kin_shared)", allow_module_level=True)


def _ffi():
    # the header itself, preprocessed as C (macros expanded, comments and the C++ guard gone): nothing restated
    text = subprocess.run(["cc", "-E", "-P", "-x", "c", HEADER], check=True, capture_output=True, text=True).stdout
    f = cffi.FFI()
    f.cdef(text)
    return f, f.dlopen(SO)


ffi, lib = _ffi()


def chain(arm: int, tool: int):
    c = ffi.new("tao_kin_chain_t *")
    assert lib.tao_kin_chain_init(c, arm, tool) == lib.TAO_KIN_OK
    return c


def pose_np(P):
    return np.array(list(P.R)).reshape(3, 3), np.array(list(P.p))


def fk(c, q, frame):
    P = ffi.new("tao_pose_t *")
    assert lib.tao_kin_fk(c, ffi.new("double[7]", list(q)), frame, P) == lib.TAO_KIN_OK
    return pose_np(P)


def jacobian(c, q, frame):
    J = ffi.new("double[42]")
    P = ffi.new("tao_pose_t *")
    assert lib.tao_kin_jacobian(c, ffi.new("double[7]", list(q)), frame, J, P) == lib.TAO_KIN_OK
    return np.frombuffer(ffi.buffer(J), dtype=np.float64).reshape(6, 7).copy(), pose_np(P)


def frame_link(arm: str, tool: str, frame: str) -> str:
    """URDF link of a tao_frame_t (urdf/README.md)."""
    if frame == "flange":
        return f"arm_{arm}_link7"
    if frame == "sensor" or tool == "none":
        return f"{arm}_ft_sensor_link"
    return f"{arm}_{tool}_tcp_link"


def arm_joint_names(model, arm: str):
    names = [n for n in model.names if f"_{arm}_arm_joint" in n]
    assert len(names) == 7, names
    return sorted(names, key=lambda n: int(n[-1]))
