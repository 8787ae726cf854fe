"""Running a sweep on Dask: a local cluster or an existing scheduler, one task per run (a run
that finished before is skipped, a failed one records its error without stopping the others, a
run whose worker dies is given to another worker), and ``sweep.json``, the sweep's record."""

from __future__ import annotations

import json
import logging
import os
import re
import time
import traceback
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from saht.runs import rundir
from saht._version import __version__
from saht.core.errors import ConfigError, SahtError
from saht.runs.experiment import run_experiment
from saht.core.files import write_json
from saht.runs.config import RunConfig, run_name
from saht.studies.sweep.spec import SweepSpec, _same_run, import_modules, is_finished

__all__ = [
    "CONNECT_TIMEOUT",
    "SCHEDULER_CONFIG",
    "SWEEP_FORMAT_VERSION",
    "WORKER_CONFIG",
    "local_cluster",
    "run_sweep",
    "run_task",
    "scheduler_address",
]

SWEEP_FORMAT_VERSION = 1
#: Seconds ``--scheduler`` waits to reach an existing Dask scheduler before giving up.
CONNECT_TIMEOUT = 5.0
_ADDRESS = re.compile(r"^(?:(?:tcp|tls|ws|wss|ucx|inproc)://)?\[?[A-Za-z0-9_.:-]+\]?:(\d{1,5})/?$")

#: Dask configuration of the workers saht starts: keep glibc's own malloc trim threshold (Dask's
#: nanny otherwise sets ``MALLOC_TRIM_THRESHOLD_=65536``, which made numpy-heavy runs 1.8× slower).
WORKER_CONFIG: dict[str, Any] = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}

#: Dask configuration of the scheduler saht starts: a worker holds no more runs than it has
#: threads, so that a run waits for the first free worker and runs queued behind one on a worker
#: that dies are not blamed for its death.
SCHEDULER_CONFIG: dict[str, Any] = {"distributed.scheduler.worker-saturation": 1.0}

log = logging.getLogger("saht.studies.sweep")


def local_cluster(workers: int | None = None, allowed_failures: int = 3, **kwargs: Any):
    """A Dask LocalCluster of ``workers`` processes (one per core by default), one thread each,
    with glibc's malloc trim threshold (see :data:`WORKER_CONFIG`).

    Args:
        workers: number of worker processes; the number of usable cores if None.
        allowed_failures: how many worker deaths a run survives before it is recorded as failed.
        **kwargs: passed on to :class:`distributed.LocalCluster`.
    """
    from dask import config as dask_config
    from distributed import LocalCluster

    n = workers if workers is not None else _cores()
    if n < 1:
        raise ConfigError(f"workers must be >= 1, got {n}")
    settings = {
        **WORKER_CONFIG,
        **SCHEDULER_CONFIG,
        "distributed.scheduler.allowed-failures": allowed_failures,
    }
    kwargs.setdefault("dashboard_address", ":0")  # any free port: no clash with other clusters
    with dask_config.set(settings):
        return LocalCluster(n_workers=n, threads_per_worker=1, processes=True, **kwargs)


def _cores() -> int:
    """Cores this process may use."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def _worker_name() -> str | None:
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return None


def _error(err: BaseException) -> dict[str, str]:
    return {
        "type": type(err).__name__,
        "message": str(err),
        "traceback": "".join(traceback.format_exception(err)),
    }


def _one_line(error: dict[str, str]) -> str:
    return f"{error['type']}: {error['message']}".splitlines()[0]


def _fail(config: RunConfig, error: dict[str, str], record: dict[str, Any]) -> dict[str, Any]:
    config.run_dir.mkdir(parents=True, exist_ok=True)
    write_json(config.run_dir / "error.json", error)
    return {**record, "status": "failed", "error": _one_line(error)}


def _execute(config: RunConfig, figures: bool = True) -> None:
    """Run ``config``, resuming from its newest checkpoint if an earlier attempt left one (its
    figures drawn at the end unless ``figures`` is False)."""
    from saht.runs.checkpoint import latest_checkpoint
    from saht.runs.experiment import resume_experiment

    out = config.run_dir
    if config.checkpoint_every and _same_run(config) and latest_checkpoint(out / "checkpoints") is not None:
        resume_experiment(out, progress=False, figures=figures)
    else:  # the sweep owns its run directories: what an earlier attempt left is replaced
        run_experiment(config, progress=False, overwrite=True, figures=figures)


def run_task(run: dict[str, Any], imports: list[str], figures: bool = True) -> dict[str, Any]:
    """Run one configuration in a worker: skip it if finished, else run it (its figures drawn
    unless ``figures`` is False); never raises.

    Returns:
        ``{"status": "done" | "skipped" | "failed", "wall_seconds", "error", "worker"}``; a
        failed run also writes ``error.json`` (type, message, traceback) in its directory.
    """
    start = time.perf_counter()
    config = RunConfig.from_dict(run)
    record: dict[str, Any] = {"status": "done", "error": None, "worker": _worker_name()}
    try:
        import_modules(imports)
        if is_finished(config):
            return {**record, "status": "skipped", "wall_seconds": 0.0}
        _execute(config, figures)
    except (Exception, SystemExit) as err:  # a failing run is recorded, the others go on
        return _fail(config, _error(err), {**record, "wall_seconds": time.perf_counter() - start})
    (config.run_dir / "error.json").unlink(missing_ok=True)
    return {**record, "wall_seconds": time.perf_counter() - start}


@contextmanager
def _connect(workers: int | None, scheduler: str | None, client: Any) -> Iterator[Any]:
    """The Dask client to use: the given one, one of an existing cluster, or a local cluster."""
    from distributed import Client

    if client is not None:
        _check_workers(client)
        yield client
    elif scheduler is not None:
        with _remote_client(scheduler_address(scheduler)) as remote:
            _check_workers(remote)
            yield remote
    else:
        _quiet_nannies()
        with local_cluster(workers) as cluster, Client(cluster) as local:
            yield local


class _StillAliveFilter(logging.Filter):
    """Drops Dask's nanny warning "Worker process still alive after 4.0 seconds, killing"."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not str(record.msg).startswith("Worker process still alive after")


def _quiet_nannies() -> None:
    """Before saht starts its own local cluster: Dask's nannies will not warn that a worker
    process they stop is "still alive after 4.0 seconds, killing". They stop the workers when
    the sweep closes its cluster (and may finish after ``close`` returns), when every run has
    finished and been recorded, so the warning, printed at the end of sweeps on a loaded machine,
    says nothing. Every other message of theirs still prints."""
    nanny = logging.getLogger("distributed.nanny")
    if not any(isinstance(f, _StillAliveFilter) for f in nanny.filters):
        nanny.addFilter(_StillAliveFilter())


def scheduler_address(scheduler: str) -> str:
    """The address of the Dask scheduler that ``--scheduler`` names: an address such as
    ``tcp://10.0.0.1:8786`` (or ``HOST:PORT``), or a scheduler file holding one.

    Raises:
        ConfigError: neither a well-formed address nor a readable scheduler file.
    """
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise ConfigError("--scheduler needs an address such as tcp://HOST:8786 or a scheduler file")
    path = Path(scheduler)
    if path.is_file():
        try:
            data = rundir.read_json(path, "scheduler file")
        except SahtError as err:
            raise ConfigError(str(err)) from None
        address = data.get("address") if isinstance(data, dict) else None
        if not isinstance(address, str) or not _ADDRESS.match(address):
            raise ConfigError(f"scheduler file {path} holds no scheduler address")
        return address
    match = _ADDRESS.match(scheduler.strip())
    if match is None or not 0 < int(match.group(1)) < 65536:
        raise ConfigError(
            f"--scheduler {scheduler!r} is neither a scheduler address (tcp://HOST:PORT) nor a scheduler file"
        )
    return scheduler.strip()


@contextmanager
def _remote_client(address: str) -> Iterator[Any]:
    """A client of the scheduler at ``address``, reached within :data:`CONNECT_TIMEOUT` seconds."""
    from distributed import Client

    try:
        client = Client(address, timeout=CONNECT_TIMEOUT)
    except Exception as err:  # OSError, TimeoutError, a comm error: the scheduler is not there
        detail = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise ConfigError(
            f"cannot reach the Dask scheduler at {address} within {CONNECT_TIMEOUT:g} s: {detail}"
        ) from None
    with client:
        yield client


def _worker_environment() -> str | None:
    return os.environ.get("MALLOC_TRIM_THRESHOLD_")


def _check_workers(client: Any) -> None:
    """Warn about workers with several threads or Dask's forced malloc trim threshold."""
    threads = client.nthreads()
    if any(n > 1 for n in threads.values()):
        log.warning(
            "saht sweep: some Dask workers have several threads; runs are CPU-bound, "
            "start workers with --nthreads 1"
        )
    trim = client.run(_worker_environment)
    if any(v is not None for v in trim.values()):
        log.warning(
            "saht sweep: Dask workers run with MALLOC_TRIM_THRESHOLD_=%s, which slows "
            "numpy-heavy runs; see docs/sweeps.md",
            next(v for v in trim.values() if v),
        )


def _cluster_info(client: Any) -> dict[str, Any]:
    info = client.scheduler_info()
    return {
        "scheduler": info.get("address"),
        "workers": len(info.get("workers", {})),
        "threads": sum(client.nthreads().values()),
    }


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _key(config: RunConfig) -> str:
    """A run's name in ``sweep.json``: ``ENV__LEARNER__SEED``, unique within a sweep (its
    directory, ``dir``, adds the hash of non-default parameters)."""
    return f"{config.env}__{config.learner}__{config.seed}"


def _entry(config: RunConfig, out: Path) -> dict[str, Any]:
    return {
        "name": _key(config),
        "env": config.env,
        "learner": config.learner,
        "seed": config.seed,
        "dir": str(Path(config.run_dir).relative_to(out)),
        "status": "pending",
        "wall_seconds": None,
        "error": None,
        "worker": None,
    }


class _Status:
    """``sweep.json``: the spec, the cluster and each run's status, rewritten as runs finish."""

    def __init__(self, spec: SweepSpec, out: Path, configs: list[RunConfig]) -> None:
        self.out, self.start = out, time.perf_counter()
        self.data: dict[str, Any] = {
            "format_version": SWEEP_FORMAT_VERSION,
            "saht_version": __version__,
            "spec": spec.to_dict(),
            "started": _now(),
            "finished": None,
            "wall_seconds": None,
            "cluster": None,
            "counts": {},
            "runs": [_entry(c, out) for c in configs],
        }
        self.index = {run["name"]: run for run in self.data["runs"]}

    def update(self, name: str, record: dict[str, Any]) -> None:
        """Record one run's outcome and rewrite the file."""
        self.index[name].update({k: record.get(k) for k in ("status", "wall_seconds", "error", "worker")})
        self.write()

    def write(self, finished: bool = False) -> None:
        """Rewrite ``sweep.json`` with the counts of each status."""
        counts: dict[str, int] = {}
        for run in self.data["runs"]:
            counts[run["status"]] = counts.get(run["status"], 0) + 1
        self.data["counts"] = counts
        if finished:
            self.data["finished"] = _now()
            self.data["wall_seconds"] = time.perf_counter() - self.start
        write_json(self.out / "sweep.json", self.data)


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    client: Any = None,
    progress: bool = True,
    figures: bool = True,
) -> dict[str, Any]:
    """Run every combination of ``spec`` on Dask, skipping finished runs; write ``sweep.json``.

    Args:
        spec: the sweep; validated here before anything runs.
        out: the sweep directory.
        workers: worker processes of the local cluster (one per core if None).
        scheduler: address (``tcp://host:8786``) or scheduler file of an existing Dask cluster.
        client: an existing :class:`distributed.Client` to use instead.
        progress: show a progress bar over finished runs.
        figures: each run draws its figures at the end; False skips them (``saht sweep
            --no-figures``: the fixed cost of short runs), every other file is the same and
            ``saht report`` draws the sweep's figures from them.

    Returns:
        The content of ``sweep.json``: ``runs`` lists each run's name, env, learner, seed,
        directory, status (``done``, ``failed`` or ``skipped``), wall seconds, error and worker.

    Raises:
        ConfigError: the spec or the scheduler address is invalid, or the scheduler cannot be
            reached.
        RunDirectoryError: ``out`` cannot be a directory or written, or another process is
            running a sweep in it.
    """
    spec.validate()
    if scheduler is not None and client is None:
        scheduler_address(scheduler)  # a malformed address is refused before anything is written
    out = Path(out).resolve()
    rundir.check_output_path(out)
    try:
        with rundir.locked(out):
            return _sweep(spec, out, (workers, scheduler, client), progress, figures)
    except OSError as err:
        raise rundir.system_error(err, "write the sweep") from err


def _sweep(spec: SweepSpec, out: Path, cluster: tuple, progress: bool, figures: bool) -> dict[str, Any]:
    configs = spec.run_configs(out)
    status = _Status(spec, out, configs)
    todo = [c for c in configs if not _skip(c, status)]
    status.write()
    if todo:
        with _connect(*cluster) as dask_client:
            status.data["cluster"] = _cluster_info(dask_client)
            _run_all(dask_client, todo, (spec.imports, figures), status, progress, len(configs))
    status.write(finished=True)
    return status.data


def _skip(config: RunConfig, status: _Status) -> bool:
    if not is_finished(config):
        return False
    status.index[_key(config)].update(status="skipped", wall_seconds=0.0)
    return True


def _run_all(
    client: Any,
    todo: list[RunConfig],
    task: tuple[list[str], bool],
    status: _Status,
    progress: bool,
    total: int,
) -> None:
    """Submit the runs (``task``: the modules each imports, whether it draws figures), record
    each as it finishes, with a progress bar over finished runs."""
    from distributed import as_completed
    from tqdm.auto import tqdm

    futures = {
        client.submit(
            run_task,
            c.to_dict(),
            *task,
            pure=False,
            key=f"saht-run-{run_name(c)}-{os.urandom(4).hex()}",
        ): c
        for c in todo
    }
    bar = tqdm(total=total, initial=total - len(todo), unit="run", desc="sweep", disable=not progress)
    failed = 0
    try:
        for future in as_completed(futures):
            record = _result(future, futures[future])
            status.update(_key(futures[future]), record)
            failed += record["status"] == "failed"
            bar.set_postfix(failed=failed, refresh=False)
            bar.update()
    except BaseException:
        client.cancel(list(futures))
        status.write(finished=True)
        raise
    finally:
        bar.close()


def _result(future: Any, config: RunConfig) -> dict[str, Any]:
    """A finished task's record; a task that errored (e.g. its workers kept dying) is failed.

    A run submitted unfinished that its task found finished was done by an earlier attempt in
    this sweep (its result was lost with its worker and Dask ran the task again): it is done.
    """
    try:
        record = future.result()
    except Exception as err:  # e.g. distributed.KilledWorker
        return _fail(config, _error(err), {"wall_seconds": None, "worker": None})
    if record["status"] == "skipped":
        record = {**record, "status": "done", "wall_seconds": _summary_wall(config)}
    return record


def _summary_wall(config: RunConfig) -> float | None:
    try:
        return json.loads((config.run_dir / "summary.json").read_text())["wall_seconds"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
