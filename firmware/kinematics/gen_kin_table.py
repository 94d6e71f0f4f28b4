#!/usr/bin/env python3
"""Generate the firmware's kinematics table (a C header) from the URDF: build time only, never committed.

For every arm (right, left) and tool (none, gripper, peeler, eraser, knife) one tao_kin_chain_t (tao/kin.h):
  T_base_armbase   product of the fixed joints base_link -> arm_<arm>_base_link (the fixed torso pose)
  joint[0..6]      origin, axis, limits of idx.._<arm>_arm_joint1..7, in chain order
  T_flange_sensor  <arm>_ft_sensor_joint
  T_sensor_tool    <arm>_tool_mount_joint * <tool>_body_joint * <tool>_tcp_joint (identity for no tool)
  tool_inertial    adapter plate + every link of the tool (a gripper's fingers at q = 0, closed: they move
                   symmetrically, so the CoM is the same at any opening), about their CoM, in the sensor frame
  gripper          the tool's prismatic (finger) joints: opening_max = sum of their upper limits, rate_max =
                   sum of their velocity limits, force_max = the smallest effort limit; zeros without fingers

    gen_kin_table.py --robot urdf/g1_dual_arm.urdf --tools urdf/tools -o <build>/generated/tao_kin_table.h
"""
import argparse
import os
import sys
import xml.etree.ElementTree as ET

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # the repository
ARMS = ("right", "left")                      # order of tao_arm_t
TOOLS = ("none", "gripper", "peeler", "eraser", "knife")  # order of tao_tool_t


def rpy_to_R(rpy):
    """URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def vec(el, attr, default):
    s = el.get(attr) if el is not None else None
    return np.array([float(x) for x in (s.split() if s else default.split())])


def origin_T(el):
    """4x4 homogeneous transform of an <origin> (absent -> identity)."""
    o = el.find("origin")
    T = np.eye(4)
    T[:3, :3] = rpy_to_R(vec(o, "rpy", "0 0 0"))
    T[:3, 3] = vec(o, "xyz", "0 0 0")
    return T


class Urdf:
    """Just the parts of a URDF the table needs: joints by child link and by name, links by name."""

    def __init__(self, path):
        root = ET.parse(path).getroot()
        self.path = path
        self.links = {l.get("name"): l for l in root.findall("link")}
        self.joints = {j.get("name"): j for j in root.findall("joint")}
        self.joint_of_child = {j.find("child").get("link"): j for j in root.findall("joint")}

    def joint(self, name):
        if name not in self.joints:
            raise SystemExit(f"{self.path}: joint {name} missing")
        return self.joints[name]

    def chain_to(self, link, stop):
        """Joints from `stop` down to `link`, root first."""
        out = []
        while link != stop:
            if link not in self.joint_of_child:
                raise SystemExit(f"{self.path}: {link} is not below {stop}")
            j = self.joint_of_child[link]
            out.append(j)
            link = j.find("parent").get("link")
        return out[::-1]

    def inertial(self, link):
        """(mass, com[3], I[3x3] about the CoM) in the link frame; inertial origin rotation honoured."""
        i = self.links[link].find("inertial")
        if i is None:
            return 0.0, np.zeros(3), np.zeros((3, 3))
        To = origin_T(i)
        a = {k: float(i.find("inertia").get(k)) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
        I = np.array([[a["ixx"], a["ixy"], a["ixz"]], [a["ixy"], a["iyy"], a["iyz"]], [a["ixz"], a["iyz"], a["izz"]]])
        R = To[:3, :3]
        return float(i.find("mass").get("value")), To[:3, 3], R @ I @ R.T


def combine(parts):
    """Rigid bodies (m, com, I_com) in one frame -> one (m, com, I_com); parallel-axis theorem."""
    M = sum(p[0] for p in parts)
    if M <= 0.0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    c = sum(p[0] * p[1] for p in parts) / M
    I = np.zeros((3, 3))
    for m, com, Ic in parts:
        d = com - c
        I += Ic + m * (d @ d * np.eye(3) - np.outer(d, d))
    return M, c, I


def arm_joint_names(robot, arm):
    """The 7 revolute joints from arm_<arm>_base_link to arm_<arm>_link7, in chain order."""
    js = robot.chain_to(f"arm_{arm}_link7", f"arm_{arm}_base_link")
    if len(js) != 7 or any(j.get("type") != "revolute" for j in js):
        raise SystemExit(f"{robot.path}: arm {arm} is not 7 revolute joints")
    return js


def chain(robot, tools_dir, arm, tool):
    T_base_armbase = np.eye(4)
    for j in robot.chain_to(f"arm_{arm}_base_link", "base_link"):
        if j.get("type") != "fixed":
            raise SystemExit(f"{robot.path}: torso joint {j.get('name')} must be fixed")
        T_base_armbase = T_base_armbase @ origin_T(j)
    joints = []
    for j in arm_joint_names(robot, arm):
        lim = j.find("limit")
        axis = vec(j.find("axis"), "xyz", "1 0 0")
        joints.append(dict(T=origin_T(j), axis=axis / np.linalg.norm(axis),
                           lower=float(lim.get("lower")), upper=float(lim.get("upper")),
                           velocity=float(lim.get("velocity")), effort=float(lim.get("effort"))))
    T_flange_sensor = origin_T(robot.joint(f"{arm}_ft_sensor_joint"))
    T_sensor_mount = origin_T(robot.joint(f"{arm}_tool_mount_joint"))
    # everything the sensor carries: the adapter plate, then the tool body
    m, c, I = robot.inertial(f"{arm}_tool_mount_link")
    R = T_sensor_mount[:3, :3]
    parts = [(m, T_sensor_mount[:3, :3] @ c + T_sensor_mount[:3, 3], R @ I @ R.T)]
    T_sensor_tool = np.eye(4)
    gripper = (0.0, 0.0, 0.0)
    if tool != "none":
        tu = Urdf(os.path.join(tools_dir, f"{tool}.urdf"))
        for link in tu.links:  # every link of the tool at q = 0, in the sensor frame
            if link == "tool_mount_link":
                continue
            T = T_sensor_mount
            for j in tu.chain_to(link, "tool_mount_link"):
                T = T @ origin_T(j)
            ml, cl, Il = tu.inertial(link)
            if ml > 0.0:
                R = T[:3, :3]
                parts.append((ml, R @ cl + T[:3, 3], R @ Il @ R.T))
        T_sensor_tool = T_sensor_mount @ origin_T(tu.joint(f"{tool}_body_joint")) @ origin_T(tu.joint(f"{tool}_tcp_joint"))
        fingers = [j.find("limit") for j in tu.joints.values() if j.get("type") == "prismatic"]
        if fingers:
            gripper = (sum(float(l.get("upper")) for l in fingers), sum(float(l.get("velocity")) for l in fingers),
                       min(float(l.get("effort")) for l in fingers))
    return dict(T_base_armbase=T_base_armbase, joints=joints, T_flange_sensor=T_flange_sensor,
                T_sensor_tool=T_sensor_tool, inertial=combine(parts), gripper=gripper)


def c_num(x):
    x = float(x)
    if not np.isfinite(x):
        raise SystemExit(f"non-finite number {x} in the URDF")
    return repr(x) if x != 0.0 else "0.0"  # repr: shortest round-trip form, bit-exact in C


def c_list(xs):
    return "{" + ", ".join(c_num(x) for x in xs) + "}"


def c_pose(T):
    return "{" + c_list(T[:3, :3].reshape(-1)) + ", " + c_list(T[:3, 3]) + "}"


def emit(robot, tools_dir, sources):
    out = ["/* GENERATED by firmware/kinematics/gen_kin_table.py from:",
           *[f" *   {os.path.relpath(os.path.abspath(s), ROOT)}" for s in sources],  # same text from any cwd
           " * Do not edit; the URDF is the source of truth. */",
           "#ifndef TAO_KIN_TABLE_H", "#define TAO_KIN_TABLE_H", '#include "tao/kin.h"', "",
           "/* [arm][tool], tao_arm_t x tao_tool_t order */",
           "static const tao_kin_chain_t tao_kin_table[TAO_ARM_COUNT][TAO_TOOL_COUNT] = {"]
    for arm in ARMS:
        out.append(f"  {{ /* {arm} */")
        for tool in TOOLS:
            ch = chain(robot, tools_dir, arm, tool)
            js = ",\n      ".join(
                "{" + f"{c_pose(j['T'])}, {c_list(j['axis'])}, {c_num(j['lower'])}, {c_num(j['upper'])}, "
                f"{c_num(j['velocity'])}, {c_num(j['effort'])}" + "}" for j in ch["joints"])
            m, c, I = ch["inertial"]
            inert = "{" + f"{c_num(m)}, {c_list(c)}, " + c_list(
                [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]) + "}"
            out.append(f"    {{ /* {arm} + {tool} */\n"
                       f"      TAO_ARM_{arm.upper()}, TAO_TOOL_{tool.upper()},\n"
                       f"      {c_pose(ch['T_base_armbase'])},\n"
                       f"      {{{js}}},\n"
                       f"      {c_pose(ch['T_flange_sensor'])},\n"
                       f"      {c_pose(ch['T_sensor_tool'])},\n"
                       f"      {inert},\n"
                       f"      {c_list(ch['gripper'])}}},")
        out.append("  },")
    out += ["};", "", "#endif /* TAO_KIN_TABLE_H */", ""]
    return "\n".join(out)


def generate(argv, emit_fn, description, name):
    """The command line of a generator from the URDF: --robot, --tools, -o; `emit_fn(robot, tools_dir, sources)`
    gives the text. A broken URDF exits with a message and writes nothing."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--robot", required=True)
    ap.add_argument("--tools", required=True, help="folder with <tool>.urdf")
    ap.add_argument("-o", "--out", required=True)
    args = ap.parse_args(argv)
    sources = [args.robot] + [os.path.join(args.tools, f"{t}.urdf") for t in TOOLS if t != "none"]
    try:
        text = emit_fn(Urdf(args.robot), args.tools, sources)
    except (ET.ParseError, ValueError, KeyError, AttributeError, OSError) as e:
        # malformed XML, a number that is not one, a missing element or attribute: say which, write nothing
        raise SystemExit(f"{name}: {args.robot}: {type(e).__name__}: {e}")
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    tmp = args.out + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, args.out)
    return 0


def main(argv=None):
    return generate(argv, emit, __doc__.splitlines()[0], "gen_kin_table")


if __name__ == "__main__":
    sys.exit(main())
