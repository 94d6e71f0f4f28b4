"""The policy weight file: the one format torch writes and the C engine (cengine/src/format.c) reads.

Version 1, every integer little-endian, every offset in bytes:
  0   char[8]  magic "TAOFPOLW"
  8   u32      version (1)
  12  u32      n_config: number of u32 configuration words (27 in version 1, the fields of config.CONFIG_FIELDS)
  16  u32      n_tensors
  20  u32      reserved, 0
  24  u64      data_offset: start of the tensor data, a multiple of 64
  32  u64      file_bytes: total size of the file, trailer included
  40  u32[n_config] configuration
  ..  n_tensors table entries of 96 bytes:
        char[64] name (NUL-terminated, NUL-padded), u32 dtype (1 = float32), u32 ndim (1..4),
        u32[4] dims (unused ones 0), u64 offset from data_offset (a multiple of 64; increasing in table order)
  data_offset.. the tensors, float32 row-major (torch's layout), zero padding between them
  file_bytes-4  u32 CRC-32 (IEEE 802.3, reflected, poly 0xEDB88320, the zlib one) of every byte before it.
The names and shapes are the torch state_dict's; the C engine derives the exact expected set from the
configuration and rejects a file with a missing, extra, duplicated or mis-shaped tensor.
"""
from __future__ import annotations

import struct
import zlib

import numpy as np

from .config import CONFIG_FIELDS, PolicyConfig

# torch is imported by the writer and load_into only: reading a file (from_bytes) needs numpy alone.

MAGIC = b"TAOFPOLW"
WEIGHTS_VERSION = 1
DTYPE_F32 = 1
NAME_BYTES = 64
ENTRY_BYTES = 96
HEADER_BYTES = 40
ALIGN = 64


def _align(n: int) -> int:
    return (n + ALIGN - 1) // ALIGN * ALIGN


def to_bytes(policy) -> bytes:
    """Serialise a TaoForcePolicy with the default backbone (the only one the C engine has)."""
    import torch
    from .backbone import SmallVLBackbone
    if not isinstance(policy.backbone, SmallVLBackbone):
        raise ValueError("only SmallVLBackbone policies can be exported to the C engine")
    cfg = policy.cfg
    tensors = [(name, t.detach().cpu().to(torch.float32).contiguous().numpy())
               for name, t in policy.state_dict().items()]
    table_end = HEADER_BYTES + 4 * len(CONFIG_FIELDS) + ENTRY_BYTES * len(tensors)
    data_offset = _align(table_end)
    entries, blobs, off = [], [], 0
    for name, a in tensors:
        raw = name.encode("ascii")
        if len(raw) >= NAME_BYTES or not 1 <= a.ndim <= 4:
            raise ValueError(f"tensor {name!r} {a.shape} does not fit the format")
        dims = list(a.shape) + [0] * (4 - a.ndim)
        entries.append(struct.pack("<64sII4IQ", raw, DTYPE_F32, a.ndim, *dims, off))
        blob = a.astype("<f4").tobytes()
        blobs.append(blob + b"\0" * (_align(len(blob)) - len(blob)))
        off += _align(len(blob))
    file_bytes = data_offset + off + 4
    head = struct.pack("<8sIIIIQQ", MAGIC, WEIGHTS_VERSION, len(CONFIG_FIELDS), len(tensors), 0, data_offset,
                       file_bytes)
    body = head + struct.pack(f"<{len(CONFIG_FIELDS)}I", *cfg.to_words()) + b"".join(entries)
    body += b"\0" * (data_offset - len(body)) + b"".join(blobs)
    return body + struct.pack("<I", zlib.crc32(body))


def save(policy, path: str) -> None:
    with open(path, "wb") as f:
        f.write(to_bytes(policy))


def from_bytes(buf: bytes) -> tuple[PolicyConfig, dict[str, np.ndarray]]:
    """Parse and check a weight file (for tools and tests; the C loader applies the full set of checks).
    Any malformed input raises ValueError with the reason."""
    try:
        return _parse(bytes(buf))
    except ValueError:
        raise
    except (struct.error, UnicodeDecodeError, TypeError, OverflowError) as e:
        raise ValueError(f"malformed weight file: {e}") from e


def _parse(buf: bytes) -> tuple[PolicyConfig, dict[str, np.ndarray]]:
    if len(buf) < HEADER_BYTES + 4:
        raise ValueError(f"weight file truncated: {len(buf)} bytes")
    magic, ver, n_cfg, n_t, _, data_offset, file_bytes = struct.unpack_from("<8sIIIIQQ", buf, 0)
    if magic != MAGIC:
        raise ValueError("not a TAO-Force weight file (bad magic)")
    if ver != WEIGHTS_VERSION:
        raise ValueError(f"weight file version {ver}, this reader knows {WEIGHTS_VERSION}")
    if file_bytes != len(buf):
        raise ValueError(f"weight file truncated or padded: header says {file_bytes} bytes, got {len(buf)}")
    if zlib.crc32(buf[:-4]) != struct.unpack_from("<I", buf, len(buf) - 4)[0]:
        raise ValueError("weight file checksum mismatch")
    if n_cfg != len(CONFIG_FIELDS):
        raise ValueError(f"configuration block has {n_cfg} words, version 1 has {len(CONFIG_FIELDS)}")
    cfg = PolicyConfig.from_words(struct.unpack_from(f"<{n_cfg}I", buf, HEADER_BYTES))
    out, pos = {}, HEADER_BYTES + 4 * n_cfg
    for _ in range(n_t):
        raw, dtype, ndim, *rest = struct.unpack_from("<64sII4IQ", buf, pos)
        if dtype != DTYPE_F32 or not 1 <= ndim <= 4:
            raise ValueError(f"tensor entry at {pos}: dtype {dtype}, ndim {ndim}")
        dims, off = rest[:ndim], rest[4]
        n = int(np.prod(dims, dtype=np.int64))
        if data_offset + off + 4 * n > len(buf) - 4:
            raise ValueError(f"tensor entry at {pos}: data runs past the end of the file")
        name = raw.rstrip(b"\0").decode("ascii")
        if name in out:
            raise ValueError(f"tensor {name!r} appears twice")
        out[name] = np.frombuffer(buf, "<f4", n, data_offset + off).reshape(dims)
        pos += ENTRY_BYTES
    return cfg, out


def load_into(policy, buf: bytes) -> None:
    import torch
    cfg, tensors = from_bytes(buf)
    if cfg != policy.cfg:
        raise ValueError(f"weight file is for {cfg}, the policy is {policy.cfg}")
    policy.load_state_dict({k: torch.from_numpy(v.copy()) for k, v in tensors.items()})
