"""tools/tune_gains.py against the ODE emulator through the firmware (lockstep): the metrics it reports agree with
the admittance law's physics, it tells an unstable gain from a stable one, and autotune writes a validated config.
Tiny sizes (a few episodes of ~8 s simulated each)."""
import json
import os
import subprocess
import sys
import tomllib

import numpy as np
import pytest

from hil_helpers import CONFIG, ROOT, TOOLS, config
from taohil import config_edit
from taohil import tuning as tune_gains


def tune(*args, timeout=400):
    p = subprocess.run([sys.executable, os.path.join(TOOLS, "tune_gains.py"), *args], capture_output=True,
                       text=True, cwd=ROOT, timeout=timeout)
    assert p.returncode == 0, p.stdout[-4000:] + p.stderr[-4000:]
    return p.stdout


def k_surface(name):
    with open(tune_gains.SCENES[name], "rb") as f:
        return tomllib.load(f)["material"][0]["stiffness"]


def test_contact_step_on_the_compliant_surface_settles_where_the_anchor_stiffness_says(tmp_path, binaries):
    """The reference is anchored at the surface's top, so in steady state F_ext - F_d = K_z e_z with
    e_z = -F_ext / k_s (the pad sinks): F_ext = F_d / (1 + K_z / k_s), an error of -0.476 N at 10 N on 2 kN/m
    with K_z = 100 N/m. Tolerance 0.1 N as the HIL episode test (ODE's soft contact, servo latency); the filtered
    sensor noise is ~0.03 N rms. The default D_z = 150 N s/m is overdamped there (zeta ~ 1.2): overshoot < 5 %."""
    tune("step", "--experiment", "contact", "--surface", "compliant", "--out", str(tmp_path))
    m = json.load(open(tmp_path / "step.json"))["contact-compliant"]
    K = config()["common"]["admittance"]["K"][2]
    f1, ks = 10.0, k_surface("compliant")
    assert m["ss_error"] == pytest.approx(f1 / (1 + K / ks) - f1, abs=0.1)
    assert m["stable"] and not m["faults"] and m["overshoot_pct"] < 5.0
    assert 0.01 < m["rise_s"] < 0.5 and m["settling_s"] < 1.0
    assert m["cmd_step_rad"] <= m["cmd_step_limit_rad"]
    assert os.path.exists(tmp_path / "step.png")


@pytest.mark.parametrize("axis,index,magnitude", [("rx", 3, 0.25), ("x", 0, 5.0)])
def test_free_space_step_follows_the_second_order_law(tmp_path, binaries, axis, index, magnitude):
    """Gate on in free space, a step of F_d on one axis (rotation: 0.25 N m about x; translation: 5 N along x):
    M e'' + D e' + K e = -F_d settles at -F_d/K through the roots of M s^2 + D s + K (rx 0.05, 2, 5: -2.68 and
    -37.3 1/s; x 2, 150, 100: -0.67 and -74.3 1/s). The 10-90 % rise time of that law, computed here from its
    closed-form step response, is matched within 10 % (the step reaches the core as a 33 ms ramp, the frames'
    linear interpolation, and the arm follows through the servo's 17 ms lag: measured 7 % shorter on rx) and the
    final displacement within 2 % (the window is 6 slow time constants: e^-6)."""
    tune("step", "--experiment", "free", "--axis", axis, "--out", str(tmp_path))
    m = json.load(open(tmp_path / "step.json"))[f"free-free-{axis}"]
    adm = config()["common"]["admittance"]
    M, D, K = adm["M"][index], adm["D"][index], adm["K"][index]
    p1, p2 = sorted(-np.roots([M, D, K]).real)
    t = np.linspace(0, 15, 300001)
    y = 1 - (p2 * np.exp(-p1 * t) - p1 * np.exp(-p2 * t)) / (p2 - p1)
    rise = t[np.argmax(y >= 0.9)] - t[np.argmax(y >= 0.1)]
    assert m["rise_s"] == pytest.approx(rise, rel=0.10)
    assert abs(m["ss_error"]) < 0.02 * magnitude / K
    assert m["stable"] and m["overshoot_pct"] < 2.0, "an overdamped law does not overshoot"


def test_a_sweep_tells_the_unstable_damping_from_the_stable_one_on_the_stiff_surface(tmp_path, binaries):
    """On the 20 kN/m pad the default D_z = 150 leaves the loop with the servo's lag unstable (it grows into a
    wrench-limit fault); D_z = 700 damps it (overshoot < 10 %)."""
    out = tune("sweep", "--param", "admittance.D", "--values", "150", "700", "--surface", "stiff",
               "--out", str(tmp_path))
    res = json.load(open(tmp_path / "sweep.json"))["results"]
    low, high = res["admittance.D=150"]["contact-stiff"], res["admittance.D=700"]["contact-stiff"]
    assert not low["stable"]
    assert high["stable"] and high["overshoot_pct"] < 10.0 and not high["faults"]
    assert high["ss_error"] == pytest.approx(10.0 / (1 + 100.0 / k_surface("stiff")) - 10.0, abs=0.1)
    for png in ("sweep_responses.png", "sweep_metrics.png"):
        assert os.path.getsize(tmp_path / png) > 10000
    assert "sweep admittance.D" in out


def test_autotune_writes_a_validated_config_with_the_feasible_gain(tmp_path, binaries):
    tune("autotune", "--d-range", "150", "700", "--scan", "2", "--refine", "0", "--out", str(tmp_path))
    rep = json.load(open(tmp_path / "autotune.json"))
    feas = {round(e["D_z"]): e["feasible"] for e in rep["evals"]}
    assert feas == {150: False, 700: True}
    assert rep["chosen"]["D_z"] == pytest.approx(700.0)
    tuned = open(tmp_path / "tuned.toml").read()
    cfg = config_edit.validate(tuned)
    assert cfg.arm[0].admittance.D[2] == pytest.approx(700.0)
    assert cfg.arm[0].admittance.D[0] == config()["common"]["admittance"]["D"][0], "other axes untouched"
    assert os.path.getsize(tmp_path / "autotune_report.png") > 10000


def test_a_gate_sweep_shows_the_threshold_and_the_recovery_time(tmp_path, binaries):
    """The gate experiment: p_c ramps 0 -> 1 over the 2 s descent, so the gate opens 2 s x (0.9 - 0.3) = 1.2 s
    later at eta = 0.9 than at 0.3 (to one 30 Hz frame of the chunk's p_c samples). The reference (minimum jerk
    from 2 cm above to 4 mm below the top) crosses the top when p_c = s* with minjerk(s*) = 20/24: between the
    two thresholds, so the early gate meets the pad in force control and the late one in position control, where
    the reference 4 mm deep presses the pad k_s x 4 mm = 8 N (10 %: servo lag, ODE's soft contact) against the
    5 N of F_d. At the release the residual is blended out along w(s) in exactly gate.blend_time (set here to
    0.25 s against the default 0.5), to one cycle: afterwards the command is the position reference bit for bit."""
    tune("sweep", "--experiment", "gate", "--surface", "compliant", "--param", "gate.eta", "--values", "0.3", "0.9",
         "--set", "gate.blend_time=0.25", "--out", str(tmp_path))
    res = json.load(open(tmp_path / "sweep.json"))["results"]
    early, late = res["gate.eta=0.3"]["gate-compliant"], res["gate.eta=0.9"]["gate-compliant"]
    s = np.linspace(0, 1, 100001)
    s_top = s[np.argmax(10 * s**3 - 15 * s**4 + 6 * s**5 >= 20 / 24)]
    assert 0.3 < s_top < 0.9, "the experiment's design: the reference crosses the top between the thresholds"
    for m in (early, late):
        assert m["stable"] and not m["faults"]
        assert m["recovery_s"] == pytest.approx(0.25, abs=1.5e-3)
        assert m["exit_residual_rad"] > 1e-3, "a residual to blend out"
        assert m["cmd_step_exit_rad"] <= m["cmd_step_limit_rad"]
    assert late["gate_open_s"] - early["gate_open_s"] == pytest.approx(2.0 * 0.6, abs=1 / 30)
    assert not early["touched_in_position_mode"] and early["gate_open_s"] < early["touch_s"]
    assert late["touched_in_position_mode"] and late["touch_s"] < late["gate_open_s"]
    assert late["peak_entry_N"] == pytest.approx(k_surface("compliant") * 0.004, rel=0.10)
    assert early["peak_entry_N"] < late["peak_entry_N"]
    assert os.path.getsize(tmp_path / "sweep_metrics.png") > 10000


def test_overrides_are_validated_by_the_firmwares_loader():
    text = open(CONFIG).read()
    assert config_edit.validate(config_edit.apply_overrides(text, ["gate.eta=0.7"])).arm[0].gate.eta == 0.7
    with pytest.raises(ValueError, match="admittance.D"):  # the loader's message names the field
        config_edit.apply_overrides(text, ["admittance.D[2]=-5"])
    with pytest.raises(ValueError, match="expected <stage>"):
        config_edit.apply_overrides(text, ["nonsense"])
