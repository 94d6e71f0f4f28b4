"""The generated kinematics table equals the URDF, read independently by Pinocchio (urdfdom), and is fresh;
the generators (table and specialised walk) refuse broken URDFs with a clear error."""
import filecmp
import importlib.util
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import ARMS, COMPOSED, KIN_DIR, ROOT, TOOLS, URDF, arm_joint_names, chain, lib, pose_np

GEN = os.path.join(ROOT, "firmware", "kinematics", "gen_kin_table.py")
GEN_WALK = os.path.join(ROOT, "firmware", "kinematics", "gen_kin_walk.py")
ROBOT = os.path.join(URDF, "g1_dual_arm.urdf")
TOL = 1e-12  # both sides parse the same decimal strings; only the rpy->R products differ in rounding


def se3(P):
    R, p = pose_np(P)
    return pin.SE3(R, p)


def close(a: pin.SE3, b: pin.SE3):
    return np.abs(a.homogeneous - b.homogeneous).max() < TOL


@pytest.mark.parametrize("tool", range(len(TOOLS)), ids=TOOLS)
@pytest.mark.parametrize("arm", range(len(ARMS)), ids=ARMS)
def test_table_equals_the_urdf_read_by_pinocchio(arm, tool):
    a, t = ARMS[arm], TOOLS[tool]
    model = pin.buildModelFromUrdf(os.path.join(COMPOSED, f"g1_dual_arm_{t}.urdf"))
    c = chain(arm, tool)
    assert c.arm == arm and c.tool == tool
    for k, name in enumerate(arm_joint_names(model, a)):
        jid = model.getJointId(name)
        jm = model.joints[jid]
        placement = se3(c.joint[k].origin)
        if k == 0:  # Pinocchio folds the fixed torso joints into the first placement
            placement = se3(c.T_base_armbase) * placement
        assert close(model.jointPlacements[jid], placement), name
        assert jm.shortname() == "JointModelRZ" and list(c.joint[k].axis) == [0.0, 0.0, 1.0], name
        assert c.joint[k].lower == model.lowerPositionLimit[jm.idx_q]
        assert c.joint[k].upper == model.upperPositionLimit[jm.idx_q]
        assert c.joint[k].velocity == model.velocityLimit[jm.idx_v]
        assert c.joint[k].effort == model.effortLimit[jm.idx_v]
    f_sensor = model.frames[model.getFrameId(f"{a}_ft_sensor_link")]
    assert close(f_sensor.placement, se3(c.T_flange_sensor))  # link7's frame is joint 7's frame
    if t != "none":
        f_tool = model.frames[model.getFrameId(f"{a}_{t}_tcp_link")]
        assert close(f_tool.placement, f_sensor.placement * se3(c.T_sensor_tool))
    else:
        assert close(se3(c.T_sensor_tool), pin.SE3.Identity())
    # What the sensor carries (adapter plate + tool), recovered from Pinocchio's lumped joint-7 body: the spatial
    # inertia with them minus the one of the same URDF with the plate's inertial removed and no tool, plus the
    # bodies on joints of their own below joint 7 (a gripper's fingers, at q = 0).
    j7 = model.getJointId(arm_joint_names(model, a)[6])
    fingers = [j for j in range(1, model.njoints) if model.parents[j] == j7]
    bare = _bare_model(a)  # joint 7 by name: the other arm's fingers come first in the tooled model's numbering
    M = model.inertias[j7].matrix() - bare.inertias[bare.getJointId(model.names[j7])].matrix()
    for j in fingers:
        M = M + model.jointPlacements[j].act(model.inertias[j]).matrix()
    m, com, Ic = _body(M)
    X = f_sensor.placement  # sensor frame in joint 7's frame
    com_s = X.rotation.T @ (com - X.translation)
    I_s = X.rotation.T @ Ic @ X.rotation
    ti = c.tool_inertial
    assert ti.mass == pytest.approx(m, abs=1e-12)
    assert np.allclose(list(ti.com), com_s, atol=1e-12)
    assert np.allclose(list(ti.inertia), [I_s[0, 0], I_s[1, 1], I_s[2, 2], I_s[0, 1], I_s[0, 2], I_s[1, 2]], atol=1e-12)
    # The gripper's figures: its prismatic finger joints' limits (none for the other tools).
    assert all(model.joints[j].shortname().startswith("JointModelP") for j in fingers), fingers
    iq = [model.joints[j].idx_q for j in fingers]
    expect = (sum(model.upperPositionLimit[i] for i in iq), sum(model.velocityLimit[i] for i in iq),
              min((model.effortLimit[i] for i in iq), default=0.0))
    g = c.gripper
    assert (g.opening_max, g.rate_max, g.force_max) == pytest.approx(expect, abs=1e-15)
    assert (g.opening_max > 0) == (t == "gripper")


def _body(M):
    """6x6 spatial inertia (linear first, Pinocchio's layout) -> (mass, CoM, inertia about the CoM)."""
    m = M[0, 0]
    cx = M[3:, :3] / m  # = m [c]x / m
    c = np.array([cx[2, 1], cx[0, 2], cx[1, 0]])
    return m, c, M[3:, 3:] - m * cx @ cx.T


_BARE = {}


def _bare_model(arm):
    """The robot without the adapter plate's inertial and without a tool."""
    if arm not in _BARE:
        root = ET.parse(ROBOT).getroot()
        mount = root.find(f"link[@name='{arm}_tool_mount_link']")
        mount.remove(mount.find("inertial"))
        _BARE[arm] = pin.buildModelFromXML(ET.tostring(root, encoding="unicode"))
    return _BARE[arm]

def test_built_table_is_the_one_the_urdf_generates_now(tmp_path):
    """A stale build (URDF edited, table not regenerated) fails here."""
    out = tmp_path / "tao_kin_table.h"
    subprocess.run([sys.executable, GEN, "--robot", ROBOT, "--tools", os.path.join(URDF, "tools"), "-o", str(out)],
                   check=True, cwd=ROOT)
    assert filecmp.cmp(out, os.path.join(KIN_DIR, "generated", "tao_kin_table.h"), shallow=False)


def test_built_walk_is_the_one_the_urdf_generates_now(tmp_path):
    """The same for the specialised walk (tao_kin_walk.h)."""
    out = tmp_path / "tao_kin_walk.h"
    subprocess.run([sys.executable, GEN_WALK, "--robot", ROBOT, "--tools", os.path.join(URDF, "tools"), "-o", str(out)],
                   check=True, cwd=ROOT)
    assert filecmp.cmp(out, os.path.join(KIN_DIR, "generated", "tao_kin_walk.h"), shallow=False)


def _gen(tmp_path, text, gen=GEN):
    bad = tmp_path / "bad.urdf"
    bad.write_text(text)
    out = tmp_path / "t.h"
    r = subprocess.run([sys.executable, gen, "--robot", str(bad), "--tools", os.path.join(URDF, "tools"),
                        "-o", str(out)], capture_output=True, text=True)
    return r, out


ORIGINAL = open(ROBOT).read()
BROKEN = {
    "truncated": ORIGINAL[: len(ORIGINAL) // 2],
    "nan_origin": ORIGINAL.replace('<origin xyz="0.0 -0.305 0.0"', '<origin xyz="0.0 nan 0.0"', 1),
    "no_sensor_joint": ORIGINAL.replace('name="right_ft_sensor_joint"', 'name="right_ft_joint"'),
    "arm_joint_fixed": ORIGINAL.replace('name="idx15_right_arm_joint4" type="revolute"',
                                        'name="idx15_right_arm_joint4" type="fixed"'),
    "torso_joint_moves": ORIGINAL.replace('name="idx99_arm_base_joint" type="fixed"',
                                          'name="idx99_arm_base_joint" type="revolute"'),
    "not_a_number": ORIGINAL.replace('lower="-1.48"', 'lower="-1,48"', 1),
}


@pytest.mark.parametrize("case", sorted(BROKEN))
@pytest.mark.parametrize("gen", [GEN, GEN_WALK], ids=["table", "walk"])
def test_generator_refuses_a_broken_urdf(tmp_path, case, gen):
    assert BROKEN[case] != ORIGINAL
    r, out = _gen(tmp_path, BROKEN[case], gen)
    assert r.returncode != 0
    assert r.stderr.strip(), "a clear message"
    assert not out.exists()


def _load_generator():
    spec = importlib.util.spec_from_file_location("gen_kin_table", GEN)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(start=st.integers(0, len(ORIGINAL) - 1), length=st.integers(1, 40),
       junk=st.sampled_from(["", "nan", "-", "<", "\"", "1e999", " ", "0 0", "link", "/>"]))
def test_generator_fuzz_either_writes_a_finite_table_or_exits_with_a_message(tmp_path, start, length, junk):
    """Random damage to the URDF text: a valid table or SystemExit with a message, never another exception."""
    gen = _load_generator()
    bad = tmp_path / "fuzz.urdf"
    bad.write_text(ORIGINAL[:start] + junk + ORIGINAL[start + length:])
    out = tmp_path / "fuzz.h"
    if out.exists():
        out.unlink()
    try:
        rc = gen.main(["--robot", str(bad), "--tools", os.path.join(URDF, "tools"), "-o", str(out)])
    except SystemExit as e:
        assert isinstance(e.code, str) and e.code, "exit with a message"
        assert not out.exists()
        return
    assert rc == 0
    text = out.read_text()
    assert "nan" not in text and "inf" not in text
