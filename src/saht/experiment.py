"""Runs: a typed run configuration, the run directory and what a run writes.

A run directory holds ``config.json`` (everything needed to rerun), ``test_goals.npz``,
``evaluation.csv`` (``episode, subspace, mean_error, mean_raw_error``), ``episodes.csv`` (one row
per episode), ``chosen_lengths.csv`` (the length of the policy chosen for every test goal at the
end, the paper's Fig. 7 measure), ``summary.json``, ``figures/`` and ``final/`` (the learner's
final state, read by :func:`saht.load`).

``evaluation.csv`` and ``episodes.csv`` grow as the run goes: at every evaluation, its rows and
those of every episode since are appended and flushed, so a killed run keeps every row up to its
last evaluation; :func:`resume_experiment` cuts them back to its checkpoint and continues them.
The other outputs are written at the end, beside the run, and moved into place when complete
(:mod:`saht.rundir`, which also decides who may write a run directory).
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
import math
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import saht
from saht import rundir
from saht.callbacks import Callback, EvaluationCallback, FailureLimit, InterestSnapshots, ProgressCallback
from saht.checkpoint import latest_checkpoint, load_checkpoint, save_checkpoint, write_atomic
from saht.envs.checker import OutcomeBounds, bound_outcomes, call_environment, check_environment
from saht.envs.registry import env_spec, make, resolve_config
from saht.errors import CheckpointError, ConfigError, EnvironmentFailure, RunDirectoryError, SahtError
from saht.evaluation import EvaluationResult, Evaluator, save_test_goals
from saht.learners.base import Learner
from saht.learners.registry import learner_spec, make_learner, resolve_params
from saht.plugins import import_user_modules, resolve_import
from saht.rundir import CHOSEN_LENGTH_COLUMNS, EPISODE_COLUMNS, EVALUATION_COLUMNS

__all__ = [
    "RunConfig",
    "run_experiment",
    "resume_experiment",
    "CheckpointCallback",
    "LiveOutputs",
    "write_json",
    "run_name",
    "run_identity",
]

#: Failed episodes are not counted against ``max_failed_fraction`` before this many episodes.
FAILURE_LIMIT_MINIMUM = 100
#: The directory of a run's final state (a checkpoint of its last episode, see :func:`saht.load`).
FINAL_STATE = "final"


@dataclass
class RunConfig:
    """One run: environment × learner × seed, with a budget and an evaluation period.

    Attributes:
        env: registered environment name.
        env_config: named configuration (preset) of the environment; its default if None.
        env_params: environment parameters overriding the preset.
        learner: registered learner name.
        learner_params: learner parameters overriding its defaults.
        episodes: number of episodes.
        seed: the run's seed.
        eval_every: evaluation period in episodes.
        out: run directory; ``runs/ENV__LEARNER__SEED`` if None (with ``__HASH`` of the
            parameters that differ from their defaults, see :func:`run_name`).
        checkpoint_every: save the full state every this many episodes (0: never); a multiple
            of the environment's ``reset_every``.
        imports: modules or ``.py`` files imported before the run is built (they register user
            environments or learners; see :mod:`saht.plugins`); files by absolute path.
        max_failed_fraction: the run stops (:class:`~saht.errors.TooManyFailures`) when more
            than this fraction of its episodes failed (checked at each evaluation from episode
            100 on, and at the end); 1 never stops it.
        outside_box: what an outcome outside its subspace's box is: ``"fail"`` (a failed
            episode; in evaluation, a goal not reached) or ``"clip"`` (moved onto the box and
            counted in ``summary.json``'s ``clipped_outcomes``).
    """

    env: str = "simple-arm"
    env_config: str | None = None
    env_params: dict[str, Any] = field(default_factory=dict)
    learner: str = "sagg-riac"
    learner_params: dict[str, Any] = field(default_factory=dict)
    episodes: int = 2000
    seed: int = 0
    eval_every: int = 500
    out: str | None = None
    checkpoint_every: int = 0
    imports: list[str] = field(default_factory=list)
    max_failed_fraction: float = 0.5
    outside_box: str = "fail"

    def validate(self) -> RunConfig:
        """Check every value up front; raise ConfigError naming the bad key."""
        for key in ("episodes", "seed", "eval_every", "checkpoint_every"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(f"{key} must be an integer, got {value!r}")
        if self.episodes < 1:
            raise ConfigError(f"episodes must be >= 1, got {self.episodes}")
        if self.seed < 0:
            raise ConfigError(f"seed must be >= 0, got {self.seed}")
        if self.eval_every < 1:
            raise ConfigError(f"eval_every must be >= 1, got {self.eval_every}")
        if self.checkpoint_every < 0:
            raise ConfigError(f"checkpoint_every must be >= 0, got {self.checkpoint_every}")
        self._validate_failures()
        if self.out is not None and (not isinstance(self.out, str) or not self.out or "\x00" in self.out):
            raise ConfigError(f"out must be a path string, got {self.out!r}")
        for key in ("env_params", "learner_params"):
            if not isinstance(getattr(self, key), dict):
                raise ConfigError(f"{key} must be a mapping of parameter names to values")
        if not isinstance(self.imports, list) or not all(isinstance(n, str) for n in self.imports):
            raise ConfigError(f"imports must be a list of module names or .py files, got {self.imports!r}")
        self.imports = [resolve_import(name) for name in self.imports]
        import_user_modules(self.imports)
        env_spec(self.env)
        if not rundir.safe_name(self.env) or not rundir.safe_name(self.learner):
            raise ConfigError(f"env and learner must be plain names, got {self.env!r} and {self.learner!r}")
        if self.env_config is not None and not isinstance(self.env_config, str):
            raise ConfigError(f"env_config must be a string, got {self.env_config!r}")
        resolve_config(self.env, self.env_config, **self.env_params)
        learner_spec(self.learner)
        resolve_params(self.learner, self.learner_params)
        return self

    def _validate_failures(self) -> None:
        limit = self.max_failed_fraction
        if isinstance(limit, bool) or not isinstance(limit, (int, float)) or not 0 <= limit <= 1:
            raise ConfigError(f"max_failed_fraction must be a number in [0, 1], got {limit!r}")
        if self.outside_box not in OutcomeBounds.MODES:
            raise ConfigError(
                f"outside_box must be one of {', '.join(OutcomeBounds.MODES)}, got {self.outside_box!r}"
            )

    @property
    def run_dir(self) -> Path:
        """The run directory."""
        return Path(self.out) if self.out else Path("runs") / run_name(self)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the fields."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RunConfig:
        """Build from a dict, rejecting unknown keys with the list of valid ones."""
        if not isinstance(data, dict):
            raise ConfigError("a run configuration must be a JSON object")
        valid = [f.name for f in dataclasses.fields(cls)]
        unknown = [k for k in data if k not in valid]
        if unknown:
            raise ConfigError(f"unknown run configuration key {unknown[0]!r}; valid: {', '.join(valid)}")
        return cls(**data)


def run_name(config: RunConfig) -> str:
    """``ENV__LEARNER__SEED`` when every environment and learner parameter is at its
    default, else ``ENV__LEARNER__SEED__HASH`` with :func:`params_hash` of those that are not:
    two runs that differ in a parameter never share a default directory."""
    base = f"{config.env}__{config.learner}__{config.seed}"
    changed = non_default_params(
        config.env, config.env_config, config.env_params, config.learner, config.learner_params
    )
    return f"{base}__{params_hash(changed)}" if changed else base


def params_hash(changed: dict[str, Any]) -> str:
    """8 hex digits of the SHA-256 of the canonical JSON of ``changed``."""
    plain = json.loads(json.dumps(changed, default=rundir.json_default))
    return hashlib.sha256(rundir.canonical_json(plain).encode()).hexdigest()[:8]


def non_default_params(
    env: str, env_config: str | None, env_params: dict[str, Any], learner: str, learner_params: dict[str, Any]
) -> dict[str, Any]:
    """The environment and learner parameters of a run that differ from their defaults, as
    ``{"env": {...}, "learner": {...}}`` (sections without one are left out): the resolved
    configuration of the environment (preset and parameters) against that of its default preset,
    the resolved learner parameters against the learner's defaults. Parameters that cannot be
    resolved (an unknown name, a bad value: the run will be refused) count as given."""

    def plain(value: Any) -> Any:
        return json.loads(json.dumps(value, default=rundir.json_default))

    changed: dict[str, Any] = {}
    try:
        default, now = plain(resolve_config(env, None)), plain(resolve_config(env, env_config, **env_params))
        env_changed = {k: v for k, v in now.items() if k not in default or default[k] != v}
    except Exception:  # the run is refused later, naming the problem
        given = env_params if isinstance(env_params, dict) else {"env_params": env_params}
        env_changed = {**({"env_config": env_config} if env_config is not None else {}), **given}
    try:
        default = plain(dataclasses.asdict(resolve_params(learner, None)))
        now = plain(dataclasses.asdict(resolve_params(learner, learner_params)))
        learner_changed = {k: v for k, v in now.items() if default.get(k) != v}
    except Exception:
        given = learner_params if isinstance(learner_params, dict) else {"learner_params": learner_params}
        learner_changed = dict(given)
    if env_changed:
        changed["env"] = env_changed
    if learner_changed:
        changed["learner"] = learner_changed
    return changed


def write_json(path: Path, data: Any) -> None:
    """Write JSON atomically (temporary file, fsync, rename)."""

    def dump(fh) -> None:
        json.dump(data, fh, indent=2, sort_keys=False, default=rundir.json_default)
        fh.write("\n")

    write_atomic(Path(path), dump)


def _compact_json(fh, data: Any) -> None:
    """JSON without indentation (the C encoder: interest snapshots run to megabytes)."""
    json.dump(data, fh, separators=(",", ":"))
    fh.write("\n")


def _fmt(value: float) -> str:
    return "" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.8g}"


def full_config(config: RunConfig, env, learner: Learner) -> dict[str, Any]:
    """config.json: the run config plus the resolved environment and learner parameters."""
    return {
        "saht_version": saht.__version__,
        "run": config.to_dict(),
        "resolved": {
            "env": {"name": config.env, "params": call_environment(env, "get_config()", env.get_config)},
            "learner": {"name": config.learner, "params": dataclasses.asdict(learner.params)},
        },
        "python_seed_note": "all randomness derives from numpy SeedSequence(run.seed)",
    }


def run_identity(config: dict[str, Any]) -> dict[str, Any]:
    """What binds a checkpoint to its run: environment, learner, seed and the fingerprint of the
    whole ``config.json`` (:func:`saht.rundir.run_fingerprint`)."""
    run = config["run"]
    return {
        "env": run["env"],
        "learner": run["learner"],
        "seed": run["seed"],
        "config_sha256": rundir.run_fingerprint(config),
    }


def _evaluation_rows(results: list[EvaluationResult]) -> list[list]:
    return [[r.episode, r.test_set, _fmt(r.mean_error), _fmt(r.mean_raw_error)] for r in results]


def write_evaluation(path: Path, results: list[EvaluationResult]) -> None:
    """evaluation.csv: one row per (evaluation episode, test set)."""
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(EVALUATION_COLUMNS)
        writer.writerows(_evaluation_rows(results))


def write_chosen_lengths(path: Path, episode: int, lengths: dict[str, np.ndarray], env) -> None:
    """chosen_lengths.csv: per test goal, the number of primitives of the policy the learner
    chooses for it without exploration noise (0: none reaches the subspace), at ``episode``."""
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(CHOSEN_LENGTH_COLUMNS)
        for name, values in lengths.items():
            subspace = env.test_set_subspace(name)
            writer.writerows([episode, name, subspace, i, int(n)] for i, n in enumerate(values))


def episode_columns(learner: Learner) -> tuple[str, ...]:
    """The header of a learner's ``episodes.csv``: :data:`~saht.rundir.EPISODE_COLUMNS`, then
    ``goal`` and one ``outcome_<subspace>`` column per outcome subspace."""
    return (*EPISODE_COLUMNS, "goal", *(f"outcome_{name}" for name in learner.log.outcome))


def _points(rows: np.ndarray) -> list[str]:
    """Each row as space-separated numbers, "" where it is not defined (NaN; a goal of a
    subspace narrower than the widest keeps only its own coordinates)."""
    full = " ".join(["%.8g"] * rows.shape[1]) if rows.ndim == 2 else ""
    partial = np.isnan(rows).any(axis=-1).tolist()
    return [
        " ".join(f"{x:.8g}" for x in row if x == x) if part else full % tuple(row)
        for row, part in zip(rows.tolist(), partial, strict=True)
    ]  # "%.8g" % x is f"{x:.8g}"; one format string for the rows that need no skipping


def episode_rows(learner: Learner, start: int = 0, stop: int | None = None) -> list[list]:
    """The rows of episodes ``start`` to ``stop`` (default: all) of ``episodes.csv``."""
    log = learner.log
    stop = len(log) if stop is None else stop
    subspaces, strategies, procedures = log.subspaces, log.strategies, log.procedures
    columns = zip(
        *(getattr(log, name).data[start:stop].tolist() for name in EPISODE_COLUMNS[1:]),
        strict=True,
    )
    points = [
        _points(log.goal.data[start:stop]),
        *(_points(r.data[start:stop]) for r in log.outcome.values()),
    ]
    return [
        [
            episode,
            subspaces[sub] if sub >= 0 else "",
            strategies[strat],
            length,
            procedures[proc] if proc >= 0 else "",
            _fmt(comp),
            mode,
            int(failed),
            *(column[episode - start] for column in points),
        ]
        for episode, (sub, strat, length, proc, comp, mode, failed) in enumerate(columns, start)
    ]


def write_episodes(path: Path, learner: Learner) -> None:
    """episodes.csv: one row per episode (goal subspace, strategy, policy length, procedure,
    competence, mode, failed, the goal and the outcome reached in every subspace)."""
    with open(path, "w", newline="") as fh:
        _csv(fh, episode_columns(learner), episode_rows(learner))


def summarise(
    config: RunConfig,
    learner: Learner,
    results: list[EvaluationResult],
    wall: float,
    cpu: float,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """summary.json: final error per test set, mean final error, speed, failures and the run's
    identity (``config_sha256``, the fingerprint of its ``config.json``)."""
    last = max(r.episode for r in results)
    final = {r.test_set: r.mean_error for r in results if r.episode == last}
    final_raw = {r.test_set: r.mean_raw_error for r in results if r.episode == last}
    return {
        "final_error": final,
        "final_raw_error": final_raw,
        "mean_final_error": float(np.mean(list(final.values()))),
        "episodes": learner.episode,
        "wall_seconds": wall,
        "cpu_seconds": cpu,
        "episodes_per_second": learner.episode / wall if wall > 0 else float("inf"),
        "failed_episodes": learner.failed_episodes,
        "env": config.env,
        "learner": config.learner,
        "seed": config.seed,
        **(extra or {}),
        "saht_version": saht.__version__,
    }


class LiveOutputs(Callback):
    """Appends ``evaluation.csv`` and ``episodes.csv`` as the run goes: at every evaluation (and
    at the start and end of learning), the new evaluation rows and the rows of every episode
    since, flushed to the operating system, so that a killed run keeps all of them.

    Give it the evaluation period and put it right after the :class:`EvaluationCallback`.
    """

    def __init__(self, run_dir: Path, evaluation: EvaluationCallback, every: int) -> None:
        super().__init__(every)
        self.run_dir = Path(run_dir)
        self.evaluation = evaluation
        self._files: dict[str, Any] = {}
        self._written = {"evaluation": 0, "episodes": 0}

    def open(self, learner: Learner) -> None:
        """Write both files anew up to the learner's state (atomically), then open them to append."""
        results = self.evaluation.results
        paths = {"evaluation": self.run_dir / "evaluation.csv", "episodes": self.run_dir / "episodes.csv"}
        write_atomic(paths["evaluation"], lambda fh: _csv(fh, EVALUATION_COLUMNS, _evaluation_rows(results)))
        write_atomic(paths["episodes"], lambda fh: _csv(fh, episode_columns(learner), episode_rows(learner)))
        self._written = {"evaluation": len(results), "episodes": len(learner.log)}
        self._files = {key: open(path, "a", newline="") for key, path in paths.items()}  # noqa: SIM115

    def on_start(self, learner: Learner) -> None:
        """Write the first evaluation."""
        self._sync(learner)

    def _on_episode(self, learner: Learner) -> None:
        self._sync(learner)

    def on_end(self, learner: Learner) -> None:
        """Write the last rows."""
        self._sync(learner)

    def _sync(self, learner: Learner) -> None:
        results = self.evaluation.results[self._written["evaluation"] :]
        rows = episode_rows(learner, self._written["episodes"])
        csv.writer(self._files["episodes"], lineterminator="\n").writerows(rows)
        csv.writer(self._files["evaluation"], lineterminator="\n").writerows(_evaluation_rows(results))
        for fh in self._files.values():
            fh.flush()
        self._written = {"evaluation": len(self.evaluation.results), "episodes": len(learner.log)}

    def close(self) -> None:
        """Close both files."""
        for fh in self._files.values():
            fh.close()
        self._files = {}


def _csv(fh, header: tuple[str, ...], rows: list[list]) -> None:
    writer = csv.writer(fh, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)


class CheckpointCallback(Callback):
    """Saves the run's full state every ``every`` episodes (learner, evaluation so far, timing,
    clipped outcomes, interest snapshots), bound to the run by ``identity`` (see
    :func:`run_identity`)."""

    def __init__(
        self,
        every: int,
        run_dir: Path,
        evaluation: EvaluationCallback,
        clock: _Clock,
        identity: dict[str, Any] | None = None,
        bounds: tuple[OutcomeBounds, OutcomeBounds] | None = None,
        interest: InterestSnapshots | None = None,
    ) -> None:
        super().__init__(every)
        self.directory = Path(run_dir) / "checkpoints"
        self.evaluation = evaluation
        self.clock = clock
        self.identity = identity
        self.bounds = bounds
        self.interest = interest

    def _on_episode(self, learner: Learner) -> None:
        state = run_state(learner, self.evaluation, self.clock.elapsed(), self.bounds, self.interest)
        save_checkpoint(self.directory, learner.episode, state, run=self.identity)


def run_state(
    learner: Learner,
    evaluation: EvaluationCallback,
    clock: tuple[float, float],
    bounds: tuple[OutcomeBounds, OutcomeBounds] | None,
    interest: InterestSnapshots | None,
) -> dict[str, Any]:
    """What a checkpoint holds: the learner's state, the evaluations so far, the CPU and wall
    time, the clipped-outcome counts and the interest snapshots so far."""
    return {
        "learner": learner.state(),
        "evaluation": [dataclasses.asdict(r) for r in evaluation.results],
        "clock": list(clock),
        "clipped": [b.clipped for b in bounds] if bounds else [0, 0],
        "interest": interest.snapshots if interest is not None else [],
    }


class _Clock:
    """Wall and CPU time of a run, carried over across resumes."""

    def __init__(self, wall: float = 0.0, cpu: float = 0.0) -> None:
        self.base_wall, self.base_cpu = wall, cpu
        self.wall0, self.cpu0 = time.perf_counter(), time.process_time()

    def elapsed(self) -> tuple[float, float]:
        return (
            self.base_wall + time.perf_counter() - self.wall0,
            self.base_cpu + time.process_time() - self.cpu0,
        )


@dataclass
class _Run:
    """Everything a run is built from: its configuration, config.json, environments, learner."""

    config: RunConfig
    written: dict[str, Any]
    env: Any
    eval_env: Any
    learner: Learner
    bounds: tuple[OutcomeBounds, OutcomeBounds]


@dataclass
class _Restored:
    """What a checkpoint restores besides the learner."""

    results: list[EvaluationResult]
    clock: tuple[float, float]
    clipped: list[int]
    path: Path
    interest: list[dict[str, Any]] = field(default_factory=list)


def run_experiment(
    config: RunConfig,
    progress: bool = True,
    extra_callbacks: list[Callback] | None = None,
    overwrite: bool = False,
) -> dict[str, Any]:
    """Run one learning experiment and write its run directory; return the summary.

    Args:
        config: the run.
        progress: show a progress bar.
        extra_callbacks: more callbacks of the episode loop.
        overwrite: replace a run that the directory already holds (removed whole first);
            without it, such a directory is refused and left unchanged.

    Raises:
        ConfigError: the configuration is invalid (checked before anything is written).
        RunDirectoryError: the directory holds a run (without ``overwrite``), another process is
            writing it, or it cannot be written.
        EnvironmentFailure: the environment fails saht's checks.
        TooManyFailures: more than ``config.max_failed_fraction`` of the episodes failed.
    """
    config.validate()
    out = config.run_dir
    rundir.refuse_unless_overwrite(out, overwrite)
    run = _build(config, None)
    with _writing(out):
        if overwrite:
            rundir.remove_run(out)
        else:
            rundir.refuse_unless_overwrite(out, False, locked_here=True)  # written meanwhile?
        write_json(out / "config.json", run.written)
        return _learn(run, None, progress, extra_callbacks)


def resume_experiment(
    run_dir: Path, progress: bool = True, extra_callbacks: list[Callback] | None = None
) -> dict[str, Any]:
    """Continue a run from its newest checkpoint (or from scratch if it has none).

    The outputs equal those of an uninterrupted run with the same configuration. A finished run
    is left as it is (its summary is returned).

    Raises:
        ConfigError: ``run_dir`` holds no readable config.json.
        CheckpointError: the newest checkpoint is corrupt, edited, of another run or
            configuration, or of another format version (nothing is changed).
        RunDirectoryError: another process is writing the run, or it cannot be written.
    """
    run_dir = Path(run_dir)
    config, written = _read_config(run_dir)
    rundir.refuse_if_locked(run_dir)
    try:
        return dict(rundir.read_finished_run(run_dir).summary)
    except RunDirectoryError:
        pass  # not finished (or its final outputs are damaged): resume
    run = _build(config, written)
    restored = _restore(run, latest_checkpoint(run_dir / "checkpoints"))
    with _writing(run_dir):
        newest = latest_checkpoint(run_dir / "checkpoints")
        if (restored.path if restored else None) != newest:
            raise RunDirectoryError(f"{run_dir} changed while it was being resumed; run saht resume again")
        _check_test_goals(run)
        return _learn(run, restored, progress, extra_callbacks)


@contextmanager
def _writing(path: Path) -> Iterator[Path]:
    """Hold the run directory's lock; the operating system's errors become one-line errors."""
    try:
        with rundir.locked(path) as locked:
            yield locked
    except OSError as err:
        raise rundir.system_error(err, "write the run") from err


def _read_config(run_dir: Path) -> tuple[RunConfig, dict[str, Any]]:
    if not run_dir.is_dir():
        raise ConfigError(f"{run_dir} is not a resumable run directory: no such directory")
    try:
        written = rundir.read_json(run_dir / "config.json", "run configuration")
        if not isinstance(written, dict) or not isinstance(written.get("run"), dict):
            raise ConfigError("it holds no run configuration")
        config = RunConfig.from_dict({**written["run"], "out": str(run_dir)})
        config.validate()
    except (SahtError, TypeError) as err:
        raise ConfigError(f"{run_dir} is not a resumable run directory: {err}") from None
    return config, written


def _build(config: RunConfig, written: dict[str, Any] | None) -> _Run:
    """Environments and learner of ``config``, checked; ``written`` is its config.json if the run
    exists (resume), else it is made here."""
    env = make(config.env, config.env_config, **config.env_params)
    bounds = (bound_outcomes(env, config.outside_box),)  # before the checks: they respect "clip"
    try:
        check_environment(env)
    except EnvironmentFailure as err:
        raise EnvironmentFailure(f"environment {config.env!r} fails saht's checks: {err}") from err
    if config.checkpoint_every and config.checkpoint_every % env.reset_every:
        raise ConfigError(
            f"checkpoint_every={config.checkpoint_every} must be a multiple of the environment's "
            f"reset_every={env.reset_every}"
        )
    eval_env = make(config.env, config.env_config, **config.env_params)
    bounds += (bound_outcomes(eval_env, config.outside_box),)
    try:
        learner = make_learner(config.learner, env, config.seed, config.learner_params)
    except SahtError:
        raise
    except Exception as err:
        detail = str(err).splitlines()[0] if str(err) else ""
        raise EnvironmentFailure(
            f"learner {config.learner!r} cannot be built on {config.env!r}: {type(err).__name__}: {detail}"
        ) from err
    if config.checkpoint_every:
        try:
            learner.state()  # fail up front, not at the first checkpoint
        except CheckpointError as err:
            raise ConfigError(f"checkpoint_every={config.checkpoint_every}: {err}") from None
    full = json.loads(json.dumps(full_config(config, env, learner), default=rundir.json_default))
    if written is None:
        written = full
    elif rundir.run_fingerprint(full) != rundir.run_fingerprint(written):
        raise ConfigError(
            f"{config.run_dir}/config.json does not describe the run this saht builds from it "
            "(edited, or written by another saht version); start it again with saht run --overwrite"
        )
    return _Run(config, written, env, eval_env, learner, bounds)


#: What every checkpoint holds (besides ``interest``, which checkpoints from before it lack).
_STATE_KEYS = {"learner", "evaluation", "clock", "clipped"}


def _restore(run: _Run, path: Path | None) -> _Restored | None:
    """Load the checkpoint at ``path`` (if any) into the run's learner, checking every field."""
    if path is None:
        return None
    episode, state = load_checkpoint(path, run=run_identity(run.written))
    if not isinstance(state, dict) or set(state) - {"interest"} != _STATE_KEYS:
        keys = sorted(state) if isinstance(state, dict) else type(state).__name__
        raise CheckpointError(f"checkpoint {path} holds {keys}, not a run's state")
    if episode > run.config.episodes:
        raise CheckpointError(
            f"checkpoint {path} is of episode {episode}, beyond the run's {run.config.episodes}"
        )
    learner = run.learner
    try:
        learner.load_state(state["learner"])
    except Exception as err:
        raise CheckpointError(
            f"checkpoint {path} does not fit this run: {type(err).__name__}: {err}"
        ) from None
    if (
        learner.episode != episode
        or len(learner.log) != episode
        or not 0 <= learner.failed_episodes <= episode
    ):
        raise CheckpointError(
            f"checkpoint {path}: its learner's episode counts do not match episode {episode}"
        )
    names = list(call_environment(run.env, "test_goals()", run.env.test_goals))
    results = _restored_results(path, state["evaluation"], episode, run.config.eval_every, names)
    clock = _pair(path, state["clock"], float, "clock")
    interest = _snapshots(path, state.get("interest", []), episode)
    return _Restored(results, clock, _clipped(path, state["clipped"]), path, interest)


def _snapshots(path: Path, data: Any, episode: int) -> list[dict[str, Any]]:
    """The interest snapshots a checkpoint holds (checkpoints from before they were kept hold
    none): a list of ``{"episode", "maps"}``, episodes increasing up to the checkpoint's."""
    episodes = [item.get("episode") if isinstance(item, dict) else None for item in data or []]
    ok = isinstance(data, list) and all(
        isinstance(item, dict) and set(item) == {"episode", "maps"} and isinstance(item["maps"], dict)
        for item in data
    )
    ok = ok and all(isinstance(e, int) and not isinstance(e, bool) for e in episodes)
    if not ok or episodes != sorted(set(episodes)) or any(e > episode for e in episodes):
        raise CheckpointError(f"checkpoint {path}: its interest snapshots are malformed")
    return list(data)


def _restored_results(
    path: Path, data: Any, episode: int, every: int, names: list[str]
) -> list[EvaluationResult]:
    """The evaluations a checkpoint holds: one per test set at episode 0 and every ``every``."""
    expected = [(e, name) for e in range(0, episode + 1, every) for name in names]
    if not isinstance(data, list) or len(data) != len(expected):
        raise CheckpointError(f"checkpoint {path} does not hold the evaluations up to episode {episode}")
    fields = {f.name for f in dataclasses.fields(EvaluationResult)}
    results = []
    for item, (e, name) in zip(data, expected, strict=True):
        ok = (
            isinstance(item, dict)
            and set(item) == fields
            and item["episode"] == e
            and item["test_set"] == name
        )
        errors = [item.get("mean_error"), item.get("mean_raw_error")] if ok else []
        if not ok or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in errors):
            raise CheckpointError(f"checkpoint {path}: evaluation {e} of {name!r} is malformed")
        results.append(EvaluationResult(e, name, float(errors[0]), float(errors[1])))
    return results


def _pair(path: Path, value: Any, kind, what: str) -> tuple:
    ok = isinstance(value, list) and len(value) == 2
    ok = ok and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0 for v in value
    )
    if not ok:
        raise CheckpointError(f"checkpoint {path}: {what} {value!r} is malformed")
    return tuple(kind(v) for v in value)


def _clipped(path: Path, value: Any) -> list[int]:
    if (
        not isinstance(value, list)
        or len(value) != 2
        or not all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in value)
    ):
        raise CheckpointError(f"checkpoint {path}: clipped outcome counts {value!r} are malformed")
    return list(value)


def _check_test_goals(run: _Run) -> None:
    """A resumed run meets the test goals it started with (``test_goals.npz``)."""
    path = run.config.run_dir / "test_goals.npz"
    try:
        with np.load(path, allow_pickle=False) as saved:
            before = {name: saved[name] for name in saved.files}
    except (OSError, ValueError, EOFError):
        return  # missing or unreadable: written again
    now = call_environment(run.env, "test_goals()", run.env.test_goals)
    if before.keys() != now.keys() or not all(np.array_equal(before[k], now[k]) for k in now):
        raise ConfigError(
            f"{path} holds other test goals than the environment gives now; the environment changed "
            "since the run started"
        )


def evaluation_seed(seed: int) -> int:
    """The base seed of a run's evaluation resets (test goal ``i`` meets ``reset(seed=base + i)``)."""
    return int(np.random.SeedSequence([seed, 1]).generate_state(1)[0] % 2**31)


def _learn(
    run: _Run, restored: _Restored | None, progress: bool, extra_callbacks: list[Callback] | None
) -> dict:
    config, env, learner = run.config, run.env, run.learner
    out = config.run_dir
    test_goals = call_environment(env, "test_goals()", env.test_goals)
    write_atomic(out / "test_goals.npz", lambda fh: save_test_goals(fh, test_goals), binary=True)
    eval_seed = evaluation_seed(config.seed)
    evaluation = EvaluationCallback(Evaluator(run.eval_env, test_goals, eval_seed), config.eval_every)
    clock = _Clock()
    if restored is not None:
        evaluation.results = list(restored.results)
        clock = _Clock(*restored.clock)
        for bounds, clipped in zip(run.bounds, restored.clipped, strict=True):
            bounds.clipped = clipped
    interest = InterestSnapshots(config.eval_every)
    if restored is not None:
        interest.snapshots = list(restored.interest)
    live = LiveOutputs(out, evaluation, config.eval_every)
    minimum = min(config.episodes, FAILURE_LIMIT_MINIMUM)
    callbacks: list[Callback] = [
        evaluation,
        interest,
        live,
        FailureLimit(config.max_failed_fraction, config.eval_every, minimum, repr(config.env)),
        *(extra_callbacks or []),
    ]
    if config.checkpoint_every:
        identity = run_identity(run.written)
        callbacks.append(
            CheckpointCallback(
                config.checkpoint_every, out, evaluation, clock, identity, run.bounds, interest
            )
        )
    if progress:
        bar = ProgressCallback(config.episodes, description=run_name(config), evaluation=evaluation)
        callbacks.append(bar)
    live.open(learner)
    try:
        learner.learn(config.episodes, callbacks)
    except (SahtError, SystemExit) as err:
        write_json(out / "error.json", {"type": type(err).__name__, "message": str(err)})
        raise
    finally:
        live.close()
    return _finish(run, evaluation, clock, interest)


def save_final_state(
    directory: Path, run: _Run, evaluation: EvaluationCallback, clock: tuple[float, float]
) -> Path | None:
    """The learner's state at the end of the run, a checkpoint of its last episode in
    ``directory`` (``RUN_DIR/final/``, staged with the other final outputs), bound to the run like
    every checkpoint; :func:`saht.load` reads it. Nothing is written (None is returned) for a
    learner that cannot save its state (a user's learner without ``state()``). The interest
    snapshots are not in it: ``interest.json`` holds them."""
    try:
        state = run_state(run.learner, evaluation, clock, run.bounds, None)
    except CheckpointError:
        return None
    return save_checkpoint(directory, run.learner.episode, state, run=run_identity(run.written))


def _finish(
    run: _Run, evaluation: EvaluationCallback, clock: _Clock, interest: InterestSnapshots
) -> dict[str, Any]:
    """Write the final outputs beside the run, then move them into place (summary.json last)."""
    from saht.plots import write_run_figures

    config, env, learner = run.config, run.env, run.learner
    out = config.run_dir
    wall, cpu = clock.elapsed()
    stage = rundir.staging(out)
    lengths = evaluation.evaluator.chosen_lengths(learner)
    write_chosen_lengths(stage / "chosen_lengths.csv", learner.episode, lengths, env)
    extra_outputs = getattr(learner, "write_outputs", None)
    if extra_outputs is not None:  # e.g. CHIME's models.json
        extra_outputs(stage)
    extra = {
        "clipped_outcomes": run.bounds[0].clipped,
        "clipped_evaluation_outcomes": run.bounds[1].clipped,
        "config_sha256": rundir.run_fingerprint(run.written),
    }
    summary = summarise(config, learner, evaluation.results, wall, cpu, extra)
    write_run_figures(stage, learner, evaluation.results, config.env)
    if any(snapshot["maps"] for snapshot in interest.snapshots):
        write_atomic(stage / "interest.json", lambda fh: _compact_json(fh, interest.snapshots))
    save_final_state(stage / FINAL_STATE, run, evaluation, (wall, cpu))
    write_json(stage / "summary.json", summary)
    (out / "error.json").unlink(missing_ok=True)
    rundir.publish(out, stage)
    return summary
