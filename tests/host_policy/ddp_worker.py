"""Run by test_training.py under torchrun (2 processes, gloo): a few tiny adaptation steps, then each rank saves
the weights it holds. Arguments: DATASET OUT BASE_FINAL_PT CACHE_DIR."""
import json
import os
import sys

import torch

from host_policy.train import config as C
from host_policy.train.trainer import train


def main(data, out, base, cache):
    cfg = C.load("tao_force", "tiny", ["optim.steps=4", "optim.batch_size=8"])
    r = train(cfg, data, out, init=base, cache_dir=cache, export=False, plots=False, progress=False,
              log=lambda *a, **k: None)
    rank, world = int(os.environ["RANK"]), int(os.environ["WORLD_SIZE"])
    torch.save(r.policy.state_dict(), os.path.join(out, f"rank{rank}.pt"))
    with open(os.path.join(out, f"rank{rank}.json"), "w") as f:
        json.dump({"world": world, "steps": r.steps_done}, f)


if __name__ == "__main__":
    main(*sys.argv[1:5])
