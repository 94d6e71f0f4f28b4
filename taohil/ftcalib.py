"""Wrist F/T calibration: drive the arm through a pose set, read the raw sensor at rest in each pose, estimate the
10 parameters of the carried tool and the sensor by linear least squares, write them into a config TOML. Front
end: tools/calibrate_ft.py.

    tools/calibrate_ft.py                          lockstep HIL on tools/hil_scenes/free_right.toml -> out/calib/
    tools/calibrate_ft.py --from-log run/firmware.lcmlog    estimate from a recorded run (a real arm's log)
    tools/calibrate_ft.py --poses my_poses.json    another pose set (a JSON list of 7-joint poses [rad])

Model (sensor frame s, ftcomp.h's convention: the reading of the tool at rest is its weight plus the bias):
    f_i = m g_s,i + b_f                 g_s,i = R_base_sensor(q_i)^T g_base   (g_base from the config)
    t_i = c x (m g_s,i) + b_t = -[g_s,i]x (m c) + b_t
linear in theta = (m, b_f[3], m c[3], b_t[3]); per pose 6 rows, stacked, solved by least squares; c = (m c) / m.
The rotation comes from the measured joint angles through the firmware's own kinematics (tao_kin_fk, the
URDF's table), the wrench from the firmware's telemetry (wrench_raw: the raw reading of the robot's sensor).

Excitation: the parameters are separable only if gravity takes several directions in the sensor frame (one
direction leaves m and b_f inseparable, two leave one torque direction unobservable). The default pose set
(DEFAULT_POSES) has the tool pointing down, up and sideways in 6 more directions (greedy farthest-point choice on
the sphere of gravity directions, from the start pose, ordered by joint travel, start pose revisited at the end to
see the drift): the condition number of the column-normalized regressor is 1.20, an isotropic set's is 1.22.
A pose set whose condition number exceeds --max-cond (10) is refused before the arm moves, and again if the
measured poses exceed it: the standard error of every parameter grows with it.

Outputs in --out: calibrated.toml (the input config with [arm.right.ftcomp] bias_sensor, tool_mass,
tool_com_sensor; validated by the firmware's loader), calibration.json / .txt (estimates, standard errors,
residuals, condition number, drift seen between the two visits of the start pose), calibration.png.
The estimated bias is the sensor's offset averaged over the calibration; the firmware's re-zero before
contact refreshes it in operation (drift).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tomllib

import numpy as np

from . import config_edit, hil_log
from .env import ROOT
from .episode import DEFAULT_CONFIG, SCENES
from .programs import run_program

DEFAULT_SCENE = os.path.join(SCENES, "free_right.toml")
# Right arm, joint1..7 [rad]. The first is the scene's start pose (tool down); joints 1-3 stay, the wrist and
# elbow point the tool in 8 directions of gravity (sensor frame, base z down = g): +z, (0.73,-0.41,0.55),
# (0.18,-0.98,0), (-0.64,-0.61,-0.46), -z, (0.94,0.33,0), (-0.06,0.96,0.26), (-0.98,0.21,0); then back.
DEFAULT_POSES = [
    [0.8376, -0.6519, -0.2373, 1.1103, 0.8930, 1.6900, 0.0],
    [0.8376, -0.6519, -0.2373, 0.87, 1.00, 0.55, 0.37],
    [0.8376, -0.6519, -0.2373, 0.63, 2.14, -0.54, 0.20],
    [0.8376, -0.6519, -0.2373, 1.22, 2.00, -1.50, 0.63],
    [0.8376, -0.6519, -0.2373, 1.25, 0.89, -1.37, -0.29],
    [0.8376, -0.6519, -0.2373, 0.69, -0.21, -0.32, 0.75],
    [0.8376, -0.6519, -0.2373, 0.70, -0.43, 1.43, 0.05],
    [0.8376, -0.6519, -0.2373, 0.90, -0.69, -1.23, -1.37],
    [0.8376, -0.6519, -0.2373, 1.1103, 0.8930, 1.6900, 0.0],
]
PARAMS = ["tool_mass", "bias_fx", "bias_fy", "bias_fz", "mc_x", "mc_y", "mc_z", "bias_tx", "bias_ty", "bias_tz"]


class CalibrationError(RuntimeError):
    """The pose set or the data cannot give the parameters (the message says why)."""


# ---------- kinematics: the firmware's ----------

class SensorFK:
    """R_base_sensor(q) and the carried inertial of the URDF, from the firmware's kinematics (cffi)."""

    def __init__(self, arm: int, tool: int):
        from tao_firmware import ffi, lib
        self.ffi, self.lib = ffi, lib
        self.chain = ffi.new("tao_kin_chain_t *")
        if lib.tao_kin_chain_init(self.chain, arm, tool) != 0:
            raise CalibrationError(f"no kinematic chain for arm {arm} tool {tool}")

    def R(self, q) -> np.ndarray:
        T = self.ffi.new("tao_pose_t *")
        if self.lib.tao_kin_fk(self.chain, self.ffi.new("double[7]", [float(v) for v in q]),
                               self.lib.TAO_FRAME_SENSOR, T) != 0:
            raise CalibrationError(f"forward kinematics failed at q = {list(q)}")
        return np.array(list(T.R)).reshape(3, 3)

    def urdf_inertial(self):
        ti = self.chain.tool_inertial
        return float(ti.mass), [float(v) for v in ti.com]


# ---------- the estimator ----------

def skew(v) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def regressor(g_sensor: np.ndarray) -> np.ndarray:
    """6 x 10 rows of one pose: wrench = A theta, theta = (m, b_f, m c, b_t)."""
    A = np.zeros((6, 10))
    A[:3, 0] = g_sensor
    A[:3, 1:4] = np.eye(3)
    A[3:, 4:7] = -skew(g_sensor)
    A[3:, 7:10] = np.eye(3)
    return A


def design(g_sensors) -> np.ndarray:
    return np.vstack([regressor(g) for g in g_sensors])


def condition_number(A: np.ndarray) -> float:
    """Of the column-normalized regressor (unit-free: independent of how kg, N and N m compare)."""
    norms = np.linalg.norm(A, axis=0)
    if np.any(norms == 0.0):
        return float("inf")
    s = np.linalg.svd(A / norms, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")


def check_excitation(g_sensors, max_cond: float, what: str) -> float:
    n = len(g_sensors)
    if n < 3:
        raise CalibrationError(f"{what}: {n} pose(s); at least 3 with different orientations are needed")
    cond = condition_number(design(g_sensors))
    if not cond <= max_cond:
        spread = np.degrees(max(np.arccos(np.clip(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)), -1, 1))
                                for a in g_sensors for b in g_sensors))
        raise CalibrationError(
            f"{what} is badly conditioned: condition number {cond:.3g} > {max_cond:g} (gravity directions in the "
            f"sensor frame span only {spread:.1f} deg). Mass and force bias, or the centre of mass and torque bias, "
            f"cannot be told apart; use poses that point the tool in several directions (down, up, sideways), e.g. "
            f"the default set")
    return cond


def estimate(wrenches: np.ndarray, g_sensors: np.ndarray) -> dict:
    """Least squares over the poses. wrenches (n, 6) [N, N m] mean raw readings, g_sensors (n, 3) [m/s^2]."""
    A = design(g_sensors)
    y = np.asarray(wrenches, dtype=float).reshape(-1)
    theta, *_ = np.linalg.lstsq(A, y, rcond=None)
    res = (y - A @ theta).reshape(-1, 6)
    n = len(g_sensors)
    # Force rows depend on (m, b_f) only, torque rows on (m c, b_t): two independent problems, each with its own
    # residual variance (different units and noise levels).
    cov = np.zeros((10, 10))
    for rows, cols in ((slice(0, 3), [0, 1, 2, 3]), (slice(3, 6), [4, 5, 6, 7, 8, 9])):
        Ab = np.vstack([regressor(g)[rows][:, cols] for g in g_sensors])
        dof = Ab.shape[0] - len(cols)
        s2 = float(np.sum(res[:, rows] ** 2) / dof) if dof > 0 else float("nan")
        cov[np.ix_(cols, cols)] = s2 * np.linalg.inv(Ab.T @ Ab)
    m = float(theta[0])
    if not m > 0.0:
        raise CalibrationError(f"estimated tool mass {m:.4g} kg is not positive: check the data / gravity sign")
    com = theta[4:7] / m
    # c = (m c) / m: first-order propagation of the (m, m c) covariance.
    J = np.zeros((3, 10))
    J[:, 4:7] = np.eye(3) / m
    J[:, 0] = -theta[4:7] / m ** 2
    se = np.sqrt(np.diag(cov))
    return {
        "tool_mass": m, "tool_com_sensor": com.tolist(),
        "bias_sensor": theta[1:4].tolist() + theta[7:10].tolist(),
        "theta": theta.tolist(), "theta_se": se.tolist(),
        "tool_mass_se": float(se[0]), "tool_com_se": np.sqrt(np.diag(J @ cov @ J.T)).tolist(),
        "bias_se": se[1:4].tolist() + se[7:10].tolist(),
        "residuals": res.tolist(),
        "residual_rms_force_N": float(np.sqrt(np.mean(res[:, :3] ** 2))),
        "residual_rms_torque_Nm": float(np.sqrt(np.mean(res[:, 3:] ** 2))),
        "condition_number": condition_number(A), "poses": n,
    }


# ---------- data: static windows of the firmware's telemetry ----------

def static_windows(t, q, qd, min_s: float = 0.6, settle_s: float = 0.3, qd_tol: float = 2e-3, q_tol: float = 2e-4):
    """[i0, i1) stretches where the arm is at rest (|qd| <= qd_tol and q within q_tol of the stretch's start),
    at least settle_s + min_s long; the first settle_s is dropped (servo settling)."""
    still = np.all(np.abs(qd) <= qd_tol, axis=1)
    out, i, n = [], 0, len(t)
    while i < n:
        if not still[i]:
            i += 1
            continue
        j = i
        while j < n and still[j] and np.all(np.abs(q[j] - q[i]) <= q_tol):
            j += 1
        k = int(np.searchsorted(t, t[i] + settle_s))
        if t[j - 1] - t[i] >= settle_s + min_s and k < j:
            out.append((k, j))
        i = max(j, i + 1)
    return out


def readings_from_log(log_path: str, arm: str = "RIGHT"):
    """Per static window: mean joint angles (7), mean raw wrench (6), sample count, window start/end time [s]."""
    log = hil_log.read(log_path)
    if arm not in log.telemetry:
        raise CalibrationError(f"{log_path}: no telemetry of the {arm} arm (run the firmware with telemetry on)")
    tel = log.telemetry[arm]
    wins = static_windows(tel.t, tel.q, tel.qd)
    return [{"q": tel.q[a:b].mean(0), "wrench": tel.wrench_raw[a:b].mean(0), "wrench_std": tel.wrench_raw[a:b].std(0),
             "n": b - a, "t0": float(tel.t[a]), "t1": float(tel.t[b - 1])} for a, b in wins]


# ---------- the drive: a pose-set program in lockstep HIL ----------

def pose_program(poses, v_peak: float = 1.0, t_min: float = 1.0, dwell: float = 1.5) -> dict:
    """Minimum-jerk moves (peak joint speed 1.875 d/T <= v_peak [rad/s]) and a dwell at every pose."""
    segs = [{"duration": dwell, "q": list(poses[0]), "p_contact": 0.0, "wrench": [0.0] * 6}]
    for a, b in zip(poses, poses[1:]):
        d = float(np.max(np.abs(np.subtract(b, a))))
        segs += [{"duration": max(t_min, 1.875 * d / v_peak), "q": list(b)}, {"duration": dwell}]
    return {"model_id": "calibrate-ft-poses", "segments": segs}


def run_poses(args, poses, out_dir: str) -> str:
    prog = pose_program(poses, dwell=args.dwell)
    duration = sum(s["duration"] for s in prog["segments"]) + 0.5
    try:
        return run_program("run", out_dir, open(args.config).read(), args.scene, prog, duration, args.seed,
                           require_ok=True)
    except RuntimeError as e:
        raise CalibrationError(str(e)) from None


# ---------- report ----------

def scene_truth(scene_path: str):
    try:
        with open(scene_path, "rb") as f:
            return tomllib.load(f).get("ft_sensor", {}).get("bias")
    except OSError:
        return None


def render(r: dict) -> str:
    e = r["estimate"]
    lines = [f"F/T calibration: {e['poses']} poses, condition number {e['condition_number']:.3f}, residual rms "
             f"{e['residual_rms_force_N'] * 1e3:.2f} mN / {e['residual_rms_torque_Nm'] * 1e3:.3f} mN m",
             f"  tool mass        {e['tool_mass']:.5f} kg  (+- {e['tool_mass_se'] * 1e3:.2f} g)",
             "  centre of mass   [" + ", ".join(f"{v * 1e3:.3f}" for v in e["tool_com_sensor"]) + "] mm  (+- ["
             + ", ".join(f"{v * 1e3:.3f}" for v in e["tool_com_se"]) + "])",
             "  bias             [" + ", ".join(f"{v:.4f}" for v in e["bias_sensor"]) + "] N, N m  (+- ["
             + ", ".join(f"{v:.4f}" for v in e["bias_se"]) + "])"]
    if r.get("drift"):
        lines.append("  drift between the two visits of the start pose: [" +
                     ", ".join(f"{v:.4f}" for v in r["drift"]) + "] N, N m")
    if r.get("urdf"):
        m, c = r["urdf"]
        lines.append(f"  URDF inertial    {m:.5f} kg at [" + ", ".join(f"{v * 1e3:.3f}" for v in c) + "] mm")
    if r.get("scene_bias"):
        lines.append("  scene bias       [" + ", ".join(f"{v:.4f}" for v in r["scene_bias"]) + "] (emulator, at t=0)")
    if r.get("config_out"):
        lines.append(f"  config: {r['config_out']} (validated by the firmware's loader)")
    return "\n".join(lines) + "\n"


def plot(r: dict, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    res = np.array(r["estimate"]["residuals"])
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.5))
    x = np.arange(len(res))
    for k, lab in enumerate("xyz"):
        ax[0].bar(x + (k - 1) * 0.25, res[:, k] * 1e3, 0.25, label=f"f{lab}")
        ax[1].bar(x + (k - 1) * 0.25, res[:, 3 + k] * 1e3, 0.25, label=f"t{lab}")
    ax[0].set(xlabel="pose", ylabel="residual [mN]", title="force residuals")
    ax[1].set(xlabel="pose", ylabel="residual [mN m]", title="torque residuals")
    for a in ax:
        a.legend(fontsize=8)
        a.grid(alpha=0.3)
    fig.suptitle(f"F/T calibration: m = {r['estimate']['tool_mass'] * 1e3:.1f} g, "
                 f"cond = {r['estimate']['condition_number']:.2f}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def calibrate(args) -> dict:
    cfg = config_edit.validate(open(args.config).read())
    arm = 0
    if not cfg.arm_enabled[arm]:
        raise CalibrationError(f"{args.config}: the right arm is not enabled")
    params = cfg.arm[arm]
    g_base = np.array(list(params.ftcomp.gravity_base))
    fk = SensorFK(arm, params.tool)
    if args.from_log:
        log_path = args.from_log
    else:
        poses = DEFAULT_POSES
        if args.poses:
            with open(args.poses) as f:
                poses = json.load(f)
        check_excitation([fk.R(q).T @ g_base for q in poses], args.max_cond, "the pose set")
        log_path = run_poses(args, poses, args.out)
    readings = readings_from_log(log_path)
    if not readings:
        raise CalibrationError(f"{log_path}: no static stretch of >= 0.9 s found (the arm never rested)")
    g_s = np.array([fk.R(r["q"]).T @ g_base for r in readings])
    check_excitation(list(g_s), args.max_cond, "the measured poses")
    est = estimate(np.array([r["wrench"] for r in readings]), g_s)
    same = [i for i in range(1, len(readings)) if np.max(np.abs(readings[i]["q"] - readings[0]["q"])) < 1e-3]
    report = {"estimate": est, "log": os.path.abspath(log_path), "config_in": os.path.abspath(args.config),
              "windows": [{"t0": r["t0"], "t1": r["t1"], "n": int(r["n"]), "q": r["q"].tolist(),
                           "wrench": r["wrench"].tolist(), "wrench_std": r["wrench_std"].tolist()} for r in readings],
              "drift": (readings[same[-1]]["wrench"] - readings[0]["wrench"]).tolist() if same else None,
              "urdf": fk.urdf_inertial(), "scene_bias": None if args.from_log else scene_truth(args.scene)}
    with open(args.config) as f:
        text = f.read()
    new = config_edit.set_keys(text, "arm.right.ftcomp", {
        "bias_sensor": [round(v, 6) for v in est["bias_sensor"]], "tool_mass": round(est["tool_mass"], 6),
        "tool_com_sensor": [round(v, 7) for v in est["tool_com_sensor"]]},
        f"F/T calibration (tools/calibrate_ft.py): {est['poses']} poses, cond {est['condition_number']:.2f}")
    config_edit.validate(new)
    os.makedirs(args.out, exist_ok=True)
    report["config_out"] = os.path.join(os.path.abspath(args.out), "calibrated.toml")
    with open(report["config_out"], "w") as f:
        f.write(new)
    with open(os.path.join(args.out, "calibration.json"), "w") as f:
        json.dump(report, f, indent=1)
    with open(os.path.join(args.out, "calibration.txt"), "w") as f:
        f.write(render(report))
    plot(report, os.path.join(args.out, "calibration.png"))
    return report


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--config", default=DEFAULT_CONFIG, help="config to start from (its gravity, tool, arm)")
    ap.add_argument("--scene", default=DEFAULT_SCENE, help="emulator scene (free space, the F/T model on)")
    ap.add_argument("--poses", help="JSON list of joint poses [rad] (right arm, joint1..7)")
    ap.add_argument("--from-log", help="estimate from this firmware log instead of running the HIL")
    ap.add_argument("--max-cond", type=float, default=10.0, help="refuse pose sets above this condition number")
    ap.add_argument("--dwell", type=float, default=1.5, help="rest at each pose [s] (0.3 s settle dropped)")
    ap.add_argument("--seed", type=int, default=1, help="emulator seed (sensor noise, drift)")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "calib"))
    a = ap.parse_args(argv)
    try:
        r = calibrate(a)
    except CalibrationError as e:
        print(f"calibrate_ft: {e}", file=sys.stderr)
        return 3
    sys.stdout.write(render(r))
    print(f"report: {os.path.join(a.out, 'calibration.txt')}, {os.path.join(a.out, 'calibration.png')}")
    return 0

