"""Sweeps: every environment × learner × seed combination of a spec, run in parallel on Dask.

A sweep directory ``OUT`` holds ``sweep.json`` (the spec, the cluster and every run's status) and
one run directory per run, ``OUT/runs/ENV__LEARNER__SEED`` (see :mod:`saht.experiment`). A run
that finished before (a valid ``summary.json`` for the same configuration) is skipped when the
sweep is started again; a run that raises writes ``error.json`` in its run directory and is
recorded as failed without stopping the others; a run whose worker process dies is given to
another worker by the Dask scheduler (up to ``distributed.scheduler.allowed-failures`` times).

Example:
    >>> spec = SweepSpec.from_dict({"env": "simple-arm", "env_config": "low_dimensional",
    ...                             "learners": ["random", "sagg-riac"], "seeds": "0-3",
    ...                             "episodes": 500, "eval_every": 100})
    >>> record = run_sweep(spec, "sweeps/demo", workers=2)  # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import re
import time
import traceback
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import saht
from saht import rundir
from saht.envs.base import Environment
from saht.envs.registry import make
from saht.errors import ConfigError, SahtError
from saht.experiment import RunConfig, run_experiment, run_name, write_json
from saht.learners.registry import make_learner
from saht.plugins import import_user_modules, resolve_import

__all__ = [
    "SCHEDULER_CONFIG",
    "SWEEP_FORMAT_VERSION",
    "WORKER_CONFIG",
    "SweepSpec",
    "is_finished",
    "load_spec",
    "local_cluster",
    "parse_seeds",
    "run_sweep",
    "scheduler_address",
    "spec_from_options",
]

SWEEP_FORMAT_VERSION = 1
SWEEP_KEYS = (
    "env",
    "env_config",
    "env_params",
    "learners",
    "learner_params",
    "seeds",
    "episodes",
    "eval_every",
    "checkpoint_every",
    "imports",
    "max_failed_fraction",
    "outside_box",
)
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

log = logging.getLogger(__name__)


def parse_seeds(value: Any) -> list[int]:
    """Seeds from ``"0-9"``, ``"0-4,7,10-12"``, an integer or a list of integers.

    Raises:
        ConfigError: a malformed or decreasing range, a negative or repeated seed, or no seed.
    """
    if isinstance(value, bool):
        raise ConfigError(f"seeds must be a range such as '0-9' or a list of integers, got {value!r}")
    if isinstance(value, int):
        seeds = [value]
    elif isinstance(value, str):
        seeds = [s for part in value.split(",") for s in _seed_range(part.strip(), value)]
    elif isinstance(value, list) and all(isinstance(s, int) and not isinstance(s, bool) for s in value):
        seeds = list(value)
    else:
        raise ConfigError(f"seeds must be a range such as '0-9' or a list of integers, got {value!r}")
    return _check_seeds(seeds, value)


def _seed_range(part: str, whole: str) -> list[int]:
    low, sep, high = part.partition("-")
    try:
        first, last = int(low), int(high if sep else low)
    except ValueError:
        raise ConfigError(f"bad seed range {part!r} in {whole!r}; write e.g. '0-9' or '0,3,5-7'") from None
    if last < first:
        raise ConfigError(f"bad seed range {part!r}: the end is smaller than the start")
    return list(range(first, last + 1))


def _check_seeds(seeds: list[int], value: Any) -> list[int]:
    if not seeds:
        raise ConfigError("seeds: at least one seed is needed")
    if min(seeds) < 0:
        raise ConfigError(f"seeds must be >= 0, got {value!r}")
    if len(set(seeds)) != len(seeds):
        raise ConfigError(f"seeds {value!r} repeat a seed")
    return seeds


def _names(value: Any, key: str) -> list[str]:
    """A non-empty list of distinct names from ``"a,b"`` or ``["a", "b"]``."""
    names = value.split(",") if isinstance(value, str) else value
    if not isinstance(names, list) or not names or not all(isinstance(n, str) and n.strip() for n in names):
        raise ConfigError(f"{key} must be a name, a comma-separated list or a list of names")
    names = [n.strip() for n in names]
    if len(set(names)) != len(names):
        raise ConfigError(f"{key} {value!r} repeats a name")
    return names


def _per_name(value: Any, names: list[str], key: str, flat: bool) -> dict[str, Any]:
    """``{name: value}``: one flat value for every name, or a mapping keyed by the names
    (``{}``, every name's default, if ``value`` is None)."""
    if value is None:
        return {}
    if flat:
        return dict.fromkeys(names, value)
    if not isinstance(value, dict):
        raise ConfigError(f"{key} must map each of {', '.join(names)} to its value")
    unknown = [k for k in value if k not in names]
    if unknown:
        raise ConfigError(f"{key} names {unknown[0]!r}, which is not in the sweep ({', '.join(names)})")
    return dict(value)


@dataclass
class SweepSpec:
    """What a sweep runs: every environment × learner × seed, with one budget.

    Attributes:
        envs: registered environment names.
        env_config: named configuration (preset) per environment; its default if None.
        env_params: environment parameters per environment.
        learners: registered learner names.
        learner_params: learner parameters per learner (learners not named use their defaults).
        seeds: the seeds.
        episodes: episodes per run.
        eval_every: evaluation period in episodes.
        checkpoint_every: checkpoint period in episodes (0: none); a run whose worker died then
            resumes from its newest checkpoint instead of starting again.
        imports: Python modules imported first, in this process and in every worker, e.g. ones
            that register user environments or learners.
        max_failed_fraction: every run's limit on failed episodes (see :class:`RunConfig`).
        outside_box: what every run does with outcomes outside their box (``fail`` or ``clip``).
    """

    envs: list[str]
    learners: list[str]
    seeds: list[int]
    env_config: dict[str, str | None] = field(default_factory=dict)
    env_params: dict[str, dict[str, Any]] = field(default_factory=dict)
    learner_params: dict[str, dict[str, Any]] = field(default_factory=dict)
    episodes: int = RunConfig.episodes
    eval_every: int = RunConfig.eval_every
    checkpoint_every: int = 0
    imports: list[str] = field(default_factory=list)
    max_failed_fraction: float = RunConfig.max_failed_fraction
    outside_box: str = RunConfig.outside_box

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SweepSpec:
        """Build from the JSON form (``env`` a name or a list, ``seeds`` a range or a list).

        With one environment ``env_config``/``env_params`` are its preset and parameters; with a
        list, ``env_config`` is one preset for all or a mapping, ``env_params`` a mapping by
        environment. ``learner_params`` maps learner names to their parameters.

        Raises:
            ConfigError: an unknown key, a missing one or a malformed value.
        """
        if not isinstance(data, dict):
            raise ConfigError("a sweep specification must be a JSON object")
        unknown = [k for k in data if k not in SWEEP_KEYS]
        if unknown:
            raise ConfigError(f"unknown sweep key {unknown[0]!r}; valid: {', '.join(SWEEP_KEYS)}")
        missing = [k for k in ("env", "learners", "seeds") if data.get(k) in (None, "", [])]
        if missing:
            raise ConfigError(f"the sweep needs {missing[0]!r}")
        one_env = isinstance(data["env"], str) and "," not in data["env"]
        envs, learners = _names(data["env"], "env"), _names(data["learners"], "learners")
        config = data.get("env_config")
        imports = data.get("imports")
        return cls(
            envs=envs,
            learners=learners,
            seeds=parse_seeds(data["seeds"]),
            env_config=_per_name(config, envs, "env_config", not isinstance(config, dict)),
            env_params=_per_name(data.get("env_params"), envs, "env_params", one_env),
            learner_params=_per_name(data.get("learner_params"), learners, "learner_params", False),
            episodes=data.get("episodes", RunConfig.episodes),
            eval_every=data.get("eval_every", RunConfig.eval_every),
            checkpoint_every=data.get("checkpoint_every", 0),
            imports=[resolve_import(n) for n in _names(imports, "imports")] if imports else [],
            max_failed_fraction=data.get("max_failed_fraction", RunConfig.max_failed_fraction),
            outside_box=data.get("outside_box", RunConfig.outside_box),
        )

    def to_dict(self) -> dict[str, Any]:
        """The JSON form, with lists and per-name mappings (``from_dict`` reads it back)."""
        data = dataclasses.asdict(self)
        data["env"] = data.pop("envs")
        return {key: data[key] for key in SWEEP_KEYS}

    def run_configs(self, out: str | Path) -> list[RunConfig]:
        """One RunConfig per run, directory ``out/runs/`` + :func:`~saht.experiment.run_name`
        (``ENV__LEARNER__SEED``, with ``__HASH`` when a parameter is not at its default), seeds
        outermost (so that a partly finished sweep has every learner on its first seeds)."""
        configs = []
        for seed in self.seeds:
            for env in self.envs:
                for learner in self.learners:
                    config = RunConfig(
                        env=env,
                        env_config=self.env_config.get(env),
                        env_params=dict(self.env_params.get(env, {})),
                        learner=learner,
                        learner_params=dict(self.learner_params.get(learner, {})),
                        episodes=self.episodes,
                        seed=seed,
                        eval_every=self.eval_every,
                        checkpoint_every=self.checkpoint_every,
                        imports=list(self.imports),
                        max_failed_fraction=self.max_failed_fraction,
                        outside_box=self.outside_box,
                    )
                    config.out = str(_run_dir(Path(out) / "runs", config))
                    configs.append(config)
        return configs

    def validate(self) -> SweepSpec:
        """Check every run's configuration up front, and that each learner can be built on each
        environment (e.g. has the teachers it needs); raise ConfigError naming the problem.

        An environment that rejects its parameters (ValueError, TypeError) is a ConfigError
        here; one that fails otherwise when built (e.g. a missing simulator) is left to fail in
        its runs, where the error is recorded.
        """
        import_modules(self.imports)
        for config in self.run_configs("."):
            config.validate()
        for env_name in self.envs:
            env = self._try_build(env_name)
            for learner in self.learners if env is not None else ():
                make_learner(learner, env, 0, self.learner_params.get(learner))
        return self

    def _try_build(self, name: str) -> Environment | None:
        """The environment, None if it raised other than for a bad parameter value."""
        try:
            return make(name, self.env_config.get(name), **self.env_params.get(name, {}))
        except Exception as err:
            cause = err.__cause__ if isinstance(err, ConfigError) else err
            if cause is None or isinstance(cause, (TypeError, ValueError)):
                raise
            log.info("environment %s raised %r when built; its runs will fail", name, cause)
            return None


def _run_dir(runs: Path, config: RunConfig) -> Path:
    """``runs/`` + :func:`~saht.experiment.run_name`; a run with non-default parameters that an
    earlier saht wrote under the name without the parameters' hash keeps that directory."""
    name = run_name(config)
    legacy = runs / f"{config.env}__{config.learner}__{config.seed}"
    if name != legacy.name and not (runs / name).exists() and (legacy / "config.json").is_file():
        config.out = str(legacy)
        if _same_run(config):
            return legacy
    return runs / name


def import_modules(names: list[str]) -> None:
    """Import the named modules or ``.py`` files (they register environments or learners).

    Raises:
        ConfigError: a module or file cannot be imported.
    """
    import_user_modules(names)


def load_spec(path: str | Path) -> SweepSpec:
    """Read a sweep specification from a UTF-8 JSON file (not yet validated).

    Raises:
        ConfigError: the file cannot be read, is not UTF-8 JSON, or is not a specification.
    """
    try:
        data = rundir.read_json(Path(path), "sweep file")
    except SahtError as err:
        raise ConfigError(str(err)) from None
    return SweepSpec.from_dict(data)


def spec_from_options(path: str | Path | None = None, **options: Any) -> SweepSpec:
    """A spec from a JSON file (if any) with the given keys (those not None) replacing its own.

    Example:
        >>> spec_from_options(env="simple-arm", learners="random,sagg-riac", seeds="0-1").seeds
        [0, 1]
    """
    data: dict[str, Any] = {}
    if path is not None:
        data = load_spec(path).to_dict()
        if "env" in options and options["env"] is not None:
            data.pop("env_config"), data.pop("env_params")
        if options.get("learners") is not None:
            data["learner_params"] = _kept_params(data, options["learners"])
    data.update({k: v for k, v in options.items() if v is not None and v != {}})
    return SweepSpec.from_dict(data)


def _kept_params(data: dict[str, Any], learners: Any) -> dict[str, Any]:
    names = _names(learners, "learners")
    return {k: v for k, v in data.get("learner_params", {}).items() if k in names}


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


def is_finished(config: RunConfig) -> bool:
    """Whether the run directory holds a finished run of this configuration: every output
    complete and consistent (:func:`saht.rundir.read_finished_run`) and a ``config.json`` of the
    same run (its location aside)."""
    try:
        rundir.read_finished_run(config.run_dir)
    except SahtError:
        return False
    return _same_run(config)


def _same_run(config: RunConfig) -> bool:
    """Whether the run directory's ``config.json`` is of this configuration (location aside)."""
    try:
        written = json.loads((config.run_dir / "config.json").read_text())["run"]
    except (OSError, ValueError, KeyError, TypeError):
        return False
    wanted = json.loads(json.dumps(config.to_dict(), default=list))
    if not isinstance(written, dict):
        return False
    written.pop("out", None), wanted.pop("out", None)
    defaults = {"imports": [], "max_failed_fraction": RunConfig.max_failed_fraction, "outside_box": "fail"}
    for key, value in defaults.items():  # runs written before these keys existed
        written.setdefault(key, value)
    return written == wanted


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


def _execute(config: RunConfig) -> None:
    """Run ``config``, resuming from its newest checkpoint if an earlier attempt left one."""
    from saht.checkpoint import latest_checkpoint
    from saht.experiment import resume_experiment

    out = config.run_dir
    if config.checkpoint_every and _same_run(config) and latest_checkpoint(out / "checkpoints") is not None:
        resume_experiment(out, progress=False)
    else:  # the sweep owns its run directories: what an earlier attempt left is replaced
        run_experiment(config, progress=False, overwrite=True)


def run_task(run: dict[str, Any], imports: list[str]) -> dict[str, Any]:
    """Run one configuration in a worker: skip it if finished, else run it; never raises.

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
        _execute(config)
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
        with local_cluster(workers) as cluster, Client(cluster) as local:
            yield local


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
            "saht_version": saht.__version__,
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
) -> dict[str, Any]:
    """Run every combination of ``spec`` on Dask, skipping finished runs; write ``sweep.json``.

    Args:
        spec: the sweep; validated here before anything runs.
        out: the sweep directory.
        workers: worker processes of the local cluster (one per core if None).
        scheduler: address (``tcp://host:8786``) or scheduler file of an existing Dask cluster.
        client: an existing :class:`distributed.Client` to use instead.
        progress: show a progress bar over finished runs.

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
            return _sweep(spec, out, workers, scheduler, client, progress)
    except OSError as err:
        raise rundir.system_error(err, "write the sweep") from err


def _sweep(spec: SweepSpec, out: Path, workers, scheduler, client, progress: bool) -> dict[str, Any]:
    configs = spec.run_configs(out)
    status = _Status(spec, out, configs)
    todo = [c for c in configs if not _skip(c, status)]
    status.write()
    if todo:
        with _connect(workers, scheduler, client) as dask_client:
            status.data["cluster"] = _cluster_info(dask_client)
            _run_all(dask_client, todo, spec.imports, status, progress, len(configs))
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
    imports: list[str],
    status: _Status,
    progress: bool,
    total: int,
) -> None:
    """Submit the runs, record each as it finishes, with a progress bar over finished runs."""
    from distributed import as_completed
    from tqdm.auto import tqdm

    futures = {
        client.submit(
            run_task,
            c.to_dict(),
            imports,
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
