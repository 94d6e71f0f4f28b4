"""The training loop of both stages (paper Sec. IV-C): one process, or one per rank under torchrun (DDP).

Stage "base" (stage 1): the no-force network — backbone f^vl, DiT, action head — trained from scratch on every
task's demonstrations with the action flow-matching loss (it stands in for the paper's pretrained GR00T N1.5).
Stage "adapt" (stage 2): a new network of the configured fusion, initialised from the base run's final weights
(backbone, DiT and heads copied; force encoders and fusion fresh, F-FiLM's last layer zero so the policy starts
as the base), the backbone frozen (no gradient, not in the optimiser), the composite loss of eq. 8 with the
contact-causal force target, force-attentive modality dropout in force-critical frames. Adaptation uses the base
run's normalisation statistics (its DiT was trained on them).

Determinism: every random draw of step s on rank r comes from a generator seeded by (seed, s, r); the data order
of epoch e from (seed, e); the initialisation from seed. A run is bit-reproducible on CPU for a fixed thread
count, and resuming from a checkpoint (model, optimiser, schedule, step) continues exactly where it stopped.

Run directory <out>/<name>/: config.json, stats.json, steps.csv, eval.csv, epochs.csv, loss.png,
checkpoints/last.pt, final.pt, and the exported bundle <name>.taow / .stats.json / .manifest.json.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import sys
import time

import numpy as np
import torch
import torch.distributed as dist

from host_policy.data.dataset import DemoSet, TrainFrames, training_stats
from host_policy.data.normalize import Stats
from host_policy.data.observation import ObservationBuilder, ObservationSpec
from host_policy.model.policy import TaoForcePolicy
from taohil.env import commit_id

from . import metrics
from .config import TrainConfig
from .dropout import modality_masks

CKPT_VERSION = 1
EVAL_SEED = 0x7A0F  # fixed noise of every validation: evaluations of one run are comparable
PLOT_EVERY_S = 120.0  # loss.png is redrawn at a validation at most this often (and always at the end)


@dataclasses.dataclass
class Dist:
    rank: int = 0
    world: int = 1
    local_rank: int = 0
    device: torch.device = torch.device("cpu")

    @property
    def main(self) -> bool:
        return self.rank == 0

    def barrier(self) -> None:
        if self.world > 1:
            dist.barrier()


def setup_distributed(device: str | None = None) -> Dist:
    """torchrun's environment (RANK, WORLD_SIZE, LOCAL_RANK) -> a process group: nccl on CUDA, gloo on CPU.
    Without torchrun: one process. device None: CUDA when present."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank, local = int(os.environ.get("RANK", "0")), int(os.environ.get("LOCAL_RANK", "0"))
    use_cuda = torch.cuda.is_available() if device is None else device.startswith("cuda")
    dev = torch.device(f"cuda:{local}" if use_cuda else "cpu")
    if use_cuda:
        torch.cuda.set_device(dev)
    if world > 1 and not dist.is_initialized():
        if os.environ.get("MASTER_ADDR", "127.0.0.1") in ("127.0.0.1", "localhost"):
            os.environ.setdefault("GLOO_SOCKET_IFNAME", "lo")  # loopback only (DEVELOPERS.md)
        dist.init_process_group("nccl" if use_cuda else "gloo")
    return Dist(rank, world, local, dev)


def _generator(seed: int, step: int, rank: int) -> torch.Generator:
    s = np.random.SeedSequence([seed, step, rank]).generate_state(2, np.uint64)
    return torch.Generator().manual_seed(int(s[0] >> np.uint64(1)))


def _epoch_order(seed: int, epoch: int, n: int) -> np.ndarray:
    return np.random.default_rng(np.random.SeedSequence([seed, 0xE90C, epoch])).permutation(n)


def lr_factor(step: int, cfg: TrainConfig) -> float:
    """Linear warm-up over warmup_steps, then cosine decay to min_lr_ratio at `steps`."""
    o = cfg.optim
    if step < o.warmup_steps:
        return (step + 1) / o.warmup_steps
    p = (step - o.warmup_steps) / max(1, o.total_steps - o.warmup_steps)
    return o.min_lr_ratio + (1.0 - o.min_lr_ratio) * 0.5 * (1.0 + math.cos(math.pi * min(1.0, p)))


def _sha256_file(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


# -- the network of a stage -----------------------------------------------------------------------------------
def build_policy(cfg: TrainConfig, base_state: dict | None = None) -> TaoForcePolicy:
    """The network of cfg with its trainable set: base stage everything (the backbone too); adapt stage everything
    but the backbone, initialised from base_state (the base run's state_dict). A head whose loss weight is 0 is
    frozen (it gets no gradient)."""
    torch.manual_seed(cfg.run.seed)
    pol = TaoForcePolicy(cfg.model, lambda_force=cfg.loss.lambda_force, lambda_contact=cfg.loss.lambda_contact)
    if cfg.stage == "base":
        pol.freeze_backbone(False)
    else:
        if base_state is None:
            raise ValueError("the adapt stage needs the base run's weights")
        own = pol.state_dict()
        needed = [k for k in own if k.startswith(("backbone.", "dit."))]
        missing = [k for k in needed if k not in base_state or base_state[k].shape != own[k].shape]
        if missing:
            raise ValueError(f"the base weights do not fit this network (sizes differ): {missing[:5]}")
        copy = {k: v for k, v in base_state.items() if k in own and v.shape == own[k].shape
                and not k.startswith("fusion.")}
        pol.load_state_dict({**own, **copy})
        pol.freeze_backbone(True)
    if cfg.loss.lambda_force == 0:
        pol.dit.head_f.requires_grad_(False)
    if cfg.loss.lambda_contact == 0:
        pol.contact_head.requires_grad_(False)
    return pol


def _to_torch(batch: dict, device: torch.device) -> dict:
    out = {}
    for k, v in batch.items():
        if k == "row":
            continue
        t = torch.from_numpy(np.ascontiguousarray(v))
        out[k] = t.to(device, non_blocking=True)
    return out


@torch.no_grad()
def evaluate(policy: TaoForcePolicy, frames: TrainFrames, sample_ids: np.ndarray, cfg: TrainConfig,
             device: torch.device) -> dict:
    """Validation on fixed frames with fixed noise: flow-matching losses (action; force over contact frames only),
    contact BCE and accuracy (p >= 0.5 vs c_t), and sampled chunks (N Euler steps, noise.py seeds) against the
    demonstration in physical units: joint MSE [rad^2], gripper MSE [m^2], force MSE over contact frames [N^2]
    (force components of F^d vs c_t F*)."""
    policy.eval()
    sums = dict(act=0.0, force_c=0.0, bce=0.0, acc=0.0, q=0.0, grip=0.0, f=0.0)
    n, n_c = 0, 0
    st = frames.builder.stats
    a_std = torch.as_tensor(st.action_std, device=device)
    w_scale = torch.as_tensor(st.wrench_scale[:3], device=device)
    for i in range(0, len(sample_ids), cfg.run.eval_batch):
        ids = sample_ids[i:i + cfg.run.eval_batch]
        b = _to_torch(frames.batch(ids), device)
        g = torch.Generator().manual_seed(EVAL_SEED + i)
        terms = policy.loss_terms(b, generator=g)
        c = b["contact"]
        out = policy.predict_chunk(b, [EVAL_SEED + i + j for j in range(len(ids))])
        da = (out["actions"] - b["actions"]) * a_std  # physical units
        df = (out["forces"][..., :3] - c[:, None, None] * b["forces"][..., :3]) * w_scale
        sums["act"] += float(terms["act"].sum())
        sums["force_c"] += float((terms["force"] * c).sum())
        sums["bce"] += float(terms["contact"].sum())
        sums["acc"] += float(((terms["logit"] >= 0).float() == c).float().sum())
        sums["q"] += float((da[..., :-1] ** 2).mean(dim=(1, 2)).sum())
        sums["grip"] += float((da[..., -1] ** 2).mean(dim=1).sum())
        sums["f"] += float(((df ** 2).mean(dim=(1, 2)) * c).sum())
        n += len(ids)
        n_c += int(c.sum())
    nc = max(n_c, 1)
    return {"val_act": sums["act"] / n, "val_force_contact": sums["force_c"] / nc if n_c else float("nan"),
            "val_contact_bce": sums["bce"] / n, "val_contact_acc": sums["acc"] / n, "val_q_mse_rad2": sums["q"] / n,
            "val_gripper_mse_m2": sums["grip"] / n,
            "val_f_mse_contact_N2": sums["f"] / nc if n_c else float("nan"), "val_frames": n,
            "val_contact_frames": n_c}


def eval_subset(frames: TrainFrames, n: int) -> np.ndarray:
    """n evenly spaced samples (all of them when there are fewer)."""
    if len(frames) <= n:
        return np.arange(len(frames))
    return np.linspace(0, len(frames) - 1, n).round().astype(np.int64)


# -- the run --------------------------------------------------------------------------------------------------
@dataclasses.dataclass
class RunResult:
    run_dir: str
    final: dict  # last validation
    steps_done: int
    wall_s: float
    samples_per_s: float
    bundle: str | None  # the exported .taow
    policy: TaoForcePolicy | None = None  # this rank's network at the end (on the CPU)
    demos: DemoSet | None = None  # the dataset as loaded (a suite passes it on)


def load_base(init_from: str, out_root: str) -> tuple[dict, dict, str]:
    """(state_dict, checkpoint dict, path) of a base run given by name (under out_root) or checkpoint path."""
    path = init_from if os.path.isfile(init_from) else os.path.join(out_root, init_from, "final.pt")
    if not os.path.isfile(path):
        raise FileNotFoundError(f"base weights {path} not found: train the base run first")
    ck = torch.load(path, map_location="cpu", weights_only=False)
    return ck["model"], ck, path


def train(cfg: TrainConfig, data_root: str, out_root: str, *, init: str | None = None, resume: bool = True,
          stop_after: int | None = None, cache_dir: str | None = None, progress: bool = True,
          export: bool = True, parity: bool = True, device: str | None = None, command: str | None = None,
          plots: bool = True, demos: DemoSet | None = None, commit: str | None = None, log=print) -> RunResult:
    """Train one variant. stop_after: stop after that many steps as if interrupted (the schedule still spans
    cfg.optim.total_steps); a later call with resume=True continues. demos: the dataset already loaded (a suite
    or a test reuses it; it must be data_root read with cfg.data.variants). commit: the code's commit for the
    manifest (default: HEAD now, at the start: the tree may change while a long run trains)."""
    commit = commit or commit_id()
    d = setup_distributed(device)
    torch.set_num_threads(cfg.run.threads)
    say = log if d.main else (lambda *a, **k: None)
    run_dir = os.path.join(out_root, cfg.name)
    ckpt_dir = os.path.join(run_dir, "checkpoints")
    if d.main:
        os.makedirs(ckpt_dir, exist_ok=True)
    d.barrier()
    t_start = time.time()

    # data: filter, split by episode, statistics (train split; adapt: the base's), image cache (rank 0 builds)
    if demos is None or demos.variants != tuple(cfg.data.variants):
        demos = DemoSet(data_root, variants=cfg.data.variants, log=say)
    train_eps, val_eps = demos.split(cfg.data.val_fraction, cfg.data.split_seed)
    content_hash = demos.content_hash()
    base_state, base_ck, base_path = None, None, None
    if cfg.stage == "adapt":
        base_state, base_ck, base_path = load_base(init or cfg.init_from, out_root)
        stats = Stats.from_dict(base_ck["stats"])
        if base_ck.get("dataset_hash") != content_hash:
            say(f"[train] note: the base run was trained on dataset {str(base_ck.get('dataset_hash'))[:12]}, "
                f"this one is {content_hash[:12]}")
    else:
        stats = training_stats(demos, train_eps)
    spec = ObservationSpec.for_policy(cfg.model, cfg.data.hist_stride)
    builder = ObservationBuilder(spec, stats)
    cache_dir = cache_dir or os.path.join(out_root, "cache")
    if d.main:
        images = demos.image_cache(spec, cache_dir, progress=progress, content_hash=content_hash)
    d.barrier()
    if not d.main:
        images = demos.image_cache(spec, cache_dir, build=False, content_hash=content_hash)
    train_set = TrainFrames(demos, train_eps, builder, images, cfg.model.chunk_k)
    val_set = TrainFrames(demos, val_eps, builder, images, cfg.model.chunk_k) if val_eps else None
    val_ids = eval_subset(val_set, cfg.run.eval_frames) if val_set is not None else None
    say(f"[train] {cfg.name}: {len(train_eps)} train / {len(val_eps)} val episodes, {len(train_set)} train frames, "
        f"world {d.world} on {d.device}, {cfg.run.threads} thread(s) per process")

    # network, optimiser, schedule
    pol = build_policy(cfg, base_state).to(d.device)
    params = [p for p in pol.parameters() if p.requires_grad]
    opt = torch.optim.AdamW(params, lr=cfg.optim.lr, betas=cfg.optim.betas, weight_decay=cfg.optim.weight_decay)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: lr_factor(s, cfg))
    model = pol
    if d.world > 1:
        model = torch.nn.parallel.DistributedDataParallel(
            pol, device_ids=[d.local_rank] if d.device.type == "cuda" else None)

    cfg_doc = cfg.to_dict()
    cfg_hash = hashlib.sha256(json.dumps(cfg_doc, sort_keys=True).encode()).hexdigest()
    logs = {"steps": metrics.CsvLog(os.path.join(run_dir, "steps.csv"), metrics.STEP_FIELDS),
            "eval": metrics.CsvLog(os.path.join(run_dir, "eval.csv"), metrics.EVAL_FIELDS),
            "epochs": metrics.CsvLog(os.path.join(run_dir, "epochs.csv"), metrics.EVAL_FIELDS)}
    start, acc = 0, _Acc()
    last = os.path.join(ckpt_dir, "last.pt")
    if resume and os.path.exists(last):
        ck = torch.load(last, map_location="cpu", weights_only=False)
        if ck["config_sha256"] != cfg_hash:
            raise ValueError(f"{last} was written by another configuration; remove the run directory or resume "
                             "with the same config")
        pol.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optimizer"])
        sched.load_state_dict(ck["scheduler"])
        start, acc = ck["step"], _Acc(**ck["acc"])
        say(f"[train] {cfg.name}: resuming at step {start} from {last}")
    if d.main:
        for lg in logs.values():  # a resumed run keeps its rows up to the checkpoint, a fresh one starts empty
            lg.truncate_after(start)
        with open(os.path.join(run_dir, "config.json"), "w") as f:
            json.dump(cfg_doc, f, indent=1)
        with open(os.path.join(run_dir, "stats.json"), "w") as f:
            f.write(stats.to_json())

    world_batch = cfg.optim.batch_size * d.world
    steps_per_epoch = max(1, len(train_set) // world_batch)
    end = cfg.optim.total_steps if stop_after is None else min(cfg.optim.total_steps, stop_after)
    amp = cfg.run.amp == "bf16" and d.device.type == "cuda"
    bar = None
    if d.main and progress:
        from tqdm import tqdm
        bar = tqdm(total=cfg.optim.total_steps, initial=start, desc=cfg.name, unit="step", dynamic_ncols=True)
    final, t_loop, samples, t_plot = {}, time.time(), 0, time.time()
    title = f"{cfg.name} ({cfg.model.variant.name}, stage {cfg.stage})"
    for step in range(start, end):
        epoch, pos = divmod(step, steps_per_epoch)
        order = _epoch_order(cfg.run.seed, epoch, len(train_set))
        if len(order) < world_batch:  # tiny sets: wrap around
            order = np.resize(order, world_batch)
        lo = pos * world_batch + d.rank * cfg.optim.batch_size
        ids = order[lo:lo + cfg.optim.batch_size]
        t0 = time.time()
        batch = _to_torch(train_set.batch(ids), d.device)
        g = _generator(cfg.run.seed, step, d.rank)
        keep = modality_masks(batch["force_critical"], pol.backbone.n_image_tokens, cfg.model.state_dim,
                              cfg.dropout, g)
        pol.train()
        with torch.autocast("cuda", dtype=torch.bfloat16, enabled=amp):
            loss, parts = model(batch, generator=g, keep=keep)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        gnorm = torch.nn.utils.clip_grad_norm_(params, cfg.optim.grad_clip) if cfg.optim.grad_clip > 0 else \
            torch.zeros(())
        opt.step()
        sched.step()
        vals = torch.stack([loss.detach(), parts["act"], parts["force"], parts["contact"]]).float()
        if d.world > 1:
            dist.all_reduce(vals)
            vals /= d.world
        vals = vals.cpu().tolist()
        samples += world_batch
        acc.add(vals)
        if d.main:
            logs["steps"].append({"step": step + 1, "epoch": (step + 1) / steps_per_epoch,
                                  "lr": sched.get_last_lr()[0], "loss": vals[0], "act": vals[1], "force": vals[2],
                                  "contact": vals[3], "grad_norm": float(gnorm),
                                  "samples_per_s": world_batch / max(time.time() - t0, 1e-9)})
        done = step + 1
        epoch_end = done % steps_per_epoch == 0
        if done % cfg.run.eval_every == 0 or epoch_end or done == cfg.optim.total_steps:
            if d.main and val_set is not None:
                final = evaluate(pol, val_set, val_ids, cfg, d.device)
                row = {"step": done, "epoch": done / steps_per_epoch, **acc.means(), **final}
                logs["eval"].append(row)
                if epoch_end:
                    logs["epochs"].append(row)
                if plots and time.time() - t_plot > PLOT_EVERY_S:
                    metrics.plot_losses(run_dir, title)
                    t_plot = time.time()
                if bar is not None:
                    bar.write(f"[{cfg.name}] step {done} epoch {done / steps_per_epoch:.2f}: train loss "
                              f"{acc.means()['train_loss']:.4f}, val act {final['val_act']:.4f}, force(contact) "
                              f"{final['val_force_contact']:.4f}, contact acc {final['val_contact_acc']:.3f}")
            acc = _Acc()
            d.barrier()
        if done % cfg.run.ckpt_every == 0 or done == end:
            if d.main:
                _save_atomic({"version": CKPT_VERSION, "config_sha256": cfg_hash, "step": done,
                              "model": pol.state_dict(), "optimizer": opt.state_dict(),
                              "scheduler": sched.state_dict(), "acc": dataclasses.asdict(acc)}, last)
            d.barrier()
        if bar is not None:
            bar.update(1)
            if done % cfg.run.log_every == 0:
                bar.set_postfix(loss=f"{vals[0]:.4f}", act=f"{vals[1]:.4f}", force=f"{vals[2]:.4f}",
                                contact=f"{vals[3]:.3f}", lr=f"{sched.get_last_lr()[0]:.2e}")
    if bar is not None:
        bar.close()
    for lg in logs.values():
        lg.close()
    wall = time.time() - t_start
    sps = samples / max(time.time() - t_loop, 1e-9)
    bundle = None
    if d.main and val_set is not None and plots:
        metrics.plot_losses(run_dir, title)
    if end == cfg.optim.total_steps and d.main:
        if not final and val_set is not None:
            final = metrics.read_csv(os.path.join(run_dir, "eval.csv"))[-1]
        _save_atomic({"version": CKPT_VERSION, "model": pol.state_dict(), "config": cfg_doc,
                      "stats": stats.to_dict(), "spec": spec.to_dict(), "dataset_hash": content_hash,
                      "step": end}, os.path.join(run_dir, "final.pt"))
        if export:
            from .export import export_run
            manifest = {
                "name": cfg.name, "variant": cfg.model.variant.name, "stage": cfg.stage, "control": cfg.control,
                "description": cfg.description, "seed": cfg.run.seed, "commit": commit,
                "command": command or " ".join(sys.argv),
                "dataset": {"root": demos.root, "parts": [n for n, _ in demos.parts if n], "sha256": content_hash,
                            "train_episodes": len(train_eps),
                            "val_episodes": len(val_eps), "train_frames": len(train_set),
                            "val_frames": len(val_set) if val_set is not None else 0,
                            "excluded_episodes": demos.excluded},
                "init_from": {"path": base_path, "sha256": _sha256_file(base_path)} if base_path else None,
                "final_validation": final, "config": cfg_doc,
                "training": {"steps": end, "world_size": d.world, "device": str(d.device),
                             "threads_per_process": cfg.run.threads, "wall_s": round(wall, 1),
                             "samples_per_s": round(sps, 1), "torch": torch.__version__},
            }
            bundle = export_run(pol.cpu(), spec, stats, cfg, manifest, run_dir,
                                val_set if parity else None, log=say)
    d.barrier()
    return RunResult(run_dir, final, end, wall, sps, bundle, pol.cpu(), demos)


@dataclasses.dataclass
class _Acc:
    """Running sums of the training terms since the last validation (kept in checkpoints)."""

    n: int = 0
    loss: float = 0.0
    act: float = 0.0
    force: float = 0.0
    contact: float = 0.0

    def add(self, vals) -> None:
        self.n += 1
        self.loss += vals[0]
        self.act += vals[1]
        self.force += vals[2]
        self.contact += vals[3]

    def means(self) -> dict:
        n = max(self.n, 1)
        return {"train_loss": self.loss / n, "train_act": self.act / n, "train_force": self.force / n,
                "train_contact": self.contact / n}


def _save_atomic(obj, path: str) -> None:
    tmp = f"{path}.tmp.{os.getpid()}"
    torch.save(obj, tmp)
    os.replace(tmp, path)
