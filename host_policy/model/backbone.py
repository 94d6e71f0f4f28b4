"""The visual-language backbone f^vl_theta(o_t, l) -> z^vl_t (paper Sec. IV-B), frozen during adaptation.

`Backbone` is the interface: anything that maps camera images and instruction tokens to [B, T_vl, d_model] tokens
can be plugged in (e.g. a wrapper around GR00T N1.5's Eagle VLM with a projection to d_model). `SmallVLBackbone`
is the default that runs on these CPUs and has a C twin: a patchifying conv encoder shared by the cameras
(kernel = stride, so every output pixel is one image token) plus byte-token embeddings, mixed by transformer
encoder layers.
"""
from __future__ import annotations

import abc

import torch
from torch import nn

from .config import PolicyConfig
from .layers import LN_EPS, EncoderBlock, gelu


class Backbone(nn.Module, abc.ABC):
    """images [B, n_cams, C, H, W] in [0, 1], text [B, text_len] int64 -> z_vl [B, n_vl_tokens, d_model]."""

    n_tokens: int
    n_image_tokens: int  # the first n_image_tokens of z_vl are visual (modality dropout masks those)
    d_model: int

    @abc.abstractmethod
    def forward(self, images: torch.Tensor, text: torch.Tensor) -> torch.Tensor: ...


class SmallVLBackbone(Backbone):
    def __init__(self, cfg: PolicyConfig):
        super().__init__()
        d = cfg.d_model
        self.n_tokens, self.n_image_tokens, self.d_model = cfg.n_vl_tokens, cfg.n_cams * cfg.tokens_per_cam, d
        self.conv1 = nn.Conv2d(cfg.img_c, cfg.conv1_ch, cfg.conv1_k, stride=cfg.conv1_k)
        self.conv2 = nn.Conv2d(cfg.conv1_ch, cfg.conv2_ch, cfg.conv2_k, stride=cfg.conv2_k)
        self.conv3 = nn.Conv2d(cfg.conv2_ch, d, cfg.conv3_k, stride=cfg.conv3_k)
        self.img_pos = nn.Parameter(torch.randn(cfg.n_cams * cfg.tokens_per_cam, d) * 0.02)  # camera + pixel
        self.tok_emb = nn.Embedding(cfg.vocab, d)
        self.text_pos = nn.Parameter(torch.randn(cfg.text_len, d) * 0.02)
        self.layers = nn.ModuleList(EncoderBlock(d, cfg.n_heads, cfg.d_ff) for _ in range(cfg.backbone_layers))
        self.ln_out = nn.LayerNorm(d, eps=LN_EPS)

    def forward(self, images: torch.Tensor, text: torch.Tensor) -> torch.Tensor:
        b, n_cams = images.shape[:2]
        x = images.flatten(0, 1)  # [B*cams, C, H, W]
        x = self.conv3(gelu(self.conv2(gelu(self.conv1(x)))))  # [B*cams, D, h, w]
        img = x.flatten(2).transpose(1, 2).reshape(b, -1, self.d_model)  # [B, cams*h*w, D], cam-major, row-major
        z = torch.cat([img + self.img_pos, self.tok_emb(text) + self.text_pos], dim=1)
        for layer in self.layers:
            z = layer(z)
        return self.ln_out(z)

