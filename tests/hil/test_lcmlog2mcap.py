"""tools/lcmlog2mcap.py (taohil.lcm_mcap): LCM logs -> MCAP with Foxglove's schemas, read back with the `mcap` reader and protobuf.

A log written here with known values is converted and every value compared (float64 goes through protobuf and
JSON unchanged, so equality is exact); then a real lockstep HIL episode's all-channel log is converted and every
LCM message is found in the MCAP file the right number of times, with the right values."""
import json
import os
import struct

import lcm
import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader

from hil_helpers import run_episode
from taohil import lcm_mcap as lcmlog2mcap
from tao import event_t, sim_object_t, sim_truth_t, state_t, telemetry_batch_t, telemetry_t

NAMES = lcmlog2mcap.arm_joint_names()


class McapFile:
    """Every message of an MCAP file, decoded: protobuf by the schema's own FileDescriptorSet, JSON by json."""

    def __init__(self, path):
        self.by_topic = {}
        self.schema = {}
        self._classes = {}
        with open(path, "rb") as f:
            for schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
                self.schema[channel.topic] = (schema.name, schema.encoding, channel.message_encoding)
                self.by_topic.setdefault(channel.topic, []).append((message.log_time, self._decode(schema, message)))

    def _decode(self, schema, message):
        if schema.encoding == "jsonschema":
            return json.loads(message.data)
        cls = self._classes.get(schema.name)
        if cls is None:
            pool = descriptor_pool.DescriptorPool()
            for fd in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
                pool.Add(fd)
            cls = self._classes[schema.name] = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
        return cls.FromString(message.data)

    def count(self, topic):
        return len(self.by_topic.get(topic, []))


def sample(k):
    s = telemetry_t()
    s.utime, s.seq, s.cycle, s.arm, s.num_joints = 1000 * k, k, k, 0, 7
    s.q = [0.1 * j + 1e-3 * k for j in range(7)]
    s.qd = [-0.01 * j - 1e-5 * k for j in range(7)]
    s.q_pos = [0.2 * j for j in range(7)]
    s.q_cmd = [0.3 * j + 1e-4 * k for j in range(7)]
    s.wrench_ext = [1.0 + k, 2.0, 3.0, 0.1, 0.2, 0.3 + 1e-3 * k]
    s.wrench_d = [0.0, 0.0, 10.0, 0.0, 0.0, 0.0]
    s.wrench_raw = [5.5, -1.25, 7.0 + k, 0.01, -0.02, 0.03]
    s.gate, s.blend_s, s.mode, s.faults, s.step_ns, s.wake_late_ns = k % 2, 1.0, 2, 0, 1000 + k, 0
    return s


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def quat_to_rot(q):
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """A lockstep-style log: 2 telemetry batches of 10, 3 states, 2 sim truths with one object, 2 events, one
    message of a type that is not ours and one truncated message."""
    d = tmp_path_factory.mktemp("mcap_written")
    path = str(d / "run.lcmlog")
    log = lcm.EventLog(path, "w", overwrite=True)
    for b in range(2):
        m = telemetry_batch_t()
        m.samples = [sample(10 * b + i) for i in range(10)]
        m.utime, m.seq, m.arm, m.num_samples = m.samples[-1].utime, b, 0, 10
        log.write_event(m.utime, "TAO_TELEMETRY_RIGHT", m.encode())
    states = []
    for k in range(3):
        s = state_t()
        s.utime, s.seq, s.cycle, s.arm, s.num_joints = 33000 * k, k, 33 * k, 0, 7
        s.q, s.qd, s.q_cmd = [0.5 + k] * 7, [0.0] * 7, [0.5] * 7
        s.wrench_ext = [0.0, 0.0, 4.0 * k, 0.0, 0.0, 0.0]
        s.p_tool = [0.5, -0.5, 0.4 + 0.01 * k]
        s.R_tool = list(rot_z(0.3 * k + 2.5).ravel())  # 2.5 rad: trace < 0, the other branch of the quaternion
        s.gate, s.mode, s.faults, s.chunk_seq, s.chunk_request = 0, 2, 0, k, 0
        states.append(s)
        log.write_event(s.utime, "TAO_STATE_RIGHT", s.encode())
    for k in range(2):
        t = sim_truth_t()
        t.utime, t.seq, t.cycle, t.arm, t.num_joints = 10000 * k, k, 10 * k, 0, 7
        t.q, t.qd, t.tau, t.q_sp = [0.25 * k] * 7, [0.5] * 7, [1.5 + k] * 7, [0.0] * 7
        t.wrench_true = [0.0, 0.0, -2.5, 0.0, 0.0, 0.0]
        t.wrench_meas = [0.1, 0.0, -2.4, 0.0, 0.0, 0.0]
        t.faults, t.missed_cycles, t.num_objects = 0, 0, 1
        o = sim_object_t()
        o.name, o.p_world, o.quat_world, o.v_world = "pad", [0.5, -0.5, 0.435 + k], [np.cos(0.1), 0, 0, np.sin(0.1)], [0] * 3
        o.in_contact, o.robot_contact, o.force_world = bool(k), bool(k), [0.0, 0.0, 10.0 * k]
        o.penetration, o.pump_travel, o.pump_force = 0.0, 0.0, 0.0
        t.objects = [o]
        log.write_event(t.utime, "TAO_SIM_TRUTH", t.encode())
    for k, kind in enumerate((event_t.KIND_START, event_t.KIND_FAULT)):
        e = event_t()
        e.utime, e.seq, e.cycle, e.arm, e.kind = 5000 * k, k, 5 * k, -1 if k == 0 else 0, kind
        e.mode_from, e.mode_to, e.faults, e.text = 0, 0, 4 * k, ["start", "FEEDBACK_LOST"][k]
        log.write_event(e.utime, "TAO_EVENT", e.encode())
    log.write_event(7, "SOMEONE_ELSE", struct.pack(">Q", 0x1234) + b"payload")
    log.write_event(8, "TAO_STATE_RIGHT", states[0].encode()[:40])
    log.close()
    out = str(d / "run.mcap")
    res = lcmlog2mcap.convert(path, out, time="utime")
    return res, McapFile(out), states


def test_every_message_lands_on_its_topics_exactly_once(written):
    res, mc, _ = written
    expected = {"TAO_TELEMETRY_RIGHT/joint_states": 20, "TAO_TELEMETRY_RIGHT/joint_command": 20,
                "TAO_TELEMETRY_RIGHT/joint_reference": 20, "TAO_TELEMETRY_RIGHT/wrench_ext": 20,
                "TAO_TELEMETRY_RIGHT/wrench_d": 20, "TAO_TELEMETRY_RIGHT/wrench_raw": 20, "TAO_TELEMETRY_RIGHT": 20,
                "TAO_STATE_RIGHT/joint_states": 3, "TAO_STATE_RIGHT/wrench_ext": 3, "TAO_STATE_RIGHT/force_arrow": 3,
                "TAO_STATE_RIGHT": 3, "TAO_SIM_TRUTH/joint_states": 2, "TAO_SIM_TRUTH/wrench_true": 2,
                "TAO_SIM_TRUTH/wrench_meas": 2, "TAO_SIM_TRUTH": 2, "/tf": 3 + 2, "/log": 2, "TAO_EVENT": 2}
    assert {t: len(v) for t, v in mc.by_topic.items()} == expected
    assert res["topics"] == expected
    assert res["skipped"] == {"SOMEONE_ELSE (no tao type has this fingerprint)": 1,
                              "TAO_STATE_RIGHT (decode: error)": 1}, "told, not dropped silently"
    assert mc.schema["TAO_TELEMETRY_RIGHT/joint_states"][:2] == ("foxglove.JointStates", "protobuf")
    assert mc.schema["/tf"][:2] == ("foxglove.FrameTransforms", "protobuf")
    assert mc.schema["/log"][:2] == ("foxglove.Log", "protobuf")
    assert mc.schema["TAO_STATE_RIGHT/force_arrow"][:2] == ("foxglove.SceneUpdate", "protobuf")
    assert mc.schema["TAO_TELEMETRY_RIGHT/wrench_ext"][1:] == ("jsonschema", "json")


def test_telemetry_samples_keep_their_values_names_and_times(written):
    _, mc, _ = written
    js = mc.by_topic["TAO_TELEMETRY_RIGHT/joint_states"]
    cmd = mc.by_topic["TAO_TELEMETRY_RIGHT/joint_command"]
    raw = mc.by_topic["TAO_TELEMETRY_RIGHT/wrench_raw"]
    flat = mc.by_topic["TAO_TELEMETRY_RIGHT"]
    for k in range(20):
        s = sample(k)
        t, m = js[k]
        assert t == s.utime * 1000, "lockstep time base: each sample at its own utime"
        assert [j.name for j in m.joints] == NAMES[0]
        assert [j.position for j in m.joints] == s.q and [j.velocity for j in m.joints] == s.qd
        assert [j.position for j in cmd[k][1].joints] == s.q_cmd
        w = raw[k][1]
        assert w["frame_id"] == "right_ft_sensor_link"
        assert [w["force"][a] for a in "xyz"] + [w["torque"][a] for a in "xyz"] == s.wrench_raw
        assert flat[k][1]["step_ns"] == s.step_ns and flat[k][1]["wrench_ext"] == s.wrench_ext


def test_poses_become_transforms_and_events_logs(written):
    _, mc, states = written
    tfs = [m for _, m in mc.by_topic["/tf"]]
    tcp = [t for m in tfs for t in m.transforms if t.child_frame_id == "right_tcp"]
    assert len(tcp) == 3
    for t, s in zip(tcp, states):
        assert t.parent_frame_id == "base_link"
        assert [t.translation.x, t.translation.y, t.translation.z] == s.p_tool
        np.testing.assert_allclose(quat_to_rot(t.rotation), np.reshape(s.R_tool, (3, 3)), atol=1e-14)
    pad = [t for m in tfs for t in m.transforms if t.child_frame_id == "pad"]
    assert [p.translation.z for p in pad] == [0.435, 1.435]
    assert pad[0].rotation.w == np.cos(0.1) and pad[0].rotation.z == np.sin(0.1)
    truth = [m for _, m in mc.by_topic["TAO_SIM_TRUTH/joint_states"]]
    assert [j.effort for j in truth[1].joints] == [2.5] * 7, "emulator torque as the joint effort"
    logs = [m for _, m in mc.by_topic["/log"]]
    assert [lg.message for lg in logs] == ["cycle 0: start", "cycle 5: FEEDBACK_LOST"]
    assert [lg.level for lg in logs] == [2, 4], "INFO, ERROR (foxglove.Log levels)"
    arrow = mc.by_topic["TAO_STATE_RIGHT/force_arrow"][2][1].entities[0].arrows[0]
    assert arrow.shaft_length == pytest.approx(0.08), "8 N at 1 cm/N"
    assert quat_to_rot(arrow.pose.orientation)[:, 0] == pytest.approx([0.0, 0.0, 1.0], abs=1e-12), "points along +z"


def test_a_real_lockstep_run_converts_completely(tmp_path, binaries):
    rc, text, _ = run_episode(tmp_path, "--duration", "2.0")
    assert rc == 0, text
    src = os.path.join(str(tmp_path), "all.lcmlog")
    res = lcmlog2mcap.convert(src, str(tmp_path / "all.mcap"))
    assert res["time"] == "utime", "the run's io stats say lockstep"
    mc = McapFile(str(tmp_path / "all.mcap"))
    samples, states, truths = [], 0, 0
    for ev in lcm.EventLog(src, "r"):
        if ev.channel == "TAO_TELEMETRY_RIGHT":
            samples += telemetry_batch_t.decode(ev.data).samples
        states += ev.channel == "TAO_STATE_RIGHT"
        truths += ev.channel == "TAO_SIM_TRUTH"
    assert len(samples) >= 1900 and states >= 55 and truths >= 190
    assert mc.count("TAO_TELEMETRY_RIGHT/joint_states") == len(samples)
    assert mc.count("TAO_TELEMETRY_RIGHT/wrench_ext") == len(samples)
    assert mc.count("TAO_STATE_RIGHT/joint_states") == states
    assert mc.count("TAO_SIM_TRUTH/joint_states") == truths
    assert mc.count("/tf") == states + truths, "every state (TCP) and every truth (the pad) is a transform"
    for k in (0, len(samples) // 2, len(samples) - 1):
        t, m = mc.by_topic["TAO_TELEMETRY_RIGHT/joint_states"][k]
        assert t == samples[k].utime * 1000
        assert [j.position for j in m.joints] == list(samples[k].q)
        w = mc.by_topic["TAO_TELEMETRY_RIGHT/wrench_ext"][k][1]
        assert [w["force"][a] for a in "xyz"] == list(samples[k].wrench_ext[:3])


@pytest.mark.skipif(lcmlog2mcap.IMAGE_T is None, reason="tao.image_t (the cameras' type, CONTRACTS.md section 2) "
                    "is not in this tree's lcmtypes yet")
def test_camera_images_become_raw_images_pixel_for_pixel(tmp_path):
    """tao.image_t (rgb8, row-major, top row first) -> foxglove.RawImage with the same pixels, size and time; an
    image whose data is shorter than width x height x 3 is skipped and counted, not written broken."""
    path, out = str(tmp_path / "cam.lcmlog"), str(tmp_path / "cam.mcap")
    log = lcm.EventLog(path, "w", overwrite=True)
    rng = np.random.default_rng(3)
    frames = []
    for k in range(3):
        m = lcmlog2mcap.IMAGE_T()
        m.utime, m.cycle, m.seq, m.camera = 33000 * k, 33 * k, k, "wrist_right"
        m.width, m.height, m.encoding = 8, 5, "rgb8"
        px = rng.integers(0, 256, (m.height, m.width, 3), dtype=np.uint8)
        m.data = px.tobytes()
        m.size = len(m.data)
        if k == 2:  # broken: one row short
            m.data = m.data[: -m.width * 3]
            m.size = len(m.data)
        frames.append(px)
        log.write_event(m.utime, "TAO_CAMERA_WRIST_RIGHT", m.encode())
    log.close()
    res = lcmlog2mcap.convert(path, out, time="utime")
    mc = McapFile(out)
    assert mc.schema["TAO_CAMERA_WRIST_RIGHT"][:2] == ("foxglove.RawImage", "protobuf")
    imgs = mc.by_topic["TAO_CAMERA_WRIST_RIGHT"]
    assert len(imgs) == 2
    for k, (t, img) in enumerate(imgs):
        assert t == 33000 * k * 1000
        assert (img.width, img.height, img.encoding, img.step, img.frame_id) == (8, 5, "rgb8", 24, "wrist_right")
        assert np.array_equal(np.frombuffer(img.data, np.uint8).reshape(5, 8, 3), frames[k])
    assert res["skipped"] == {"TAO_CAMERA_WRIST_RIGHT (image rgb8, 96 bytes for 8x5)": 1}
