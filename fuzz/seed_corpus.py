"""Seed inputs of the fuzz targets, written by the project's own writers (nothing here invents a format):

    PYTHONPATH=build/release/lcmtypes/python .venv/bin/python -m fuzz.seed_corpus   # from the repository root

writes fuzz/corpus/<target>/seed-* (committed; `make fuzz-merge` adds what campaigns find, minimized):
  can_frames  frame sequences of every DBC message (cantools + taocan's E2E stamping), ctl 0
  can_udp     the same frames as bus datagrams (taocan.pack_frame), one classical frame, with and without a filter
  weights     micro-size weight files of every fusion (host_policy.weights, random weights)
  config      config/default.toml
  scene       every shipped scene (sim_ode/scenes, tools/hil_scenes)
  lcm_chunk   tao_chunk_t messages (lcm-gen's Python encoder) of 1, 16 and 64 frames
  lcm_operator  tao_operator_t messages: CLEAR_FAULT, REZERO, both, an unknown bit, the longest `who`
  lcm_gains   tao_gains_t messages: a D_z change, a ramped change of every gain, the longest `source`

`-m fuzz.seed_corpus lcm_chunk lcm_gains` writes only those targets' seeds.
"""
from __future__ import annotations

import glob
import os
import shutil
import struct

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CORPUS = os.path.join(ROOT, "fuzz", "corpus")


def write(target: str, name: str, data: bytes) -> None:
    os.makedirs(os.path.join(CORPUS, target), exist_ok=True)
    with open(os.path.join(CORPUS, target, f"seed-{name}"), "wb") as f:
        f.write(data)


def can_messages() -> list[tuple[str, list[tuple[int, bytes]]]]:
    """Three consecutive frames (counters 0, 1, 2) of every DBC message, values inside the DBC ranges."""
    from can_proto.python import taocan

    out = []
    for msg in taocan.load_db().messages:
        tx = taocan.E2eTx()
        frames = []
        for frac in (0.5, 0.25, 0.9):
            sig = {}
            for s in msg.signals:
                if s.name.startswith("E2E_"):
                    continue
                if s.choices:
                    sig[s.name] = sorted(int(k) for k in s.choices)[int(frac * (len(s.choices) - 1))]
                    continue
                lo = s.minimum if s.minimum is not None else 0
                hi = s.maximum if s.maximum is not None else lo + 1
                v = lo + (hi - lo) * frac
                sig[s.name] = round(v) if s.scale == 1 and not s.is_float else round(v / s.scale) * s.scale
            frames.append(tx.encode(msg.name, sig))
        out.append((msg.name.lower(), frames))
    return out


def can_seeds() -> None:
    from can_proto.python import taocan

    msgs = can_messages()
    for name, frames in msgs:  # can_frames: [ctl][id LE32][flags][len][data]
        write("can_frames", name, b"".join(
            struct.pack("<BIBB", 0, cid, taocan.CANFD_FDF | taocan.CANFD_BRS, len(d)) + d for cid, d in frames))
    cycle = [f for _, frames in msgs for f in frames[:1]]
    datagrams = [taocan.pack_frame(cid, d) for cid, d in cycle]
    classical = struct.pack("<IBBBB8s", 0x123, 8, 0, 0, 0, bytes(range(8)))  # 16 bytes: CAN_MTU
    for setup, name in ((0, "cycle"), (1, "cycle-filtered")):  # can_udp: [setup] then [n][n bytes] datagrams
        write("can_udp", name, bytes([setup]) + b"".join(bytes([len(g)]) + g for g in datagrams + [classical]))


def weight_seeds() -> None:
    from host_policy.config import Fusion, tiny_config
    from host_policy.fixtures import randomize_weights
    from host_policy.policy import TaoForcePolicy
    from host_policy.weights import to_bytes

    # every size at (or near) its smallest: each input is a few kB, so a fuzz run is thousands of loads a second
    micro = dict(n_cams=1, img_c=1, img_h=2, img_w=2, conv1_ch=2, conv1_k=1, conv2_ch=2, conv2_k=1, conv3_k=2,
                 vocab=4, text_len=1, d_model=4, n_heads=2, d_ff=4, backbone_layers=1, dit_layers=1, chunk_k=2,
                 act_dim=2, wrench_dim=2, state_dim=2, hist_h=7, hist_ch=2, hist_k=2, flow_steps=1, n_experts=2,
                 top_k=1)
    for v in Fusion:
        write("weights", v.name.lower(), to_bytes(randomize_weights(TaoForcePolicy(tiny_config(v, **micro)), seed=int(v) + 1)))


def text_seeds() -> None:
    shutil.copyfile(os.path.join(ROOT, "config", "default.toml"), os.path.join(CORPUS, "config", "seed-default.toml"))
    for p in sorted(glob.glob(os.path.join(ROOT, "sim_ode", "scenes", "*.toml")) +
                    glob.glob(os.path.join(ROOT, "tools", "hil_scenes", "*.toml"))):
        shutil.copyfile(p, os.path.join(CORPUS, "scene", "seed-" + os.path.basename(p)))


def chunk_seeds() -> None:
    from tao import chunk_t  # lcm-gen's Python binding, in <build>/lcmtypes/python

    for k in (1, 16, 64):
        m = chunk_t()
        m.utime, m.seq, m.obs_utime, m.obs_cycle = 1_000_000 + k, k, 999_000, 999
        m.arm, m.frame_period_us, m.num_frames, m.num_joints = 0, 33333, k, 7
        m.q_target = [[0.1 * j + 0.01 * i for j in range(7)] for i in range(k)]
        m.wrench_d = [[0.0, 0.0, -5.0, 0.0, 0.0, 0.0] for _ in range(k)]
        m.gripper = [0.05] * k
        m.p_contact, m.model_id = 0.5, f"seed-k{k}"
        write("lcm_chunk", f"k{k}", m.encode())


def operator_seeds() -> None:
    from tao import operator_t

    for name, cmd, who in (("clear", 4, "operator"), ("rezero", 2, "tests"), ("both", 6, "x"),
                           ("unknown-bit", 8, "x"), ("long-who", 4, "w" * 63)):
        m = operator_t()
        m.utime, m.seq, m.arm, m.command, m.who = 1_000_000, 7, 0, cmd, who
        write("lcm_operator", name, m.encode())


def gains_seeds() -> None:
    from tao import gains_t

    for name, d_z, ramp, source in (("dz", 400.0, 0.0, "tools/set_gains.py"), ("ramped", 250.0, 0.5, "tune"),
                                     ("long-source", 300.0, 0.2, "s" * 255)):
        m = gains_t()
        m.utime, m.seq, m.arm = 1_000_000, 3, 0
        m.M, m.D, m.K = [2.0] * 6, [150.0, 150.0, d_z, 10.0, 10.0, 10.0], [0.0] * 6
        m.eta, m.blend_time, m.ramp_s, m.source = 0.8, 0.5, ramp, source
        write("lcm_gains", name, m.encode())


SEEDS = {"can_frames": can_seeds, "can_udp": can_seeds, "weights": weight_seeds, "config": text_seeds,
         "scene": text_seeds, "lcm_chunk": chunk_seeds, "lcm_operator": operator_seeds, "lcm_gains": gains_seeds}


def main(argv=None) -> None:
    import sys

    targets = (sys.argv[1:] if argv is None else argv) or list(SEEDS)
    for t in ("config", "scene"):
        os.makedirs(os.path.join(CORPUS, t), exist_ok=True)
    for fn in dict.fromkeys(SEEDS[t] for t in targets):  # each writer once, in order
        fn()


if __name__ == "__main__":
    main()
