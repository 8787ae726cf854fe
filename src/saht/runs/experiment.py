"""Runs: building a run from its configuration (:mod:`saht.runs.config`), learning with the run's
callbacks, resuming it from a checkpoint, and writing its final outputs.

A run directory holds ``config.json`` (everything needed to rerun), ``test_goals.npz``,
``evaluation.csv`` (``episode, subspace, mean_error, mean_raw_error``), ``episodes.csv`` (one row
per episode), ``chosen_lengths.csv`` (the length of the policy chosen for every test goal at the
end, the paper's Fig. 7 measure), ``summary.json``, ``figures/`` (unless the run is asked for
none: ``figures=False``, ``saht run --no-figures``) and ``final/`` (the learner's final state,
read by :func:`saht.load`).

``evaluation.csv`` and ``episodes.csv`` grow as the run goes: at every evaluation, its rows and
those of every episode since are appended and flushed, so a killed run keeps every row up to its
last evaluation; :func:`resume_experiment` cuts them back to its checkpoint and continues them.
The other outputs are written at the end, beside the run, and moved into place when complete
(:mod:`saht.runs.rundir`, which also decides who may write a run directory). What is written as the
run goes is :mod:`saht.runs.outputs`.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from saht.envs.remote.errors import RemoteStop
from saht.runs import remote, rundir
from saht.runs.callbacks import EvaluationCallback, FailureLimit, InterestSnapshots, ProgressCallback
from saht.runs.checkpoint import latest_checkpoint, load_checkpoint, save_checkpoint
from saht.envs.checker import OutcomeBounds, bound_outcomes, call_environment, check_environment
from saht.core.errors import CheckpointError, ConfigError, EnvironmentFailure, RunDirectoryError, SahtError
from saht.learners.evaluation import EvaluationResult, Evaluator, save_test_goals
from saht.core.files import read_regular, write_atomic, write_compact_json, write_json
from saht.learners.base import Callback, Learner
from saht.runs.live_log import make_logger
from saht.runs.eval_pool import EvaluationPool
from saht.runs.plugins import import_user_modules
from saht.runs.config import (
    STOCHASTIC_EVAL_REPEATS,
    ResolvedRun,
    RunConfig,
    full_config,
    replacements,
    run_identity,
    run_name,
)
from saht.core.seeding import derive_seed
from saht.runs.outputs import (
    CheckpointCallback,
    CompileTimer,
    LiveOutputs,
    RunClock,
    run_state,
    summarise,
    write_chosen_lengths,
    write_hierarchy,
)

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
class _Run:
    """Everything a run is built from: its configuration (as given, and resolved once), its
    directory, config.json, environments, learner."""

    resolved: ResolvedRun
    out: Path
    written: dict[str, Any]
    env: Any
    eval_env: Any
    learner: Learner
    bounds: tuple[OutcomeBounds, OutcomeBounds]
    figures: bool = True

    @property
    def config(self) -> RunConfig:
        """The run's configuration as given."""
        return self.resolved.config


@dataclass
class _Restored:
    """What a checkpoint restores besides the learner."""

    results: list[EvaluationResult]
    clock: tuple[float, float]
    clipped: list[int]
    path: Path
    interest: list[dict[str, Any]] = field(default_factory=list)


def run_experiment(
    config: RunConfig | ResolvedRun,
    progress: bool = True,
    extra_callbacks: list[Callback] | None = None,
    overwrite: bool = False,
    eval_workers: int = 1,
    eval_servers: tuple[str, ...] = (),
    figures: bool = True,
) -> dict[str, Any]:
    """Run one learning experiment and write its run directory; return the summary.

    Args:
        config: the run, as given or already resolved (:meth:`RunConfig.resolve`, which is
            called here otherwise: the registrations are looked up once per run).
        progress: show a progress bar.
        extra_callbacks: more callbacks of the episode loop.
        overwrite: replace a run that the directory already holds (what it wrote is removed
            first, see :func:`saht.runs.rundir.remove_run`); without it, such a directory is refused
            and left unchanged, and a directory holding files named as a run's but no saht run
            is refused either way.
        eval_workers: make the open-loop test-goal attempts on this many environment instances
            at once (:class:`~saht.runs.eval_pool.EvaluationPool`; the same results).
        eval_servers: on a remote world, servers of the same world the workers use (one worker
            per server at least).
        figures: draw the run's figures into ``figures/`` at the end; False skips them (and
            matplotlib's import): every other file is the same, and ``saht report`` or
            ``saht plot`` draw from those files later.

    Raises:
        ConfigError: the configuration is invalid (checked before anything is written).
        RunDirectoryError: the directory holds a run (without ``overwrite``), another process is
            writing it, or it cannot be written.
        EnvironmentFailure: the environment fails saht's checks.
        TooManyFailures: more than ``config.max_failed_fraction`` of the episodes failed.
    """
    resolved = config if isinstance(config, ResolvedRun) else config.resolve()
    out = resolved.run_dir
    rundir.refuse_unless_overwrite(out, overwrite)
    run = dataclasses.replace(_build(resolved, out, None), figures=figures)
    remote.check_eval_servers(run.env, eval_servers)
    with _writing(out):
        if overwrite:
            rundir.remove_run(out)
        else:
            rundir.refuse_unless_overwrite(out, False, locked_here=True)  # written meanwhile?
        rundir.record_outputs(out, rundir.LIVE_OUTPUTS)
        write_json(out / "config.json", run.written)
        return _learn(run, None, progress, extra_callbacks, (eval_workers, tuple(eval_servers)))


def resume_experiment(
    run_dir: Path,
    progress: bool = True,
    extra_callbacks: list[Callback] | None = None,
    eval_workers: int = 1,
    eval_servers: tuple[str, ...] = (),
    figures: bool = True,
) -> dict[str, Any]:
    """Continue a run from its newest checkpoint (or from scratch if it has none).

    The outputs equal those of an uninterrupted run with the same configuration. A finished run
    is left as it is (its summary is returned). ``figures=False``: no ``figures/`` at the end
    (:func:`run_experiment`).

    Raises:
        ConfigError: ``run_dir`` holds no readable config.json.
        CheckpointError: the newest checkpoint is corrupt, edited, of another run or
            configuration, or of another format version (nothing is changed).
        RunDirectoryError: another process is writing the run, or it cannot be written.
    """
    run_dir = Path(run_dir)
    resolved, written = _read_config(run_dir)
    rundir.refuse_if_locked(run_dir)
    try:
        return dict(rundir.read_finished_run(run_dir).summary)
    except RunDirectoryError:
        pass  # not finished (or its final outputs are damaged): resume
    run = dataclasses.replace(_build(resolved, run_dir, written), figures=figures)
    remote.check_eval_servers(run.env, eval_servers)
    restored = _restore(run, latest_checkpoint(run_dir / "checkpoints"))
    with _writing(run_dir):
        newest = latest_checkpoint(run_dir / "checkpoints")
        if (restored.path if restored else None) != newest:
            raise RunDirectoryError(f"{run_dir} changed while it was being resumed; run saht resume again")
        _check_test_goals(run)
        rundir.record_outputs(run_dir, rundir.LIVE_OUTPUTS)
        return _learn(run, restored, progress, extra_callbacks, (eval_workers, tuple(eval_servers)))


@contextmanager
def _writing(path: Path) -> Iterator[Path]:
    """Hold the run directory's lock; the operating system's errors become one-line errors."""
    try:
        with rundir.locked(path) as locked:
            yield locked
    except OSError as err:
        raise rundir.system_error(err, "write the run") from err


def _read_config(run_dir: Path) -> tuple[ResolvedRun, dict[str, Any]]:
    if not run_dir.is_dir():
        raise ConfigError(f"{run_dir} is not a resumable run directory: no such directory")
    try:
        written = rundir.read_json(run_dir / "config.json", "run configuration")
        if not isinstance(written, dict) or not isinstance(written.get("run"), dict):
            raise ConfigError("it holds no run configuration")
        config = RunConfig.from_dict({**written["run"], "out": str(run_dir)})
    except (SahtError, TypeError) as err:
        raise ConfigError(f"{run_dir} is not a resumable run directory: {err}") from None
    try:
        import_user_modules(config.imports if isinstance(config.imports, list) else [])
    except ConfigError as err:
        raise ConfigError(
            f"the run in {run_dir} cannot be rebuilt here: {err} (config.json's imports name "
            "the modules that registered its environment or learner)"
        ) from None
    try:
        resolved = config.resolve()
    except (SahtError, TypeError) as err:
        raise ConfigError(f"{run_dir} is not a resumable run directory: {err}") from None
    return resolved, written


def _build(resolved: ResolvedRun, out: Path, written: dict[str, Any] | None) -> _Run:
    """Environments and learner of the resolved run, checked; ``written`` is its config.json if
    the run exists (resume), else it is made here."""
    config = resolved.config
    env = resolved.make_env()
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
    eval_env = remote.evaluation_world(env) or resolved.make_env()
    bounds += (bound_outcomes(eval_env, config.outside_box),)
    try:
        learner = resolved.make_learner(env)
        learner.eval_budget = config.eval_budget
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
    full = json.loads(json.dumps(full_config(resolved, env, learner), default=rundir.json_default))
    if written is None:
        written = full
    elif rundir.run_fingerprint(full) != rundir.run_fingerprint(written):
        raise ConfigError(
            f"{out}/config.json does not describe the run this saht builds from it "
            "(edited, or written by another saht version); start it again with saht run --overwrite"
        )
    return _Run(resolved, out, written, env, eval_env, learner, bounds)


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
    if run.config.episodes is not None and episode > run.config.episodes:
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
    results = _restored_results(path, state["evaluation"], learner, run.config, names)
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


def evaluation_episodes(learner: Learner, config: RunConfig, upto: int) -> list[int]:
    """The episodes up to ``upto`` at which the run's schedule evaluates: 0, then every
    ``eval_every`` episodes, or each episode whose primitives cross a multiple of
    ``eval_every_primitives`` (as the learner's log records them)."""
    period = config.eval_every_primitives
    if period is None:
        return list(range(0, upto + 1, config.eval_every))
    after = np.cumsum(learner.log.policy_length.data[:upto], dtype=np.int64)
    before = after - learner.log.policy_length.data[:upto]
    return [0, *(np.flatnonzero(after // period > before // period) + 1).tolist()]


def _restored_results(
    path: Path, data: Any, learner: Learner, config: RunConfig, names: list[str]
) -> list[EvaluationResult]:
    """The evaluations a checkpoint of episode E holds: one per test set at each episode of
    :func:`evaluation_episodes` up to E, and, in the state at the end of the run (its budget
    spent), at E itself when the schedule does not evaluate there (the run's final
    evaluation); the primitives of each as the log counts them."""
    episode = learner.episode
    episodes = evaluation_episodes(learner, config, episode)
    ended = episode == config.episodes or (
        config.primitives is not None and learner.primitives >= config.primitives
    )
    extra = isinstance(data, list) and len(data) > len(episodes) * len(names)
    if ended and episodes[-1] != episode and extra:
        episodes.append(episode)
    if not isinstance(data, list) or len(data) != len(episodes) * len(names):
        raise CheckpointError(f"checkpoint {path} does not hold the evaluations up to episode {episode}")
    expected = [(e, name) for e in episodes for name in names]
    return [
        _restored_result(path, item, e, name, learner) for item, (e, name) in zip(data, expected, strict=True)
    ]


def _restored_result(path: Path, item: Any, episode: int, name: str, learner: Learner) -> EvaluationResult:
    """One evaluation of a checkpoint, checked (checkpoints from before primitives were
    counted lack them: they are counted from the log, the attempts' as 0)."""
    fields = {f.name for f in dataclasses.fields(EvaluationResult)}
    required = {"episode", "test_set", "mean_error", "mean_raw_error"}
    ok = isinstance(item, dict) and required <= set(item) <= fields
    ok = ok and item["episode"] == episode and item["test_set"] == name
    errors = [item.get("mean_error"), item.get("mean_raw_error")] if ok else []
    counts = [item.get("primitives", 0), item.get("attempt_primitives", 0)] if ok else []
    numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in errors)
    if (
        not ok
        or not numbers
        or not all(isinstance(c, int) and not isinstance(c, bool) and c >= 0 for c in counts)
    ):
        raise CheckpointError(f"checkpoint {path}: evaluation {episode} of {name!r} is malformed")
    primitives = learner.log.primitives_before(episode)
    if "primitives" in item and item["primitives"] != primitives:
        raise CheckpointError(f"checkpoint {path}: evaluation {episode} of {name!r} does not match its log")
    return EvaluationResult(episode, name, float(errors[0]), float(errors[1]), primitives, counts[1])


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
    path = run.out / "test_goals.npz"
    try:
        with np.load(io.BytesIO(read_regular(path)), allow_pickle=False) as saved:
            before = {name: saved[name] for name in saved.files}
    except (OSError, ValueError, EOFError):
        return  # missing or unreadable: written again
    now = call_environment(run.env, "test_goals()", run.env.test_goals)
    if before.keys() != now.keys() or not all(np.array_equal(before[k], now[k]) for k in now):
        raise ConfigError(
            f"{path} holds other test goals than the environment gives now; the environment changed "
            "since the run started"
        )


def evaluation_seed(env) -> int:
    """The base seed of a run's evaluation resets, from the test stream: the environment's
    ``test_set_seed`` (0 when it has none), never the run's seed, so that every run, learner
    and seed meets the same test situations (test goal ``i``, attempt ``r`` of ``N`` goals in
    all, meets ``reset(seed=base + r·N + i)``)."""
    return derive_seed(int(getattr(env, "test_set_seed", 0) or 0) % 2**63, "evaluation") % 2**31


def eval_repeats(config: RunConfig, env) -> int:
    """R of the run: ``config.eval_repeats``, else 1 on a deterministic environment and
    :data:`~saht.runs.config.STOCHASTIC_EVAL_REPEATS` on a stochastic one."""
    if config.eval_repeats is not None:
        return config.eval_repeats
    return 1 if getattr(env, "deterministic", False) is True else STOCHASTIC_EVAL_REPEATS


def make_evaluator(config: RunConfig, eval_env, test_goals: dict[str, np.ndarray]) -> Evaluator:
    """The run's evaluation protocol: its test goals from the test stream's resets, K =
    ``config.eval_budget`` and R = :func:`eval_repeats` (docs/protocol.md)."""
    return Evaluator(
        eval_env,
        test_goals,
        evaluation_seed(eval_env),
        budget=config.eval_budget,
        repeats=eval_repeats(config, eval_env),
    )


def _learn(
    run: _Run,
    restored: _Restored | None,
    progress: bool,
    extra_callbacks: list[Callback] | None,
    eval_pool: tuple[int, tuple[str, ...]] = (1, ()),
) -> dict:
    config, env, learner, out = run.config, run.env, run.learner, run.out
    remote.attach_session_log(env, out, learner.episode)
    test_goals = call_environment(env, "test_goals()", env.test_goals)
    write_atomic(out / "test_goals.npz", lambda fh: save_test_goals(fh, test_goals), binary=True)
    every = (config.eval_every or 1, config.eval_every_primitives)
    evaluation = EvaluationCallback(make_evaluator(config, run.eval_env, test_goals), *every)
    if eval_pool[0] > 1 or eval_pool[1]:
        evaluation.evaluator.pool = EvaluationPool(
            config, run.eval_env, evaluation.evaluator.seed, *eval_pool
        )
    clock = RunClock()
    if restored is not None:
        evaluation.restore(list(restored.results), learner)
        clock = RunClock(*restored.clock)
        for bounds, clipped in zip(run.bounds, restored.clipped, strict=True):
            bounds.clipped = clipped
    interest = InterestSnapshots(*every)
    if restored is not None:
        interest.snapshots = list(restored.interest)
    live = LiveOutputs(out, evaluation, *every)
    minimum = min(config.episodes or FAILURE_LIMIT_MINIMUM, FAILURE_LIMIT_MINIMUM)
    callbacks: list[Callback] = [
        evaluation,
        interest,
        live,
        FailureLimit(config.max_failed_fraction, every[0], minimum, repr(config.env), every[1]),
        *(extra_callbacks or []),
    ]
    logger = make_logger(config.log, out, evaluation, *every)
    if logger is not None:
        callbacks.insert(1, logger)  # after the evaluation: it logs the evaluation's results
    if config.checkpoint_every:
        identity = run_identity(run.written)
        callbacks.append(
            CheckpointCallback(
                config.checkpoint_every, out, evaluation, clock, identity, run.bounds, interest
            )
        )
    identity = run_identity(run.written)
    boundary = remote.StopAtBoundary(
        lambda lrn: save_checkpoint(
            out / "checkpoints",
            lrn.episode,
            run_state(lrn, evaluation, clock.elapsed(), run.bounds, interest),
            run=identity,
        )
    )
    callbacks.insert(0, boundary)
    if progress:
        total, unit = config.primitives or config.episodes, config.budget_unit
        bar = ProgressCallback(total, description=run.resolved.name, evaluation=evaluation, unit=unit)
        callbacks.append(bar)
    live.open(learner)
    compiling = CompileTimer()
    try:
        with compiling.measure(), remote.stop_handling(env, boundary):
            learner.learn(config.episodes, callbacks, primitives=config.primitives)
    except RemoteStop as err:
        message = remote.stopped_message(err, out / "checkpoints")
        write_json(out / "error.json", {"type": type(err).__name__, "message": message})
        raise remote.RunStopped(message) from None
    except (SahtError, SystemExit) as err:
        write_json(out / "error.json", {"type": type(err).__name__, "message": str(err)})
        raise
    finally:
        live.close()
        if evaluation.evaluator.pool is not None:
            evaluation.evaluator.pool.close()
        remote.detach_session_log()
    return _finish(run, evaluation, clock, interest, compiling.seconds)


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
    run: _Run,
    evaluation: EvaluationCallback,
    clock: RunClock,
    interest: InterestSnapshots,
    compile_seconds: float = 0.0,
) -> dict[str, Any]:
    """Write the final outputs beside the run, then move them into place (summary.json last);
    the figures unless the run is asked for none."""
    config, env, learner, out = run.config, run.env, run.learner, run.out
    wall, cpu = clock.elapsed()
    stage = rundir.staging(out)
    lengths = evaluation.evaluator.chosen_lengths(learner)
    write_chosen_lengths(stage / "chosen_lengths.csv", learner.episode, lengths, env)
    extra_outputs = getattr(learner, "write_outputs", None)
    if extra_outputs is not None:  # e.g. CHIME's models.json
        extra_outputs(stage)
    write_hierarchy(stage / "hierarchy.csv", learner, env, evaluation.results)
    extra = {
        "clipped_outcomes": run.bounds[0].clipped,
        "clipped_evaluation_outcomes": run.bounds[1].clipped,
        "config_sha256": rundir.run_fingerprint(run.written),
        **({"replaced": replaced} if (replaced := replacements(run.written)) else {}),
        **remote.remote_summary(env),
        **(learner.summary_extra() if hasattr(learner, "summary_extra") else {}),
    }
    summary = summarise(config, learner, evaluation.results, wall, cpu, extra, compile_seconds)
    if run.figures:
        from saht.runs.figures import write_run_figures  # matplotlib only when the figures are drawn

        write_run_figures(stage, learner, evaluation.results, remote.world_name(env, config.env), lengths)
    if any(snapshot["maps"] for snapshot in interest.snapshots):
        write_compact_json(stage / "interest.json", interest.snapshots)
    save_final_state(stage / FINAL_STATE, run, evaluation, (wall, cpu))
    write_json(stage / "summary.json", summary)
    (out / "error.json").unlink(missing_ok=True)
    rundir.publish(out, stage)
    return summary
