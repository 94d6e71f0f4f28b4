"""The emulator's cameras against an independent model, and on the wire.

- Projection: small coloured spheres in a scene, rendered by the emulator (tao_render) from several arm poses,
  appear in each camera where the pinhole model of urdf/cameras.toml puts them, with the camera's pose computed
  independently by Pinocchio from the URDF (centroid within 1 px), at the default 96 px and at 192 px.
- Lockstep over the udp bus (a stand-in firmware from the DBC via taocan): tao_sim publishes the three cameras on
  their channels (tao.image_t) on the cycles k % 33 == 0, bit-identical for a seed, different for another
  (the flicker's phase), and each image shows the physics state of the cycle it carries (the --log's joint
  angles rendered again by tao_render).
Runs inside the loopback netns (make test wraps pytest in it)."""
import math
import os
import subprocess
import tomllib

import numpy as np
import pytest

from taohil import camera, env
from taohil.env import LCM_URL, in_netns

ROOT = str(env.ROOT)
BUILD = env.build_dir()
TAO_SIM = os.path.join(BUILD, "sim_ode", "tao_sim")
TAO_RENDER = os.path.join(BUILD, "sim_ode", "tao_render")
URDF = os.path.join(ROOT, "urdf", "g1_dual_arm.urdf")
CAMERAS = os.path.join(ROOT, "urdf", "cameras.toml")
ERASER = os.path.join(ROOT, "urdf", "tools", "eraser.urdf")
Q0 = [0.8376, -0.6519, -0.2373, 1.1103, 0.8930, 1.6900, 0.0]  # sim_ode/scenes/table.toml
RIGHT_JOINTS = [f"idx{12 + i}_right_arm_joint{i + 1}" for i in range(7)]

pytestmark = pytest.mark.skipif(not os.path.exists(TAO_RENDER), reason="tao_render not built")


def intrinsics(name: str, size: int | None = None) -> tuple[float, float, float, float, int, int]:
    """(fx, fy, cx, cy, width, height) of a camera, read from urdf/cameras.toml here (not by the emulator)."""
    with open(CAMERAS, "rb") as f:
        c = next(c for c in tomllib.load(f)["camera"] if c["name"] == name)
    w, h = c.get("width", 96), c.get("height", 96)
    fx = fy = (w / 2) / math.tan(math.radians(c["hfov_deg"]) / 2)
    cx, cy = w / 2, h / 2
    if size:
        s = size / w
        return fx * s, fy * s, cx * s, cy * s, size, size
    return fx, fy, cx, cy, w, h


def oracle_camera_poses(q_right) -> dict:
    """T_world_optical of each camera from Pinocchio on the URDF (base_link = world, the left arm at 0)."""
    import pinocchio as pin
    model = pin.buildModelFromUrdf(URDF)
    data = model.createData()
    q = pin.neutral(model)
    for name, v in zip(RIGHT_JOINTS, q_right):
        q[model.joints[model.getJointId(name)].idx_q] = v
    pin.framesForwardKinematics(model, data, q)
    with open(CAMERAS, "rb") as f:
        frames = {c["name"]: c["frame"] for c in tomllib.load(f)["camera"]}
    return {cam: data.oMf[model.getFrameId(frame)] for cam, frame in frames.items()}


def project(T, K, p_world) -> np.ndarray:
    fx, fy, cx, cy = K[:4]
    p = T.actInv(np.asarray(p_world, dtype=float))
    assert p[2] > 0, "behind the camera"
    return np.array([fx * p[0] / p[2] + cx, fy * p[1] / p[2] + cy])


def read_ppm(path) -> np.ndarray:
    with open(path, "rb") as f:
        raw = f.read()
    magic, w, h, maxval, rest = raw.split(maxsplit=4)
    assert magic == b"P6" and maxval == b"255"
    return np.frombuffer(rest, dtype=np.uint8).reshape(int(h), int(w), 3)


# Each camera looks for its own sphere colour: red, green, yellow; nothing else in the scene is that saturated.
def mask(img, colour):
    r, g, b = (img[..., i].astype(int) for i in range(3))
    if colour == "red":
        return (r > g + 40) & (r > b + 40)
    if colour == "green":
        return (g > r + 40) & (g > b + 40)
    return (r > b + 60) & (g > b + 60) & (np.abs(r - g) < 50)


def centroid(m) -> np.ndarray:
    v, u = np.nonzero(m)
    return np.array([u.mean() + 0.5, v.mean() + 0.5])  # pixel centres at +0.5 (cameras.toml)


def sphere(name, xyz, radius, colour):
    rgb = {"red": [1.0, 0.0, 0.0], "green": [0.0, 1.0, 0.0], "yellow": [1.0, 1.0, 0.0]}[colour]
    return (f'[[object]]\nname = "{name}"\nkind = "sphere"\nsize = [{radius}, 0, 0]\n'
            f"xyz = [{float(xyz[0])!r}, {float(xyz[1])!r}, {float(xyz[2])!r}]\ncolour = {rgb}\n")


def render(tmp_path, scene_text: str, *args) -> dict:
    scene = tmp_path / "scene.toml"
    scene.write_text(scene_text)
    out = tmp_path / "img"
    out.mkdir(exist_ok=True)
    for f in out.iterdir():
        f.unlink()
    r = subprocess.run([TAO_RENDER, "--scene", str(scene), "--out", str(out), *args], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    return {f.name.rsplit("_", 1)[0]: read_ppm(f) for f in out.iterdir() if f.suffix == ".ppm"}


def robot(q) -> str:
    return (f'[robot]\nurdf = "{URDF}"\narm = "right"\ntool = "{ERASER}"\nq0 = {list(q)}\n'
            "[episode]\nduration_s = 100.0\n")


POSES = {  # the table scene's q0 and two poses around it: the wrist cameras follow the arm
    "q0": Q0,
    "reach": [q + d for q, d in zip(Q0, [0.35, -0.2, 0.25, -0.35, 0.4, -0.3, 0.9])],
    "turn": [q + d for q, d in zip(Q0, [-0.3, 0.25, -0.3, 0.25, -0.5, 0.3, -1.4])],
}


@pytest.mark.parametrize("pose,size", [("q0", None), ("q0", 192), ("reach", 192), ("turn", 192)])
def test_spheres_appear_where_pinocchio_and_the_pinhole_model_put_them(tmp_path, pose, size):
    q = POSES[pose]
    T = oracle_camera_poses(q)
    K = {c: intrinsics(c, size) for c in camera.CHANNELS}
    s = 1 if size is None else size / 96  # radii: a disc of 2 px radius or more at every size
    # The head sphere at a fixed point on the left of the workspace (the right arm never covers it); the wrist
    # spheres at points fixed in each wrist camera's frame as Pinocchio has it, so they move with the arm.
    targets = {"head": (np.array([0.62, 0.22, 0.45]), 0.05 / s, "red"),
               "wrist_right": (T["wrist_right"].act(np.array([0.045, -0.06, 0.32])), 0.014 / s, "green"),
               "wrist_left": (T["wrist_left"].act(np.array([-0.04, 0.05, 0.45])), 0.02 / s, "yellow")}
    text = robot(q) + "".join(sphere(f"s_{c}", p, r, col) for c, (p, r, col) in targets.items())
    args = ["--camera-size", f"{size}x{size}"] if size else []
    images = render(tmp_path, text, *args)
    assert set(images) == set(camera.CHANNELS)
    for cam, (p, _, colour) in targets.items():
        img = images[cam]
        assert img.shape == (K[cam][5], K[cam][4], 3)
        want = project(T[cam], K[cam], p)
        assert 4 < want[0] < K[cam][4] - 4 and 4 < want[1] < K[cam][5] - 4, f"{cam}: target off the image at {want}"
        m = mask(img, colour)
        assert m.sum() >= 8, f"{cam}: the {colour} sphere is not in the image (expected at {want})"
        got = centroid(m)
        assert np.linalg.norm(got - want) < 1.0, f"{cam} ({pose}, {img.shape[1]} px): centroid {got}, model {want}"


# --- lockstep over the bus -------------------------------------------------------------------------------------

def lockstep(tmp_path, tag, scene_text, seed, periods, log=None):
    """tao_sim in lockstep against a stand-in firmware (taocan: frames from the DBC, E2E counter and CRC) that
    swings joints 1 and 4; returns {camera: [Frame, ...]} received on LCM and the emulator's stderr."""
    import lcm
    import taocan

    scene = tmp_path / f"{tag}.toml"
    scene.write_text(scene_text)
    spec = "udp:cams@239.255.68.41:42341"
    db = taocan.load_db()
    sync_id, wrench_id = db.get_message_by_name("SYNC").frame_id, db.get_message_by_name("WRENCH").frame_id
    bus = taocan.UdpBus(spec)
    tx = taocan.E2eTx()
    lc = lcm.LCM(LCM_URL)
    rx = camera.Receiver(lc, keep=10000)
    argv = [TAO_SIM, "--scene", str(scene), "--can", spec, "--seed", str(seed), "--max-cycles", str(periods),
            "--lockstep-timeout-ms", "10000", "--truth-every", "0", "--quiet"] + (["--log", str(log)] if log else [])
    sim = subprocess.Popen(argv, stderr=subprocess.PIPE, text=True)
    try:
        import can
        k, served = None, 0
        while served < periods:
            msg = bus.recv(10.0)
            assert msg is not None, f"no frame after {served} periods"
            if msg.arbitration_id == sync_id:
                k = db.decode_message(sync_id, msg.data)["SYNC_CYCLE"]
            elif msg.arbitration_id == wrench_id and k is not None:
                s = math.sin(2 * math.pi * k * 1e-3)
                q = list(Q0)
                q[0] += 0.3 * s
                q[3] -= 0.3 * s
                fid, data = tx.encode("JOINT_CMD", {"CMD_CYCLE": k % 256, "CMD_MODE": 1,
                                                    **{f"Q_CMD_J{j + 1}": q[j] for j in range(7)}})
                bus.send(can.Message(arbitration_id=fid, data=data, is_fd=True, bitrate_switch=True,
                                     is_extended_id=False))
                served += 1
            rx.poll(0)
        _, err = sim.communicate(timeout=60)
        assert sim.returncode == 0, err
        last = (periods // 33) * 33
        assert rx.wait_cycle(last, 10.0) is not None, f"the images of cycle {last} never came: {err}"
    finally:
        if sim.poll() is None:
            sim.kill()
        bus.shutdown()
    assert rx.bad == 0, rx.last_error
    return {c: list(per.values()) for c, per in rx.frames.items()}, err


def table_scene(extra=""):
    with open(os.path.join(ROOT, "sim_ode", "scenes", "table.toml")) as f:
        text = f.read().replace('"../../', f'"{ROOT}/')
    return text + extra


@pytest.mark.skipif(not os.path.exists(TAO_SIM), reason="tao_sim not built (needs can_proto)")
@pytest.mark.skipif(not in_netns(), reason="needs the loopback netns (scripts/netns.sh)")
def test_lockstep_images_are_on_their_channels_on_the_state_cycles_and_bit_identical_per_seed(tmp_path):
    scene = table_scene("[[light]]\nflicker_hz = [1.0, 4.0]\nflicker_depth = 0.35\n")
    runs = [lockstep(tmp_path, f"run{i}", scene, seed, 300) for i, seed in enumerate((3, 3, 4))]
    (a, err), (b, _), (c, _) = runs
    assert "camera frames 10 of 10 (dropped 0)" in err, err
    for cam in camera.CHANNELS:
        cycles = [f.cycle for f in a[cam]]
        assert cycles == list(range(0, 300, 33)), (cam, cycles)  # k % 33 == 0, the firmware's TAO_STATE cycles
        assert [f.utime for f in a[cam]] == [k * 1000 for k in cycles]
        assert [f.seq for f in a[cam]] == list(range(len(cycles)))
        assert all(f.camera == cam and f.rgb.shape == (96, 96, 3) for f in a[cam])
        assert all(np.array_equal(x.rgb, y.rgb) for x, y in zip(a[cam], b[cam])), cam
        # Another seed: the flicker's phase and frequency differ, so the images do (the motion is the same).
        assert sum(not np.array_equal(x.rgb, y.rgb) for x, y in zip(a[cam], c[cam])) >= 5, cam
    # The arm moves: the right wrist camera's view changes between frames.
    views = a["wrist_right"]
    assert np.mean(np.abs(views[3].rgb.astype(int) - views[6].rgb.astype(int))) > 2.0


@pytest.mark.skipif(not os.path.exists(TAO_SIM), reason="tao_sim not built (needs can_proto)")
@pytest.mark.skipif(not in_netns(), reason="needs the loopback netns (scripts/netns.sh)")
def test_an_image_shows_the_physics_state_of_the_cycle_it_carries(tmp_path):
    """The emulator's CSV log has the joint angles after each period; tao_render at the angles of cycle k gives
    the image stamped k (to a few edge pixels), not the image of the frame before or after."""
    log = tmp_path / "sim.csv"
    # A checkerboard of thin coloured tiles on the table under the tool: the wrist camera looks down at the plain
    # table, which per-vertex lighting shades flat, so without texture 33 periods of motion may not change its view.
    tiles = "".join(f"[[object]]\nname = \"tile{i}_{j}\"\nkind = \"box\"\nsize = [0.03, 0.03, 0.002]\n"
                    f"xyz = [{0.38 + 0.04 * i:.2f}, {-0.66 + 0.04 * j:.2f}, 0.401]\nfixed = true\n"
                    f"colour = {[0.9, 0.9, 0.9] if (i + j) % 2 else [0.1, 0.1, 0.1]}\n"
                    for i in range(7) for j in range(9))
    scene = table_scene(tiles)
    frames, _ = lockstep(tmp_path, "state", scene, 1, 250, log=log)
    rows = np.genfromtxt(log, delimiter=",", names=True)
    for k in (66, 99, 132):  # the swing is fast here (cos(2 pi t) > 0.5): 33 periods move every view
        row = rows[rows["cycle"] == k][0]
        q = [float(row[f"q{j + 1}"]) for j in range(7)]
        again = render(tmp_path, scene, "--q", ",".join(repr(v) for v in q), "--cameras", "head,wrist_right")
        for cam in ("head", "wrist_right"):
            by = {f.cycle: f.rgb.astype(int) for f in frames[cam]}
            truth = again[cam].astype(int)
            d = np.mean(np.abs(by[k] - truth))
            assert d < 0.05, (cam, k, d)
            assert np.mean(np.abs(by[k - 33] - truth)) > max(10 * d, 0.1), (cam, k)
            assert np.mean(np.abs(by[k + 33] - truth)) > max(10 * d, 0.1), (cam, k)


def test_decode_refuses_an_inconsistent_image():
    from tao import image_t
    m = camera.encode("head", np.zeros((4, 6, 3), np.uint8), cycle=33, utime=33000)
    assert camera.decode(image_t.decode(m.encode())).shape == (4, 6, 3)
    m.size = m.size - 3
    with pytest.raises(ValueError, match="needs 72 bytes"):
        camera.decode(m)
    m = camera.encode("head", np.zeros((4, 6, 3), np.uint8), cycle=33, utime=33000)
    m.encoding = "bgr8"
    with pytest.raises(ValueError, match="encoding"):
        camera.decode(m)


@pytest.mark.parametrize("task", ["wipe", "pump"])
def test_the_images_do_not_depend_on_how_many_threads_llvmpipe_rasterizes_with(tmp_path, task):
    """The emulator asks llvmpipe to rasterize in the rendering thread (LP_NUM_THREADS=0, gl_context.cpp): faster
    at 96 px on 2 cores. That is a speed setting only if the bytes do not change: the task scene (its textures,
    materials, tool and the lights of seed 7, 7 frames of the settling arm) rendered by a pool of 1 and of 3
    threads equals the default's, every camera, every frame."""
    scene = os.path.join(ROOT, "sim_ode", "scenes", "tasks", f"{task}.toml")
    images = {}
    for threads in (None, "1", "3"):
        out = tmp_path / f"threads_{threads}"
        out.mkdir()
        e = {k: v for k, v in os.environ.items() if k != "LP_NUM_THREADS"}
        if threads:
            e["LP_NUM_THREADS"] = threads
        r = subprocess.run([TAO_RENDER, "--scene", scene, "--out", str(out), "--seed", "7", "--cycles", "200",
                            "--every", "33"], capture_output=True, text=True, timeout=120, env=e)
        assert r.returncode == 0, r.stderr
        images[threads] = {f.name: f.read_bytes() for f in out.iterdir() if f.suffix == ".ppm"}
    assert len(images[None]) == 3 * 7  # 3 cameras on cycles 0, 33, ..., 198
    assert images["1"] == images[None]
    assert images["3"] == images[None]
