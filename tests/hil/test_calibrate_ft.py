"""tools/calibrate_ft.py on the emulator with the F/T sensor's bias, white noise and drift on
(tools/hil_scenes/free_right.toml): the estimates match the true tool (the URDF, read here independently of the
firmware's and the emulator's URDF code) and the scene's sensor bias within tolerances derived from that noise
model; a badly conditioned pose set is refused before the arm moves."""
import json
import os
import subprocess
import sys
import tomllib
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hil_helpers import CONFIG, ROOT, TOOLS
from taohil import config_edit
from taohil import ftcalib as calibrate_ft

SCENE = os.path.join(TOOLS, "hil_scenes", "free_right.toml")


def urdf_carried_inertial(tmp_path, tool="eraser", side="right"):
    """Mass and CoM (sensor frame) of everything beyond <side>_ft_sensor_link in the composed URDF: the links'
    inertials carried through the fixed joints' origins (URDF rpy = fixed-axis roll, pitch, yaw)."""
    path = str(tmp_path / "composed.urdf")
    subprocess.run([sys.executable, os.path.join(ROOT, "urdf", "compose.py"), f"--{side}", tool, "-o", path],
                   check=True)
    root = ET.parse(path).getroot()
    children = {}
    for j in root.iter("joint"):
        o = j.find("origin")
        xyz = np.array([float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()])
        rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
        children.setdefault(j.find("parent").get("link"), []).append(
            (j.find("child").get("link"), Rotation.from_euler("xyz", rpy).as_matrix(), xyz))
    links = {ln.get("name"): ln for ln in root.iter("link")}
    mass, moment = 0.0, np.zeros(3)
    stack = [(c, R, p) for c, R, p in children.get(f"{side}_ft_sensor_link", [])]
    while stack:
        name, R, p = stack.pop()
        inertial = links[name].find("inertial")
        if inertial is not None:
            m = float(inertial.find("mass").get("value"))
            o = inertial.find("origin")
            c = np.array([float(v) for v in (o.get("xyz") if o is not None else "0 0 0").split()])
            mass += m
            moment += m * (R @ c + p)
        stack += [(c, R @ Rc, R @ pc + p) for c, Rc, pc in children.get(name, [])]
    return mass, moment / mass


@pytest.fixture(scope="module")
def calibration(tmp_path_factory, binaries):
    out = tmp_path_factory.mktemp("calib")
    p = subprocess.run([sys.executable, os.path.join(TOOLS, "calibrate_ft.py"), "--out", str(out), "--seed", "5"],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    with open(out / "calibration.json") as f:
        return str(out), json.load(f), p.stdout


def predicted_tolerance(report, scene, k_sigma=4.0):
    """k_sigma standard deviations of each estimate under the scene's sensor model, exactly propagated through
    the least squares: a pose's reading is the mean of n samples over [t0, t1] of b + d(t) + w, with d a random
    walk from t = 0 (variance s_d^2 t) and w white (s_n^2). Per axis the window means have covariance
    S_ii = s_d^2 (t0 + (t1 - t0)/3) + s_n^2/n, S_ij = s_d^2 (t0_i + t1_i)/2 for the earlier window i; the
    resolution (1 mN, 0.1 mN m) adds res^2/12/n, negligible. The estimate's covariance is A+ S A+^T."""
    wins = report["windows"]
    n = len(wins)
    ft = scene["ft_sensor"]
    g = np.array([0.0, 0.0, -9.81])
    fk = calibrate_ft.SensorFK(0, 3)
    g_s = [fk.R(w["q"]).T @ g for w in wins]
    A = calibrate_ft.design(g_s)
    pinv = np.linalg.pinv(A)
    S = np.zeros((6 * n, 6 * n))
    for axis in range(6):
        sd, sn, res = ft["drift_sigma"][axis], ft["noise_sigma"][axis], ft["resolution"][axis]
        for i, wi in enumerate(wins):
            for j, wj in enumerate(wins):
                a, b = (wi, wj) if wi["t0"] <= wj["t0"] else (wj, wi)
                v = sd ** 2 * (a["t0"] + (a["t1"] - a["t0"]) / 3 if i == j else (a["t0"] + a["t1"]) / 2)
                if i == j:
                    v += (sn ** 2 + res ** 2 / 12) / wi["n"]
                S[6 * i + axis, 6 * j + axis] = v
    cov = pinv @ S @ pinv.T
    th = report["estimate"]["theta"]
    J = np.zeros((3, 10))  # c = (m c) / m
    J[:, 4:7] = np.eye(3) / th[0]
    J[:, 0] = -np.array(th[4:7]) / th[0] ** 2
    return {"mass": k_sigma * np.sqrt(cov[0, 0]), "com": k_sigma * np.sqrt(np.diag(J @ cov @ J.T)),
            "bias": k_sigma * np.sqrt(np.diag(cov)[[1, 2, 3, 7, 8, 9]])}


def test_estimates_match_the_true_tool_and_bias_within_the_noise(calibration, tmp_path):
    _, rep, text = calibration
    with open(SCENE, "rb") as f:
        scene = tomllib.load(f)
    est = rep["estimate"]
    assert est["poses"] == len(calibrate_ft.DEFAULT_POSES), "one static window per pose"
    assert est["condition_number"] < 1.5
    m_true, c_true = urdf_carried_inertial(tmp_path)
    # The oracle itself, by hand from the URDF: mount plate 0.06 kg at z 4 mm, eraser 0.2 kg at 8 + 57 mm.
    assert m_true == pytest.approx(0.26, abs=1e-12)
    assert c_true == pytest.approx([0.0, 0.0, (0.06 * 0.004 + 0.2 * 0.065) / 0.26], abs=1e-12)
    tol = predicted_tolerance(rep, scene)
    # The tolerances are a few grams and tenths of a millimetre: small enough that a wrong model (a sign, a frame,
    # the mount plate forgotten: 60 g, 4 mm) fails.
    assert tol["mass"] < 0.01 and np.all(tol["com"] < 2e-3)
    assert abs(est["tool_mass"] - m_true) < tol["mass"], (est["tool_mass"], m_true, tol["mass"])
    np.testing.assert_array_less(np.abs(np.array(est["tool_com_sensor"]) - c_true), tol["com"])
    np.testing.assert_array_less(np.abs(np.array(est["bias_sensor"]) - scene["ft_sensor"]["bias"]), tol["bias"])
    # The residuals are the drift and noise, not a model error: per axis within the same bound.
    res = np.abs(np.array(est["residuals"]))
    assert res[:, :3].max() < 6 * max(tol["bias"][:3]) and res[:, 3:].max() < 6 * max(tol["bias"][3:])
    assert "tool mass" in text and "condition number" in text


def test_the_config_it_writes_is_the_firmwares(calibration):
    out, rep, _ = calibration
    path = os.path.join(out, "calibrated.toml")
    cfg = config_edit.validate(open(path).read())
    right, left = cfg.arm[0].ftcomp, cfg.arm[1].ftcomp
    assert right.tool_mass == pytest.approx(rep["estimate"]["tool_mass"], abs=1e-6)
    assert list(right.tool_com_sensor) == pytest.approx(rep["estimate"]["tool_com_sensor"], abs=1e-7)
    assert list(right.bias_sensor) == pytest.approx(rep["estimate"]["bias_sensor"], abs=1e-6)
    default = config_edit.validate(open(CONFIG).read()).arm[1].ftcomp
    assert left.tool_mass == default.tool_mass, "the other arm keeps its values"
    original = open(CONFIG).read()
    assert open(path).read().startswith(original.rstrip("\n")), "the input config is kept, comments included"


@pytest.mark.parametrize("name,poses", [
    ("wrist wiggle of 3 deg", [np.add(calibrate_ft.DEFAULT_POSES[0], [0, 0, 0, 0, a, b, 0]).tolist()
                               for a in (-0.05, 0.05) for b in (-0.05, 0.05)]),
    ("two orientations", [calibrate_ft.DEFAULT_POSES[0], calibrate_ft.DEFAULT_POSES[1]] * 3),
])
def test_a_badly_conditioned_pose_set_is_refused_before_the_arm_moves(tmp_path, name, poses):
    pf = tmp_path / "poses.json"
    pf.write_text(json.dumps(poses))
    p = subprocess.run([sys.executable, os.path.join(TOOLS, "calibrate_ft.py"), "--poses", str(pf), "--out",
                        str(tmp_path / "out")], capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert p.returncode == 3, p.stdout + p.stderr
    assert "badly conditioned" in p.stderr and "condition number" in p.stderr, p.stderr
    assert not (tmp_path / "out" / "run").exists(), "nothing was run"


def test_the_estimator_is_exact_on_exact_data():
    """Readings made from known parameters by the model itself come back to 1e-12 (the regressor, the cross
    product's sign and c = (m c)/m are right); with one orientation the estimator is refused."""
    fk = calibrate_ft.SensorFK(0, 3)
    g = np.array([0.0, 0.0, -9.81])
    m, c, b = 0.7, np.array([0.01, -0.02, 0.08]), np.array([1.0, -2.0, 0.5, 0.03, -0.01, 0.02])
    g_s = np.array([fk.R(q).T @ g for q in calibrate_ft.DEFAULT_POSES])
    w = np.array([np.r_[m * gs, np.cross(c, m * gs)] + b for gs in g_s])
    est = calibrate_ft.estimate(w, g_s)
    assert est["tool_mass"] == pytest.approx(m, abs=1e-12)
    assert est["tool_com_sensor"] == pytest.approx(c.tolist(), abs=1e-12)
    assert est["bias_sensor"] == pytest.approx(b.tolist(), abs=1e-12)
    with pytest.raises(calibrate_ft.CalibrationError, match="badly conditioned"):
        calibrate_ft.check_excitation([g_s[0]] * 5, 10.0, "one orientation")
