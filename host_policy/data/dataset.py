"""Demonstrations for training: §5 LeRobot datasets read through lerobot's LeRobotDataset, filtered, split by
episode, with their camera frames decoded once into a cache at the model's image size.

The data root is one dataset (its meta/info.json), or a folder of them: `make demos` writes one dataset per task
(out/demos/<task>/, <task>_ood/ ...), and out/demos is then the training's root: every sub-folder holding a
meta/info.json is a part, in name order (the demo pipeline's cache/ and unfinished *.partial/ folders are not).
The parts' frames are concatenated (rows part by part), their instructions merged into one task table; an
episode is named by its part and its LeRobot episode_index.

Episode filter (documented contract with the recorder, meta/tao_episodes.jsonl, one JSON object per episode,
keyed by "episode_index", else by line order): an episode is used iff its record exists and says neither
"failed": true nor "flagged": true nor "success": false, and its "variant" (when given) is one of the configured
variants (default "id": evaluation's OOD settings are never trained on). Without the side file every episode is
used and a warning says so. Every exclusion is counted by reason and reported.

Split: per task, episodes are ordered by a hash of (split_seed, [part,] episode_index) and the first
ceil(val_fraction * n) of them (at least one when the task has two or more) are the validation episodes. The split
depends on neither the order of the dataset nor its other episodes.

Chunks: frame t of an episode supervises a_{t:t+K} (the `action` rows t..t+K-1) and F*_{t:t+K} (the recorded
observation.wrench rows t..t+K-1); rows past the episode's end repeat its last row (the expert holds at the end).

Image cache: every frame of every camera, decoded with lerobot's own video decoder (the frames a LeRobotDataset
item holds) and resized by the observation builder, as uint8 [N, cams, img_h, img_w, 3] in one file under the
cache directory, named by the dataset's content hash and the image size. Built once (the first run, rank 0),
written to a temporary name and renamed, so an interrupted build is never taken for a finished one.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import warnings

import numpy as np

from . import schema
from .normalize import Stats
from .observation import ObservationBuilder, ObservationSpec, resize_image, tokenize

CACHE_VERSION = 1  # bump when the decode / resize path changes


@dataclasses.dataclass
class Episode:
    index: int  # LeRobot episode_index (in its part)
    task: str  # instruction (LeRobot task string)
    start: int  # first row in the frame arrays
    length: int  # frames
    record: dict  # its meta/tao_episodes.jsonl entry ({} without the side file)
    part: str = ""  # the dataset it is in, a sub-folder of the data root ("" when the root is one dataset)

    @property
    def key(self) -> str:
        return f"{self.part}:{self.index}" if self.part else str(self.index)

    @property
    def task_name(self) -> str:
        return self.record.get("task", self.task)


def dataset_hash(root: str) -> str:
    """sha256 over every file of the dataset (relative path, size, bytes), in sorted order."""
    h = hashlib.sha256()
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames.sort()
        for name in sorted(filenames):
            path = os.path.join(dirpath, name)
            rel = os.path.relpath(path, root)
            h.update(f"{rel}\0{os.path.getsize(path)}\0".encode())
            with open(path, "rb") as f:
                for block in iter(lambda: f.read(1 << 20), b""):
                    h.update(block)
    return h.hexdigest()


def dataset_roots(root: str) -> list[str]:
    """The datasets of a data root (module doc): [root] itself, or its sub-folders that are datasets."""
    root = os.path.abspath(root)
    if os.path.isfile(os.path.join(root, "meta", "info.json")):
        return [root]
    subs = sorted(os.path.join(root, n) for n in (os.listdir(root) if os.path.isdir(root) else [])
                  if not n.endswith(".partial") and os.path.isfile(os.path.join(root, n, "meta", "info.json")))
    if not subs:
        raise FileNotFoundError(f"{root} is not a LeRobot dataset (no meta/info.json) nor a folder of them; "
                                "write one with `make demos` or `python -m host_policy.data.synthetic`")
    return subs


def content_hash(roots: list[str]) -> str:
    """dataset_hash of one dataset; of several, a sha256 over their names and hashes."""
    if len(roots) == 1:
        return dataset_hash(roots[0])
    h = hashlib.sha256()
    for r in roots:
        h.update(f"{os.path.basename(r)}\0{dataset_hash(r)}\0".encode())
    return h.hexdigest()


def _excluded_reason(rec: dict | None, variants) -> str | None:
    if rec is None:
        return "no record in tao_episodes.jsonl"
    if rec.get("failed"):
        return "failed"
    if rec.get("flagged"):
        return "flagged"
    if rec.get("success") is False:
        return "unsuccessful"
    if variants is not None and "variant" in rec and rec["variant"] not in variants:
        return f"variant {rec['variant']}"
    return None


class DemoSet:
    """The frames of a §5 dataset in memory (every non-image feature), its episodes and their filter verdicts."""

    def __init__(self, root: str, variants=("id",), log=print):
        os.environ.setdefault("HF_HUB_OFFLINE", "1")
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        self.root = os.path.abspath(root)
        self.roots = dataset_roots(self.root)
        self.variants = tuple(variants) if variants is not None else None
        self.parts = []  # (name, LeRobotDataset) in row order
        self.task_strings: dict[int, str] = {}  # global task index -> instruction
        cols_all = []
        for r in self.roots:
            name = os.path.basename(r) if r != self.root else ""
            ds = LeRobotDataset(f"local/{name or 'tao_demos'}", root=r)
            schema.check_features(ds.meta.features)
            if ds.meta.fps != schema.FPS:
                raise ValueError(f"{r}: dataset fps {ds.meta.fps}, the schema has {schema.FPS}")
            cols = ds.hf_dataset.with_format("numpy")[:]
            order = np.argsort(cols["index"], kind="stable")
            cols = {k: cols[k][order] for k in cols}
            ids = {}  # this part's task index -> the global one (instructions shared by parts merge)
            for t, i in zip(ds.meta.tasks.index, ds.meta.tasks["task_index"]):
                known = [g for g, s_ in self.task_strings.items() if s_ == str(t)]
                ids[int(i)] = known[0] if known else len(self.task_strings)
                self.task_strings.setdefault(ids[int(i)], str(t))
            cols["task_index"] = np.array([ids[int(i)] for i in cols["task_index"]], np.int64)
            cols["part"] = np.full(len(order), len(self.parts), np.int64)
            self.parts.append((name, ds))
            cols_all.append(cols)
        keys = set(cols_all[0])
        for r, c in zip(self.roots, cols_all):
            if set(c) != keys:
                raise ValueError(f"{r}: columns {sorted(c)} differ from {sorted(keys)} ({self.roots[0]})")
        self.frames = {k: np.concatenate([c[k] for c in cols_all]) for k in keys}
        self.lerobot = self.parts[0][1] if len(self.parts) == 1 else None  # the one dataset, when it is one
        n = len(self.frames["part"])
        for k in schema.VECTOR_FEATURES:
            if not np.all(np.isfinite(self.frames[k])):
                rows = (~np.isfinite(self.frames[k])).reshape(n, -1).any(axis=1)
                bad = sorted({(self.parts[p][0], int(e)) for p, e in
                              zip(self.frames["part"][rows], self.frames["episode_index"][rows])})
                raise ValueError(f"{k} has non-finite values in episodes {bad[:10]} (part, episode_index)")
        for k in (schema.CONTACT, schema.FORCE_CRITICAL, schema.CYCLE):
            self.frames[k] = self.frames[k].reshape(-1)
        records = [self._read_records(r, log) for r in self.roots]
        self.segments = self._segments()  # (part, episode_index, start row, end row) of every episode
        self.episodes: list[Episode] = []
        self.excluded: dict[str, int] = {}
        for part, idx, s, e in self.segments:
            name = self.parts[part][0]
            fi = self.frames["frame_index"][s:e]
            if not np.array_equal(fi, np.arange(e - s)):
                raise ValueError(f"{name} episode {idx}: frame_index is not 0..{e - s - 1} in order")
            task_ids = np.unique(self.frames["task_index"][s:e])
            if len(task_ids) != 1:
                raise ValueError(f"{name} episode {idx} has {len(task_ids)} instructions; one per episode expected")
            recs = records[part]
            rec = recs.get(idx) if recs is not None else {}
            reason = _excluded_reason(rec, variants) if recs is not None else None
            if reason:
                self.excluded[reason] = self.excluded.get(reason, 0) + 1
                continue
            self.episodes.append(Episode(idx, self.task_strings[int(task_ids[0])], int(s), int(e - s), rec or {},
                                         name))
        if not self.episodes:
            raise ValueError(f"{self.root}: no episode passes the filter (excluded: {self.excluded})")
        if self.excluded:
            log(f"[data] {len(self.episodes)} episodes used, excluded: "
                + ", ".join(f"{n} {r}" for r, n in sorted(self.excluded.items())))

    def _segments(self) -> list[tuple[int, int, int, int]]:
        part, ep = self.frames["part"], self.frames["episode_index"]
        change = np.r_[True, (part[1:] != part[:-1]) | (ep[1:] != ep[:-1])]
        starts = np.flatnonzero(change)
        ends = np.r_[starts[1:], len(ep)]
        return [(int(part[s]), int(ep[s]), int(s), int(e)) for s, e in zip(starts, ends)]

    def content_hash(self) -> str:
        """The data's identity (image cache name, checkpoints, the weights' manifest)."""
        return content_hash(self.roots)

    @staticmethod
    def _read_records(root: str, log) -> dict[int, dict] | None:
        path = os.path.join(root, schema.EPISODES_FILE)
        if not os.path.exists(path):
            warnings.warn(f"{path} missing: every episode is used (no failed-episode filter)")
            return None
        out = {}
        with open(path) as f:
            for line_no, line in enumerate(f):
                if not line.strip():
                    continue
                try:
                    rec = json.loads(line)
                except json.JSONDecodeError as e:
                    raise ValueError(f"{path}:{line_no + 1}: {e}") from e
                out[int(rec.get("episode_index", line_no))] = rec
        return out

    @property
    def n_frames(self) -> int:
        return len(self.frames["part"])

    def split(self, val_fraction: float, split_seed: int = 0) -> tuple[list[Episode], list[Episode]]:
        """(train, validation) episodes, split per task as the module docstring says."""
        by_task: dict[str, list[Episode]] = {}
        for ep in self.episodes:
            by_task.setdefault(ep.task, []).append(ep)
        train, val = [], []
        for task in sorted(by_task):
            eps = sorted(by_task[task], key=lambda e: hashlib.sha256(f"{split_seed}:{e.key}".encode()).digest())
            n_val = min(len(eps) - 1, max(1, math.ceil(val_fraction * len(eps)))) if val_fraction > 0 else 0
            val += eps[:n_val]
            train += eps[n_val:]
        return sorted(train, key=lambda e: e.start), sorted(val, key=lambda e: e.start)

    # -- images ------------------------------------------------------------------------------------------------
    def image_cache(self, spec: ObservationSpec, cache_dir: str, build: bool = True, progress: bool = True,
                    content_hash: str | None = None) -> np.ndarray:
        """uint8 memmap [n_frames, cams, img_h, img_w, 3] in row order. build=False: wait for nothing, only open
        (the caller made sure rank 0 built it)."""
        key = content_hash or self.content_hash()
        name = f"images_v{CACHE_VERSION}_{key[:16]}_{spec.img_h}x{spec.img_w}_{'-'.join(spec.cameras)}.u8"
        path = os.path.join(cache_dir, name)
        shape = (self.n_frames, len(spec.cameras), spec.img_h, spec.img_w, 3)
        if not os.path.exists(path):
            if not build:
                raise FileNotFoundError(f"image cache {path} not built")
            os.makedirs(cache_dir, exist_ok=True)
            tmp = f"{path}.tmp.{os.getpid()}"
            out = np.lib.format.open_memmap(tmp, mode="w+", dtype=np.uint8, shape=shape)
            self._decode_into(out, spec, progress)
            out.flush()
            del out
            os.replace(tmp, path)
        arr = np.load(path, mmap_mode="r")
        if arr.shape != shape:
            raise ValueError(f"image cache {path} has shape {arr.shape}, expected {shape}")
        return arr

    def _decode_into(self, out: np.ndarray, spec: ObservationSpec, progress: bool) -> None:
        from lerobot.datasets.video_utils import decode_video_frames
        from tqdm import tqdm

        def builder_image(img):  # the observation builder's resize (ObservationBuilder.image), before any stats
            return resize_image(img, spec.img_h, spec.img_w)

        keys = [f"observation.images.{c}" for c in spec.cameras]
        bar = tqdm(total=self.n_frames, desc="decoding camera frames", unit="frame", disable=not progress,
                   leave=False)
        for part, idx, s, e in self.segments:
            ds = self.parts[part][1]
            meta = ds.meta
            ep = meta.episodes[idx]
            ts = self.frames["timestamp"][s:e].astype(np.float64)
            for c, key in enumerate(keys):
                if meta.features[key]["dtype"] == "video":
                    path = ds.root / meta.get_video_file_path(idx, key)
                    t0 = ep[f"videos/{key}/from_timestamp"]
                    for b in range(0, e - s, 128):  # blocks: bounded memory for long episodes
                        q = [float(t0 + t) for t in ts[b:b + 128]]
                        fr = decode_video_frames(path, q, ds.tolerance_s, ds.video_backend)  # [n, 3, H, W] in [0,1]
                        u8 = np.rint(fr.numpy().transpose(0, 2, 3, 1) * 255.0).astype(np.uint8)
                        for j, img in enumerate(u8):
                            out[s + b + j, c] = builder_image(img)
                else:  # image features (PNG in parquet): the LeRobotDataset item
                    local0 = int(self.frames["index"][s])  # the part's own row of the episode's first frame
                    for j in range(s, e):
                        img = ds[local0 + j - s][key].numpy().transpose(1, 2, 0)
                        out[j, c] = builder_image(np.rint(img * 255.0).astype(np.uint8))
            bar.update(e - s)
        bar.close()


class TrainFrames:
    """Batches of training samples (model inputs through the observation builder, normalised targets) for a set
    of episodes. Sample i is frame rows[i]; every array is indexed by the dataset's row."""

    def __init__(self, demos: DemoSet, episodes: list[Episode], builder: ObservationBuilder, images: np.ndarray,
                 chunk_k: int):
        self.demos, self.episodes, self.builder, self.images, self.k = demos, episodes, builder, images, chunk_k
        f = demos.frames
        self.rows = np.concatenate([np.arange(e.start, e.start + e.length) for e in episodes]).astype(np.int64)
        self.ep_end = np.zeros(demos.n_frames, np.int64)
        for e in episodes:
            self.ep_end[e.start:e.start + e.length] = e.start + e.length - 1
        spec = builder.spec
        self.tokens = {i: tokenize(t, spec.text_len, spec.vocab) for i, t in demos.task_strings.items()}
        self.f = f

    def __len__(self) -> int:
        return len(self.rows)

    def contact(self) -> np.ndarray:
        return self.f[schema.CONTACT][self.rows]

    def batch(self, sample_ids: np.ndarray) -> dict:
        """numpy batch: images, text, wrench, wrench_hist, state (model inputs), actions [B, K, A] and
        forces [B, K, 6] (normalised; forces are the raw F*, the loss gates them by contact), contact [B],
        force_critical [B], row [B]."""
        f, b = self.f, self.builder
        rows = self.rows[np.asarray(sample_ids)]
        chunk = np.minimum(rows[:, None] + np.arange(self.k)[None, :], self.ep_end[rows][:, None])  # [B, K]
        text = np.stack([self.tokens[int(t)] for t in f["task_index"][rows]])
        out = b.build_batch(f[schema.STATE][rows], f[schema.WRENCH][rows], f[schema.WINDOW][rows],
                            self.images[rows], text)
        out["actions"] = b.actions(f[schema.ACTION][chunk])
        out["forces"] = b.wrench(f[schema.WRENCH][chunk])
        out["contact"] = f[schema.CONTACT][rows].astype(np.float32)
        out["force_critical"] = f[schema.FORCE_CRITICAL][rows].astype(np.float32)
        out["row"] = rows
        return out


def training_stats(demos: DemoSet, episodes: list[Episode]) -> Stats:
    """Normalisation statistics from the given (training) episodes only."""
    rows = np.concatenate([np.arange(e.start, e.start + e.length) for e in episodes])
    f = demos.frames
    return Stats.compute(f[schema.STATE][rows], f[schema.ACTION][rows], f[schema.WRENCH][rows],
                         f[schema.CONTACT][rows], n_episodes=len(episodes))
