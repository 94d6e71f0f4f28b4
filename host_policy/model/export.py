"""Export a TAO-Force policy to the C engine's weight file, and check the file with the C loader.

    python -m host_policy.model.export OUT.taow [--variant FFILM] [--checkpoint state_dict.pt] [--seed 0]

Without --checkpoint the network is freshly initialised (F-FiLM and adaLN-Zero layers zero, as at the start of
adaptation). With one, it is a torch state_dict saved by `torch.save(policy.state_dict(), path)` for the default
configuration of the chosen variant.
"""
from __future__ import annotations

import argparse
import sys

import torch

from .config import Fusion, PolicyConfig
from .policy import TaoForcePolicy
from .weights import to_bytes


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m host_policy.model.export", description=__doc__.splitlines()[0])
    ap.add_argument("out", help="weight file to write (.taow)")
    ap.add_argument("--variant", default="FFILM", choices=[v.name for v in Fusion])
    ap.add_argument("--checkpoint", help="torch state_dict to export (default: fresh initialisation)")
    ap.add_argument("--seed", type=int, default=0, help="torch seed of the fresh initialisation")
    ap.add_argument("--no-check", action="store_true", help="do not load the file back through the C engine")
    args = ap.parse_args(argv)
    torch.manual_seed(args.seed)
    pol = TaoForcePolicy(PolicyConfig(variant=Fusion[args.variant]))
    if args.checkpoint:
        pol.load_state_dict(torch.load(args.checkpoint, map_location="cpu", weights_only=True))
    buf = to_bytes(pol)
    with open(args.out, "wb") as f:
        f.write(buf)
    print(f"{args.out}: {pol.cfg.variant.name}, {len(pol.state_dict())} tensors, {len(buf)} bytes")
    if not args.no_check:
        from .c_backend import Engine
        eng = Engine(buf, expect=pol.cfg)
        print(f"C engine accepted it ({eng.nbytes / 2**20:.1f} MiB once loaded)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
