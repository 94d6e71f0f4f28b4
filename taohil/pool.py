"""Episodes in parallel as Ray tasks: run a list of episode specs, cache each result on disk, resume.

    from taohil.pool import Spec, run
    specs = [Spec(f"pump/id/{seed:06d}", {"task": "pump", "seed": seed}) for seed in seeds(DEMO, 50)]
    records = run(specs, record_episode, cache="out/demos/cache")               # local Ray, one task per core
    records = run(specs, record_episode, cache=..., address="auto")             # join a running Ray cluster
    records = run(specs, record_episode, cache=..., workers=0)                  # in this process, one by one

``fn(params, workdir) -> dict`` runs one episode: ``params`` is the spec's JSON-serialisable dict, ``workdir``
(``<cache>/<key>/``) a folder of its own for what the episode leaves on disk, the return value a JSON-serialisable
result. ``fn`` must be a module-level function (Ray ships it to the workers by reference). Each HIL episode runs
in a network namespace of its own (:func:`taohil.episode.run_isolated`), so parallel episodes never hear each
other's LCM or udp CAN traffic; the pool itself knows nothing about episodes.

Cache: ``<cache>/<key>/result.json`` = {key, params, params_sha, ok, result, error, attempts, wall_s}, written
atomically by the driver once the episode is over. ``run`` skips a spec whose result.json is ok with the same
params (an interrupted sweep resumes where it stopped; a changed spec runs again); an episode whose ``fn``
raised is retried ``retries`` times, then recorded with ok = False and the traceback (never dropped).
A Ray cluster (``address``) needs the repository, its build and .venv at the same path on every node, and
``cache`` on a file system they share.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import time
import traceback
from typing import Callable


@dataclasses.dataclass(frozen=True)
class Spec:
    key: str        # unique within a sweep; the cache folder (may contain '/')
    params: dict    # JSON-serialisable: everything that decides the episode


def params_sha(params: dict) -> str:
    return hashlib.sha256(json.dumps(params, sort_keys=True).encode()).hexdigest()


def record_path(cache: str, key: str) -> str:
    return os.path.join(cache, key, "result.json")


def cached(cache: str, spec: Spec) -> dict | None:
    """The cached record of `spec` if it completed with these very params, else None."""
    try:
        with open(record_path(cache, spec.key)) as f:
            rec = json.load(f)
    except (OSError, ValueError):
        return None
    return rec if rec.get("ok") and rec.get("params_sha") == params_sha(spec.params) else None


def _write_record(cache: str, rec: dict) -> None:
    path = record_path(cache, rec["key"])
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = f"{path}.{os.getpid()}.tmp"
    with open(tmp, "w") as f:
        json.dump(rec, f, indent=1, sort_keys=True)
    os.replace(tmp, path)


def run_one(fn: Callable[[dict, str], dict], spec: Spec, cache: str, retries: int) -> dict:
    """One spec, with retries: the record (not yet written). Runs in a Ray worker or in this process."""
    workdir = os.path.abspath(os.path.join(cache, spec.key))
    os.makedirs(workdir, exist_ok=True)
    t0 = time.monotonic()
    rec = {"key": spec.key, "params": spec.params, "params_sha": params_sha(spec.params), "ok": False,
           "result": None, "error": None, "attempts": 0}
    for attempt in range(retries + 1):
        rec["attempts"] = attempt + 1
        try:
            rec["result"] = fn(spec.params, workdir)
            rec["ok"], rec["error"] = True, None
            break
        except Exception:  # the episode failed to run (not: the task failed): say why, retry, then record it
            rec["error"] = traceback.format_exc(limit=8)
    rec["wall_s"] = round(time.monotonic() - t0, 3)
    return rec


def _init_ray(address: str | None, workers: int):
    import ray
    if ray.is_initialized():
        return ray, False
    if address:
        ray.init(address=address, log_to_driver=False)
    else:
        # Local: the head and its workers on loopback only (DEVELOPERS.md), no dashboard; the object store holds
        # only the small result dicts.
        ray.init(_node_ip_address="127.0.0.1", include_dashboard=False, num_cpus=workers, log_to_driver=False,
                 object_store_memory=200 * 1024 * 1024)
    return ray, True


def run(specs: list[Spec], fn: Callable[[dict, str], dict], cache: str, *, workers: int | None = None,
        address: str | None = None, resume: bool = True, retries: int = 1, cpus_per_episode: float = 1.0,
        on_record: Callable[[dict], None] | None = None, progress: str | None = "episodes") -> list[dict]:
    """Run every spec (cached ones only when `resume` is False); the records in the order of `specs`.

    workers: local Ray with this many logical CPUs (default: os.cpu_count()); 0 runs them one by one in this
    process, without Ray. address: a Ray cluster to join instead (``"auto"``, ``"ray://host:10001"``).
    on_record(record) is called in the driver as each episode completes (cached ones first); the workers go on
    meanwhile, so it may do real work (taohil.demos writes a task's dataset as soon as its last episode is in).
    """
    keys = [s.key for s in specs]
    if len(set(keys)) != len(keys):
        raise ValueError("duplicate spec keys")
    cache = os.path.abspath(cache)
    records: dict[str, dict] = {}
    todo = []
    for s in specs:
        rec = cached(cache, s) if resume else None
        if rec is not None:
            records[s.key] = rec
        else:
            todo.append(s)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(specs), initial=len(records), desc=progress, unit="ep", dynamic_ncols=True)
    def report_cached() -> None:
        for k in keys:
            if k in records and on_record:
                on_record(records[k])

    def done(rec: dict) -> None:
        _write_record(cache, rec)
        records[rec["key"]] = rec
        if on_record:
            on_record(rec)
        if bar is not None:
            bar.update(1)

    try:
        if not todo or (workers == 0 and not address):
            report_cached()
            for s in todo:
                done(run_one(fn, s, cache, retries))
        else:
            ray, owner = _init_ray(address, workers or os.cpu_count() or 1)
            try:
                remote = ray.remote(num_cpus=cpus_per_episode, max_retries=0)(run_one)
                pending = {remote.remote(fn, s, cache, retries): s for s in todo}
                report_cached()  # while the workers start on the rest
                while pending:
                    ready, _ = ray.wait(list(pending), num_returns=1)
                    for ref in ready:
                        s = pending.pop(ref)
                        try:
                            rec = ray.get(ref)
                        except Exception:  # the worker itself died (OOM, killed): recorded like a failure
                            rec = {"key": s.key, "params": s.params, "params_sha": params_sha(s.params),
                                   "ok": False, "result": None, "error": traceback.format_exc(limit=8),
                                   "attempts": 1, "wall_s": None}
                        done(rec)
            finally:
                if owner:
                    ray.shutdown()
    finally:
        if bar is not None:
            bar.close()
    return [records[k] for k in keys]
