"""Configuration of the TAO-Force policy (paper Sec. IV-B) and of its C inference twin.

Every size of the network is a field here. The same fields, in the same order, are the configuration block of the
weight file (`host_policy/model/weights.py`, `host_policy/cengine/include/tao/infer.h`), so a file says exactly
which network it holds and the C engine rebuilds the same shapes from it.

Default sizes (chosen for these CPUs; measured by `host_policy/bench/bench_policy.py`):
  d_model 64, 4 heads, d_ff 256, 1 backbone layer, 4 DiT layers, chunk K = 16 frames (30 Hz frames, ~0.53 s),
  force history H = 32 samples, 3 cameras 3x64x64 (the G1's head and two wrist cameras), 32 instruction bytes,
  action = 7 joint targets + the gripper, state = q, qd, gripper opening,
  N = 4 Euler flow steps (GR00T N1.5's default number of inference steps; the paper builds on GR00T N1.5,
  Sec. IV-A). One F-FiLM chunk is ~44 M multiply-adds (torch's FLOP counter, matmuls and convolutions).
"""
from __future__ import annotations

import dataclasses
import enum


class Fusion(enum.IntEnum):
    """How force enters the policy (paper Table I). The integer is the weight file's `variant` field."""

    NOFORCE = 0  # the plain-VLA baseline: the same network without force input (what stands in the paper's
    #              GR00T rows is the trained base policy, which training will provide, not this variant)
    FFILM = 1  # TAO-Force: F-FiLM modulation of the frozen backbone tokens (paper Sec. IV-B)
    DEPOST = 2  # TA-VLA's decoder-side single history token, placed after the action/force tokens
    FVLMOE = 3  # ForceVLA's FVLM: force tokens fused with the VL tokens by a mixture-of-experts block


# The fields of the weight file's configuration block, in file order (uint32 each). Never reorder: append and bump
# WEIGHTS_VERSION in weights.py instead.
CONFIG_FIELDS = (
    "variant", "n_cams", "img_c", "img_h", "img_w", "conv1_ch", "conv1_k", "conv2_ch", "conv2_k", "conv3_k",
    "vocab", "text_len", "d_model", "n_heads", "d_ff", "backbone_layers", "dit_layers", "chunk_k", "act_dim",
    "wrench_dim", "state_dim", "hist_h", "hist_ch", "hist_k", "flow_steps", "n_experts", "top_k",
)


@dataclasses.dataclass(frozen=True)
class PolicyConfig:
    """Sizes of the TAO-Force policy. Units: counts unless said otherwise."""

    variant: Fusion = Fusion.FFILM  # force fusion (Table I)
    # Backbone (default small one): patchifying conv encoder shared by all cameras + byte-token instruction.
    n_cams: int = 3  # cameras: the G1's head camera and its two wrist cameras
    img_c: int = 3  # image channels (RGB, values in [0, 1])
    img_h: int = 64  # image height [px]
    img_w: int = 64  # image width [px]
    conv1_ch: int = 16  # channels after conv1 (kernel = stride = conv1_k, no padding)
    conv1_k: int = 4
    conv2_ch: int = 32  # channels after conv2 (kernel = stride = conv2_k)
    conv2_k: int = 2
    conv3_k: int = 2  # conv3 maps to d_model channels (kernel = stride = conv3_k); each output pixel is a token
    vocab: int = 256  # instruction vocabulary: UTF-8 bytes
    text_len: int = 32  # instruction length [tokens] (UTF-8 bytes, padded with 0 / truncated)
    # Widths shared by backbone, force encoders, fusion and DiT.
    d_model: int = 64  # token width
    n_heads: int = 4  # attention heads (d_model % n_heads == 0)
    d_ff: int = 256  # MLP hidden width
    backbone_layers: int = 1  # transformer encoder layers over the VL tokens
    dit_layers: int = 4  # DiT blocks
    # Outputs and inputs of the policy (paper eq. 3).
    chunk_k: int = 16  # K: frames per chunk (30 Hz frames)
    act_dim: int = 8  # per frame: joint targets [rad] (G1 arm joint1..7) + gripper opening target [m]
    wrench_dim: int = 6  # wrench per sample: force [N] x,y,z, torque [Nm] x,y,z
    state_dim: int = 15  # robot state s_t: q [rad] (7), qdot [rad/s] (7), gripper opening [m] (1)
    hist_h: int = 32  # H: wrench history samples F_{t-H:t}
    hist_ch: int = 32  # channels of the 1D-CNN history encoder
    hist_k: int = 5  # kernel of both history convolutions (stride 2, no padding)
    flow_steps: int = 4  # N: Euler steps of flow-matching sampling over tau in [0, 1]
    # FVLMoE only (ForceVLA's mixture of experts); kept in every file so the block has one layout.
    n_experts: int = 4
    top_k: int = 1

    def __post_init__(self):
        object.__setattr__(self, "variant", Fusion(self.variant))
        for f in CONFIG_FIELDS[1:]:
            v = getattr(self, f)
            if not isinstance(v, int) or v < 1 or v > 65536:
                raise ValueError(f"PolicyConfig.{f} must be an int in [1, 65536], got {v!r}")
        if self.d_model % self.n_heads:
            raise ValueError(f"d_model {self.d_model} is not divisible by n_heads {self.n_heads}")
        if self.d_model % 2:
            raise ValueError(f"d_model {self.d_model} must be even (sinusoidal timestep embedding)")
        k = self.conv1_k * self.conv2_k * self.conv3_k
        if self.img_h % k or self.img_w % k:
            raise ValueError(f"image {self.img_h}x{self.img_w} is not divisible by the total conv stride {k}")
        if self.hist_len2 < 1:
            raise ValueError(f"history H={self.hist_h} too short for two convs of kernel {self.hist_k}, stride 2")
        if self.top_k > self.n_experts:
            raise ValueError(f"top_k {self.top_k} > n_experts {self.n_experts}")

    # Derived sizes.
    @property
    def tokens_per_cam(self) -> int:
        k = self.conv1_k * self.conv2_k * self.conv3_k
        return (self.img_h // k) * (self.img_w // k)

    @property
    def n_vl_tokens(self) -> int:
        """Tokens the backbone produces: image tokens of every camera, then the instruction tokens."""
        return self.n_cams * self.tokens_per_cam + self.text_len

    @property
    def hist_len1(self) -> int:
        return (self.hist_h - self.hist_k) // 2 + 1

    @property
    def hist_len2(self) -> int:
        return (self.hist_len1 - self.hist_k) // 2 + 1 if self.hist_len1 >= self.hist_k else 0

    def to_words(self) -> list[int]:
        return [int(getattr(self, f)) for f in CONFIG_FIELDS]

    @classmethod
    def from_words(cls, words) -> "PolicyConfig":
        return cls(**dict(zip(CONFIG_FIELDS, (int(w) for w in words))))

    def replace(self, **kw) -> "PolicyConfig":
        return dataclasses.replace(self, **kw)


def tiny_config(variant: Fusion = Fusion.FFILM, **kw) -> PolicyConfig:
    """A few-thousand-parameter network for fast equivalence tests: every code path, minimal sizes."""
    base = dict(variant=variant, n_cams=2, img_h=16, img_w=8, conv1_ch=4, conv1_k=2, conv2_ch=6, conv2_k=2,
                conv3_k=2, vocab=32, text_len=3, d_model=16, n_heads=2, d_ff=24, backbone_layers=1, dit_layers=2,
                chunk_k=5, act_dim=8, state_dim=5, hist_h=12, hist_ch=5, hist_k=3, flow_steps=3, n_experts=3,
                top_k=2)
    base.update(kw)
    return PolicyConfig(**base)
