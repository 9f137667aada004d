"""Run a study's cases on Dask: plate builds first (one per configuration), then the cases.

By default a ``distributed.LocalCluster`` on this machine (one single-threaded
worker process per core, each with a memory limit); ``scheduler`` names an
existing cluster (``tcp://HOST:PORT``) instead, with no other change. Each
plate configuration is one task (its digest in the task key), each case one
task depending on its plate; finished cases are journalled by the client as
they arrive (see :mod:`.store`). Dask reruns the tasks of a worker that dies;
a killed study resumes from its journal (``resume=True``).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from tqdm import tqdm

from .case import run_cases, split_case
from .isolation_case import isolator_case
from .plate_cache import cached_path, ensure_plate, is_cached, plate_config
from .sampling import make_cases
from .spec import StudyError, StudySpec
from .store import StudyStore, check_location


@dataclass
class StudyRun:
    """What a run did: counts, wall time and the consolidated store."""

    store_path: Path
    n_cases: int
    n_done: int
    n_failed: int
    n_skipped: int  # finished in an earlier run (resume)
    n_plates_built: int
    wall_time_s: float


def case_inputs(spec: StudySpec) -> list[dict[str, Any]]:
    """The task input of every case (see :mod:`.case`)."""
    out = []
    for i, values in enumerate(make_cases(spec)):
        varied_plate, varied_cmg, varied_analysis, varied_cluster = split_case(values)
        fixed_plate, fixed_cmg, fixed_analysis, fixed_cluster = split_case(
            {**{f"plate.{k}": v for k, v in spec.plate.items()}, **{f"cmg.{k}": v for k, v in spec.cmg.items()},
             **{f"analysis.{k}": v for k, v in spec.analysis.items()},
             **{f"cluster.{k}": v for k, v in spec.cluster.items()}})
        out.append({
            "case_id": i, "values": values,
            "plate": fixed_plate + varied_plate, "plate_config": spec.plate_config,
            "cmg": {**fixed_cmg, **varied_cmg}, "cmg_file": spec.cmg_file,
            "analysis": {**fixed_analysis, **varied_analysis},
            "cluster": {**fixed_cluster, **varied_cluster}, "cluster_file": spec.cluster_file,
            "disturbance_file": spec.disturbance_file,
            "angles_deg": list(spec.angles_deg), "outputs": list(spec.outputs),
            **isolator_case(spec, values),
        })
    return out


def check_files(spec: StudySpec) -> None:
    """Study-level inputs, checked before any case runs: the ``plate_config`` file as a plate configuration
    and the ``cmg_file`` as CMG parameters (each on its own, without the cases' keys); StudyError naming it."""
    import cmg
    from fem.config import ConfigError

    if spec.plate_config:
        try:
            plate_config([], spec.plate_config)
        except (ConfigError, ValueError, OSError) as exc:
            raise StudyError(f"study.plate_config '{spec.plate_config}': {exc}") from None
    if spec.cmg_file:
        try:
            cmg.CMGParams.from_toml(spec.cmg_file)
        except (ValueError, KeyError, TypeError, OSError) as exc:
            raise StudyError(f"study.cmg_file '{spec.cmg_file}': {exc}") from None


def check_memory_limit(text: str) -> str:
    """The local cluster's ``--memory-limit``: 'auto' or a size Dask reads (4GiB, 500MB, 2e9); StudyError else."""
    if str(text).strip().lower() == "auto":
        return "auto"
    try:
        from dask.utils import parse_bytes

        n = parse_bytes(str(text))
    except (ValueError, TypeError, OverflowError):
        n = None
    if n is None or not 0 < n <= 1 << 60:
        raise StudyError(f"--memory-limit '{text}': expected 'auto' or a memory size per worker such as 4GiB, "
                         "500MB or 2e9 (bytes, at most 1 EiB)")
    return str(text)


def check_keys(spec: StudySpec, cases: list[dict[str, Any]]) -> None:
    """Refuse unknown plate or CMG keys before anything runs (bad values are per-case failures)."""
    import cmg
    from fem.config import ConfigError

    valid = set(cmg.CMGParams.valid_keys())
    for key in spec.varied_keys + tuple(f"cmg.{k}" for k in spec.cmg) + tuple(f"plate.{k}" for k in spec.plate):
        ns, sub = key.split(".", 1)
        if ns == "cmg" and sub not in valid:
            raise StudyError(f"key {key!r}: unknown CMG parameter; valid keys are cmg.<{', '.join(sorted(valid))}>")
    if spec.cluster_file and cases:
        from pipelines.cluster_config import ClusterError

        from .case import cluster_of

        for key, value in cases[0]["cluster"].items():
            try:
                cluster_of({**cases[0], "cluster": {key: value}})
            except ClusterError as exc:
                if "unknown" in str(exc) or "not a table" in str(exc):
                    raise StudyError(str(exc)) from exc
    seen: set[str] = set()
    for c in cases:
        for item in c["plate"]:
            k = item.split("=", 1)[0]
            if k in seen:
                continue
            seen.add(k)
            try:
                plate_config([item], c["plate_config"])
            except ConfigError as exc:
                text = str(exc)
                if any(w in text.lower() for w in ("unknown", "list index", "not a table")):
                    raise StudyError(f"key 'plate.{k}': {text}") from exc


def run_study(spec: StudySpec, out: str | Path, *, cache: str | Path, scheduler: str | None = None,
              workers: int | None = None, memory_limit: str = "auto", resume: bool = False,
              yes: bool = False, progress: bool = True, connect_timeout_s: float = 10.0,
              processes: bool = True,
              on_result: Callable[[dict], None] | None = None) -> StudyRun:
    """Run (or resume) ``spec`` into the study folder ``out``; returns the run summary.

    Everything that can be checked is checked before the folder is touched:
    ``memory_limit``, the ``plate_config`` and ``cmg_file`` files, the ``cache`` folder, the case count (``max_cases`` unless
    ``yes``), unknown keys, the folder (and on resume every journal part), and the
    scheduler connection; only then are cases journalled. ``processes=False``
    runs the local cluster's workers as threads of this process (quick to start; for tests).
    ``workers=0`` (no ``scheduler``) uses no Dask at all: the plates are built and the cases run in this
    process, plate by plate, journalled as they finish (the quickest on a small machine for short studies).
    """
    t_start = time.perf_counter()
    memory_limit = check_memory_limit(memory_limit)
    check_files(spec)
    cases = case_inputs(spec)
    if len(cases) > spec.max_cases and not yes:
        raise StudyError(f"the study has {len(cases)} cases, more than study.max_cases = {spec.max_cases}: "
                         "pass --yes to run it anyway (or raise study.max_cases)")
    check_keys(spec, cases)
    cache = Path(cache).resolve()
    check_location(cache, "--cache", "the plate cache")  # else every case would fail in its plate build
    # plate configurations, validated on the client: an invalid one fails its cases, not the study
    digest_of: dict[int, str] = {}
    bad_plate: dict[int, str] = {}
    known: dict[tuple, tuple[str, str]] = {}  # (config file, --set strings) -> (digest, error): one check per plate
    for c in cases:
        key = (c["plate_config"], *c["plate"])
        if key not in known:
            try:
                known[key] = (plate_config(c["plate"], c["plate_config"]).digest(), "")
            except Exception as exc:  # ConfigError: a bad plate value for this case
                known[key] = ("", f"plate configuration: {exc}")
        digest, error = known[key]
        if error:
            bad_plate[c["case_id"]] = error
        else:
            digest_of[c["case_id"]] = digest
    if workers is not None and workers < 0:
        raise StudyError(f"--workers {workers}: expected 0 (no Dask: run in this process) or a number of workers")
    serial = workers == 0
    if serial and scheduler:
        raise StudyError("--workers 0 runs the study in this process: it takes no --scheduler")
    store = StudyStore(out)
    store.check(spec, resume)
    client, cluster = (None, None) if serial else _client(scheduler, workers, memory_limit, connect_timeout_s,
                                                          processes)
    try:
        finished = store.open(spec, len(cases), resume)
        pending = [c for c in cases if c["case_id"] not in finished]
        n_failed = 0
        groups: dict[str, list[dict]] = {}
        failed_now = []
        for c in pending:
            if c["case_id"] in bad_plate:
                failed_now.append({"case_id": c["case_id"], "status": "failed", "wall_time_s": 0.0,
                                   "outputs": {}, "error": bad_plate[c["case_id"]]})
            else:
                groups.setdefault(digest_of[c["case_id"]], []).append(c)
        if failed_now:
            store.record_cases(failed_now, {})
            n_failed = len(failed_now)
        tally = _Tally(store, digest_of, len(pending) - n_failed, len(cases), len(finished) + n_failed, progress,
                       on_result)
        if serial:
            _run_here(groups, cache, len(pending), tally)
        else:
            _run_on_dask(client, groups, cache, len(pending), spec.name, spec.digest()[:8], tally)
        n_done, n_failed_here, n_built = tally.close()
        n_failed += n_failed_here
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    path = store.consolidate(spec, cases)
    return StudyRun(path, len(cases), n_done, n_failed, len(finished), n_built, time.perf_counter() - t_start)


def chunk_size(n_pending: int, n_workers: int) -> int:
    """Cases per task: about 8 tasks per worker (load balance, progress, little lost on a kill), at most 25."""
    return max(1, min(25, n_pending // (8 * max(n_workers, 1))))


def _chunks(items: list, size: int) -> list[list]:
    return [items[i:i + size] for i in range(0, len(items), size)]


def _n_workers(client) -> int:
    try:
        return max(1, len(client.scheduler_info().get("workers", {})))
    except Exception:  # scheduler info unavailable: assume one worker
        return 1


def _client(scheduler: str | None, workers: int | None, memory_limit: str, timeout_s: float = 10.0,
            processes: bool = True):
    """A Dask client on ``scheduler`` or on a new local cluster (returned too, to close it)."""
    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:
        raise StudyError("studies need Dask: pip install -e .[study]") from exc
    if scheduler:
        try:
            return Client(scheduler, timeout=f"{timeout_s}s"), None
        except (OSError, TimeoutError, ValueError) as exc:
            raise StudyError(f"--scheduler {scheduler}: cannot connect ({exc})") from exc
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=processes, memory_limit=memory_limit,
                           dashboard_address=None, silence_logs=40)
    return Client(cluster), cluster


class _Tally:
    """Journals each finished task (a plate build or a chunk of cases) and counts; drives the progress bar."""

    def __init__(self, store: StudyStore, digest_of: dict[int, str], n_pending: int, n_total: int, n_before: int,
                 progress: bool, on_result):
        self.store, self.digest_of, self.n_pending, self.on_result = store, digest_of, n_pending, on_result
        self.done = self.failed = self.built = 0
        self.bar = tqdm(total=n_total, initial=n_before, desc="study", unit="case", disable=not progress)

    def add(self, res) -> None:
        if isinstance(res, dict):  # a plate build
            self.store.record_plate(res)
            self.built += bool(res.get("built"))
            return
        self.store.record_cases(res, self.digest_of)
        for r in res:
            if r["status"] == "done":
                self.done += 1
            else:
                self.failed += 1
            if self.on_result is not None:
                self.on_result(r)
        self.bar.set_postfix_str(f"done {self.done} failed {self.failed} "
                                 f"remaining {self.n_pending - self.done - self.failed}", refresh=False)
        self.bar.update(len(res))

    def close(self) -> tuple[int, int, int]:
        self.bar.close()
        return self.done, self.failed, self.built


def _cached_plate(cache: Path, digest: str) -> dict[str, Any] | None:
    """The `ensure_plate` record of a plate already in the cache (nothing to build), else None."""
    if not is_cached(cache, digest):
        return None
    return {"digest": digest, "path": str(cached_path(cache, digest)), "built": False, "build_time_s": 0.0, "error": ""}


def _run_on_dask(client, groups: dict[str, list[dict]], cache: Path, n_pending: int, name: str, tag: str,
                 tally: _Tally) -> None:
    """Each plate not cached built by one task, its cases in chunks that depend on it (task keys named by the
    study ``name`` and its digest ``tag``); results journalled as they arrive."""
    from distributed import as_completed

    futures = []
    for d, members in groups.items():
        plate: Any = _cached_plate(cache, d)
        if plate is None:
            plate = client.submit(ensure_plate, members[0]["plate"], members[0]["plate_config"], str(cache),
                                  key=f"plate-{d[:16]}-{tag}", pure=False)
            futures.append(plate)
        for chunk in _chunks(members, chunk_size(n_pending, _n_workers(client))):
            futures.append(client.submit(run_cases, chunk, plate, key=f"cases-{name}-{chunk[0]['case_id']}-{tag}",
                                         pure=False))
    for fut in as_completed(futures):
        tally.add(fut.result())


def _run_here(groups: dict[str, list[dict]], cache: Path, n_pending: int, tally: _Tally) -> None:
    """``--workers 0``: each plate built (or taken from the cache) in this process, then its cases, in chunks
    journalled as they finish (the same records as the Dask path)."""
    for d, members in groups.items():
        plate = _cached_plate(cache, d)
        if plate is None:
            plate = ensure_plate(members[0]["plate"], members[0]["plate_config"], str(cache))
            tally.add(plate)
        for chunk in _chunks(members, chunk_size(n_pending, 1)):
            tally.add(run_cases(chunk, plate))
