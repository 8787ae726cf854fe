"""What a run writes as it goes: the rows of ``evaluation.csv``, ``episodes.csv`` and
``chosen_lengths.csv`` (appended and flushed at every evaluation by :class:`LiveOutputs`), the
checkpoints (:class:`CheckpointCallback`), ``summary.json`` and the run's clock."""

from __future__ import annotations

import csv
import dataclasses
import math
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from saht._version import __version__
from saht.runs.callbacks import EvaluationCallback, InterestSnapshots
from saht.runs.checkpoint import save_checkpoint
from saht.envs.checker import OutcomeBounds
from saht.learners.evaluation import EvaluationResult
from saht.core.files import write_atomic
from saht.core.provenance import provenance
from saht.learners.base import EPISODE_COLUMNS, Callback, Learner
from saht.learners.strategies.teachers import teacher_summary
from saht.learners.models.truth import hierarchy_columns, hierarchy_rows, true_edges
from saht.runs.config import RunConfig
from saht.runs.rundir import CHOSEN_LENGTH_COLUMNS, EVALUATION_COLUMNS

__all__ = [
    "CompileTimer",
    "CheckpointCallback",
    "LiveOutputs",
    "RunClock",
    "episode_columns",
    "episode_rows",
    "run_state",
    "summarise",
    "write_chosen_lengths",
    "write_episodes",
    "write_evaluation",
]


def _fmt(value: float) -> str:
    return "" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.8g}"


def evaluation_rows(results: list[EvaluationResult]) -> list[list]:
    """The rows of ``evaluation.csv`` (:data:`~saht.runs.rundir.EVALUATION_COLUMNS`) of ``results``."""
    return [
        [
            r.episode,
            r.test_set,
            _fmt(r.mean_error),
            _fmt(r.mean_raw_error),
            r.primitives,
            r.attempt_primitives,
            _fmt(r.coverage),
            _fmt(r.kl_coverage),
        ]
        for r in results
    ]


def write_evaluation(path: Path, results: list[EvaluationResult]) -> None:
    """evaluation.csv: one row per (evaluation episode, test set)."""
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(EVALUATION_COLUMNS)
        writer.writerows(evaluation_rows(results))


def write_chosen_lengths(path: Path, episode: int, lengths: dict[str, np.ndarray], env) -> None:
    """chosen_lengths.csv: per test goal, the number of primitives of the policy the learner
    chooses for it without exploration noise (0: none reaches the subspace), at ``episode``."""
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(CHOSEN_LENGTH_COLUMNS)
        for name, values in lengths.items():
            subspace = env.test_set_subspace(name)
            writer.writerows([episode, name, subspace, i, int(n)] for i, n in enumerate(values))


def write_hierarchy(path: Path, learner: Learner, env, results: list[EvaluationResult]) -> bool:
    """hierarchy.csv (:mod:`saht.learners.models.truth`): at every evaluation, the learner's H scored
    against the environment's true dependency graph. Written only by learners with a hierarchy
    H (``chime``, ``saht``) on environments that declare ``dependencies``; returns whether it was."""
    hierarchy, dependencies = getattr(learner, "hierarchy", None), getattr(env, "dependencies", None)
    if hierarchy is None or dependencies is None:
        return False
    truth = true_edges(dependencies, list(env.outcome_spaces), env.policy_space.name)
    episodes = list(dict.fromkeys(r.episode for r in results))
    rows = hierarchy_rows(hierarchy, learner.transitions.episode.data, truth, episodes)
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(hierarchy_columns(truth))
        writer.writerows([_fmt(v) if isinstance(v, float) else v for v in row] for row in rows)
    return True


def episode_columns(learner: Learner) -> tuple[str, ...]:
    """The header of a learner's ``episodes.csv``: :data:`~saht.runs.rundir.EPISODE_COLUMNS`, then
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
    compile_seconds: float = 0.0,
) -> dict[str, Any]:
    """summary.json: final error per test set, mean final error, the budget spent (episodes and
    primitives executed by learning; the primitives of the teachers' demonstrations and of the
    evaluation attempts apart), the evaluation protocol (K, R), speed, failures and the run's
    identity (``config_sha256``, the fingerprint of its ``config.json``) and its ``provenance``
    (:func:`saht.core.provenance.provenance`: Python's and the numeric libraries' versions, the
    CPU model).

    ``compile_seconds`` (numba's compilation during the run, :class:`CompileTimer`) is reported
    apart: ``episodes_per_second`` is over the wall time less it. ``warnings``, present only
    when there is one, lists what the learner says about how it ended
    (:meth:`~saht.learners.Learner.run_warnings`, e.g. CHIME keeping no model)."""
    last = max(r.episode for r in results)
    final = {r.test_set: r.mean_error for r in results if r.episode == last}
    final_raw = {r.test_set: r.mean_raw_error for r in results if r.episode == last}
    return {
        "final_error": final,
        "final_raw_error": final_raw,
        "mean_final_error": float(np.mean(list(final.values()))),
        "episodes": learner.episode,
        "primitives": learner.primitives,
        "budget_unit": config.budget_unit,
        "teacher_demonstration_primitives": teacher_demonstration_primitives(learner),
        "evaluation_primitives": sum(r.attempt_primitives for r in results),
        "eval_budget": learner.evaluation_budget(),
        "wall_seconds": wall,
        "cpu_seconds": cpu,
        "compile_seconds": compile_seconds,
        "episodes_per_second": learner.episode / learning
        if (learning := wall - compile_seconds) > 0
        else float("inf"),
        "failed_episodes": learner.failed_episodes,
        **({"teachers": teachers} if (teachers := teacher_summary(learner)) is not None else {}),
        "env": config.env,
        "learner": config.learner,
        "seed": config.seed,
        **({"warnings": warnings} if (warnings := run_warnings(learner)) else {}),
        **(extra or {}),
        "saht_version": __version__,
        "provenance": provenance(),
    }


def run_warnings(learner: Learner) -> list[str]:
    """What the run says about itself: the learner's (:meth:`~saht.learners.Learner.run_warnings`,
    e.g. CHIME keeping no model), then the environment's about its test sets (the ``gym:``
    adapter's ``test_set_warnings``: a test set within what random babbling reaches)."""
    lines = list(getattr(learner, "run_warnings", list)())
    test_sets = getattr(learner.env, "test_set_warnings", None)
    return lines + (list(test_sets()) if callable(test_sets) else [])


def teacher_demonstration_primitives(learner: Learner) -> int:
    """Primitives in the policy demonstrations of the teachers the learner asked (each was
    replayed once by its environment to check it): not counted as learning. A procedural
    teacher's demonstrations are outcome pairs, whose solving the environment does not report."""
    total = 0
    for strategy in learner.strategies.values():
        count = getattr(strategy, "demonstration_primitives", None)
        if count is not None:
            total += count()
    return total


class LiveOutputs(Callback):
    """Appends ``evaluation.csv`` and ``episodes.csv`` as the run goes: at every evaluation (and
    at the start and end of learning), the new evaluation rows and the rows of every episode
    since, flushed to the operating system, so that a killed run keeps all of them.

    Give it the evaluation period and put it right after the :class:`EvaluationCallback`.
    """

    def __init__(
        self, run_dir: Path, evaluation: EvaluationCallback, every: int, every_primitives: int | None = None
    ) -> None:
        super().__init__(every, every_primitives)
        self.run_dir = Path(run_dir)
        self.evaluation = evaluation
        self._files: dict[str, Any] = {}
        self._written = {"evaluation": 0, "episodes": 0}

    def open(self, learner: Learner) -> None:
        """Write both files anew up to the learner's state (atomically), then open them to append."""
        results = self.evaluation.results
        paths = {"evaluation": self.run_dir / "evaluation.csv", "episodes": self.run_dir / "episodes.csv"}
        write_atomic(paths["evaluation"], lambda fh: _csv(fh, EVALUATION_COLUMNS, evaluation_rows(results)))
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
        csv.writer(self._files["evaluation"], lineterminator="\n").writerows(evaluation_rows(results))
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
        clock: RunClock,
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
        "evaluation": [_checkpointed(r) for r in evaluation.results],
        "clock": list(clock),
        "clipped": [b.clipped for b in bounds] if bounds else [0, 0],
        "interest": interest.snapshots if interest is not None else [],
    }


#: What a checkpoint does not keep of an evaluation: its coverage, computed again from the
#: learner's memory when the run resumes (:func:`saht.learners.coverage.with_coverage`).
_DERIVED = ("coverage", "kl_coverage")


def _checkpointed(result: EvaluationResult) -> dict[str, Any]:
    return {k: v for k, v in dataclasses.asdict(result).items() if k not in _DERIVED}


class CompileTimer:
    """The seconds numba spends compiling while :meth:`measure`'s block runs (a process's first
    run compiles saht's kernels, which can take seconds; later ones load them from numba's
    cache), so that a run's speed is reported without it."""

    def __init__(self) -> None:
        self.seconds = 0.0

    def _add(self, duration: float) -> None:
        self.seconds += duration

    @contextmanager
    def measure(self) -> Iterator[CompileTimer]:
        """Count numba's compilations (outermost ones: nested compiles are inside them); numba
        is not imported for it (a run that calls no kernel never imports numba)."""
        from saht.core._numeric import compilation_seconds

        with compilation_seconds(self._add):
            yield self


class RunClock:
    """Wall and CPU time of a run, carried over across resumes."""

    def __init__(self, wall: float = 0.0, cpu: float = 0.0) -> None:
        self.base_wall, self.base_cpu = wall, cpu
        self.wall0, self.cpu0 = time.perf_counter(), time.process_time()

    def elapsed(self) -> tuple[float, float]:
        return (
            self.base_wall + time.perf_counter() - self.wall0,
            self.base_cpu + time.process_time() - self.cpu0,
        )
