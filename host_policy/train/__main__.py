"""python -m host_policy.train: train one variant (--config) or the whole suite (--suite); works unchanged under
`torchrun --nproc-per-node N --master-addr 127.0.0.1 -m host_policy.train ...`.

    python -m host_policy.train --config tao_force --data out/demos --out out/train [--preset tiny] [--set k=v]
    python -m host_policy.train --suite --data out/demos --out out/train [--only base,tao_force] [--preset gpu]
"""
from __future__ import annotations

import argparse
import sys

from . import config as config_mod


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m host_policy.train", description=__doc__.splitlines()[0])
    what = ap.add_mutually_exclusive_group(required=True)
    what.add_argument("--config", help="a variant config: name in host_policy/train/configs/ or a path")
    what.add_argument("--suite", action="store_true", help="every variant of the suite, base first (make train)")
    ap.add_argument("--only", help="suite: comma-separated subset of the variants, in suite order")
    ap.add_argument("--data", required=True, help="the LeRobot dataset root (§5 schema)")
    ap.add_argument("--out", required=True, help="output root: one run directory per variant")
    ap.add_argument("--preset", help="a preset merged over the config(s): tiny, gpu, or a path")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="override a config value (TOML syntax), e.g. --set optim.steps=200")
    ap.add_argument("--init", help="adapt stage: the base run (name under --out, or a final.pt path)")
    ap.add_argument("--no-resume", action="store_true", help="start over even if a checkpoint exists")
    ap.add_argument("--stop-after", type=int, help="stop after this many steps as if interrupted (resume later)")
    ap.add_argument("--cache-dir", help="decoded-image cache (default OUT/cache)")
    ap.add_argument("--device", choices=["cpu", "cuda"], help="default: CUDA when present")
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("--no-export", action="store_true", help="skip writing the weight-file bundle")
    ap.add_argument("--no-parity", action="store_true", help="export without the C-vs-torch check (no C engine)")
    a = ap.parse_args(argv)
    command = "python -m host_policy.train " + " ".join(argv if argv is not None else sys.argv[1:])
    kw = dict(resume=not a.no_resume, stop_after=a.stop_after, cache_dir=a.cache_dir, progress=not a.no_progress,
              export=not a.no_export, parity=not a.no_parity, device=a.device, command=command)
    try:
        if a.suite:
            from .suite import run_suite
            only = a.only.split(",") if a.only else None
            run_suite(a.data, a.out, preset=a.preset, overrides=a.set, only=only, **kw)
        else:
            from .trainer import train
            cfg = config_mod.load(a.config, a.preset, a.set)
            train(cfg, a.data, a.out, init=a.init, **kw)
    except (ValueError, FileNotFoundError) as e:
        print(f"python -m host_policy.train: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
