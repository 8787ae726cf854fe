"""Using what a run learned: :func:`load` a run directory's learner and environment.

A run saves the learner's state at its end in ``RUN_DIR/final/`` (a checkpoint of its last
episode, bound to the run); a run stopped before its end has its newest checkpoint in
``RUN_DIR/checkpoints/`` (with ``--checkpoint-every``). :func:`load` rebuilds the run from
``config.json`` (importing its recorded ``imports`` first), restores that state and returns a
:class:`LoadedRun`::

    run = saht.load("runs/simple-arm__sagg-riac__0")
    policy = run.learner.policy_for("hand", [0.3, 0.5])   # (n, primitive dim) or None
    reached = run.learner.reach("hand", [0.3, 0.5])       # the outcome reached, or None
    run.evaluate()                                         # the run's final evaluation again
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from saht.runs.checkpoint import latest_checkpoint
from saht.envs.base import Environment
from saht.core.errors import CheckpointError, ConfigError, RunDirectoryError, SahtError
from saht.learners.evaluation import EvaluationResult, Evaluator, load_test_goals
from saht.learners.base import Learner

__all__ = ["RUN_DEFAULTS", "LoadedRun", "load", "run"]

#: What ``saht run`` with no options does, and :func:`run`'s defaults: a short run of the
#: flagship setup.
RUN_DEFAULTS: dict[str, Any] = dict(
    env="yumi-table",
    env_config=None,
    learner="sgim-pb",
    episodes=2000,
    eval_every=500,
    seed=0,
)


def run(
    env: str = RUN_DEFAULTS["env"],
    learner: str = RUN_DEFAULTS["learner"],
    *,
    overwrite: bool = False,
    progress: bool = True,
    callbacks: list[Any] | None = None,
    figures: bool = True,
    **options: Any,
) -> dict[str, Any]:
    """Run one learning experiment from Python, with ``saht run``'s defaults; return its summary
    (``summary.json``'s content, plus ``run_dir``, the run directory).

    Args:
        env: registered environment name (``saht run``'s default: the YuMi table).
        learner: registered learner name (default ``sgim-pb``).
        overwrite: replace the run the directory already holds (removed whole first).
        progress: show a progress bar.
        callbacks: more callbacks of the episode loop (:class:`saht.learners.base.Callback`).
        figures: draw the run's figures at the end (False: none, as ``saht run --no-figures``).
        **options: any other field of :class:`saht.runs.config.RunConfig` (``episodes``,
            ``seed``, ``eval_every``, ``env_params``, ``learner_params``, ``out``, ``log``...);
            unset ones take ``saht run``'s defaults (:data:`RUN_DEFAULTS`), then RunConfig's.

    Raises:
        ConfigError: an unknown option or a bad value, named by its Python argument.
        RunDirectoryError: the run directory holds a run and ``overwrite`` is False.
    """
    from saht.runs import rundir
    from saht.runs.experiment import run_experiment
    from saht.runs.config import RunConfig

    _check_callbacks(callbacks)
    defaults = dict(RUN_DEFAULTS)
    for default, other in (("episodes", "primitives"), ("eval_every", "eval_every_primitives")):
        if options.get(other) is not None:  # a budget in primitives: the default episodes do not apply
            defaults.pop(default)
    values = {**defaults, **options, "env": env, "learner": learner}
    if env != RUN_DEFAULTS["env"] and "env_config" not in options:
        values["env_config"] = None
    resolved = RunConfig.from_dict(values).resolve()
    out = resolved.run_dir
    if rundir.holds_run(out) and not overwrite:
        raise RunDirectoryError(
            f"{out} already holds a run ({rundir.describe(out)}); pass overwrite=True to replace it, "
            "saht.runs.experiment.resume_experiment to continue it, or another out"
        )
    summary = run_experiment(
        resolved, progress=progress, extra_callbacks=callbacks, overwrite=overwrite, figures=figures
    )
    return {**summary, "run_dir": str(out)}


def _check_callbacks(callbacks: Any) -> None:
    """Refuse, before anything is written, ``callbacks`` that are not a list of callbacks
    (objects with ``on_start``, ``on_episode`` and ``on_end``, as :class:`Callback`)."""
    if callbacks is None:
        return
    if isinstance(callbacks, (str, bytes)) or not isinstance(callbacks, (list, tuple)):
        raise ConfigError(f"callbacks must be a list of saht.learners.base.Callback, got {callbacks!r}")
    for callback in callbacks:
        if not all(callable(getattr(callback, hook, None)) for hook in _CALLBACK_HOOKS):
            raise ConfigError(
                f"callbacks: {callback!r} is not a callback (a saht.learners.base.Callback, with "
                f"{', '.join(_CALLBACK_HOOKS)})"
            )


_CALLBACK_HOOKS = ("on_start", "on_episode", "on_end")


@dataclass
class LoadedRun:
    """A run's learner restored from its saved state.

    Attributes:
        path: the run directory.
        config: its ``config.json``.
        learner: the learner, in the state it was saved in (``learner.env`` is its environment).
        env: the learner's environment.
        eval_env: the run's evaluation environment (a second instance, as in the run).
        test_goals: the run's test sets (``test_goals.npz``), name → ``(n, dim)`` goals.
        evaluator: the run's evaluation protocol (its resets, K and R; docs/protocol.md).
        episode: the episode of the saved state.
        finished: the state is the run's final state (else its newest checkpoint).
        results: the run's evaluations up to ``episode``, at full precision.
        state_path: the checkpoint file the state was read from.
    """

    path: Path
    config: dict[str, Any]
    learner: Learner
    env: Environment
    eval_env: Environment
    test_goals: dict[str, np.ndarray]
    evaluator: Evaluator
    episode: int
    finished: bool
    results: list[EvaluationResult]
    state_path: Path

    def goal_seed(self, test_set: str, index: int, repeat: int = 0) -> int:
        """The reset seed the run's evaluation gives attempt ``repeat`` of goal ``index`` of
        ``test_set`` (the goals of all test sets are numbered one after the other, in order)."""
        return self.evaluator.reset_seed(test_set, index, repeat)

    def subspace(self, test_set: str) -> str:
        """The outcome subspace of a test set."""
        return self.eval_env.test_set_subspace(test_set)

    def reach_test_goal(self, test_set: str, index: int, repeat: int = 0) -> np.ndarray | None:
        """Reach test goal ``index`` of ``test_set`` exactly as the run's evaluation did (on the
        evaluation environment, from the same reset, within the same K); the outcome reached,
        or None."""
        return self.evaluator.reach(self.learner, test_set, index, repeat)

    def evaluate(self) -> list[EvaluationResult]:
        """Evaluate the learner on the run's test goals as the run does (one result per test set);
        for a finished run, these are its final evaluation's errors."""
        return self.evaluator.evaluate(self.learner)

    def goal_errors(self) -> dict[str, np.ndarray]:
        """Per test set, one row per goal: (normalised error, raw error, primitives executed), as
        the run's evaluation attempts them (averaged over its attempts); their means are
        :meth:`evaluate`'s."""
        return self.evaluator.goal_errors(self.learner)

    def final_errors(self) -> dict[str, float]:
        """The mean errors of the run's last evaluation up to :attr:`episode`, per test set."""
        last = self.results[-1].episode
        return {r.test_set: r.mean_error for r in self.results if r.episode == last}


def load(run_dir: str | Path) -> LoadedRun:
    """Load a run's learner from its final state (or, for a run not finished, its newest
    checkpoint).

    Raises:
        ConfigError: ``run_dir`` is not a run directory (no readable ``config.json``, or one this
            saht cannot build).
        CheckpointError: it holds no saved state, or a corrupt one or one of another run.
    """
    from saht.runs.experiment import FINAL_STATE, _build, _read_config, _restore, make_evaluator

    if not isinstance(run_dir, (str, os.PathLike)) or not str(run_dir) or "\x00" in str(run_dir):
        raise ConfigError(f"saht.load needs the path of a run directory (a str or Path), got {run_dir!r}")
    path = Path(run_dir)
    try:
        resolved, written = _read_config(path)
    except ConfigError as err:
        raise ConfigError(
            str(err).replace("is not a resumable run directory", "is not a run directory")
        ) from None
    final = latest_checkpoint(path / FINAL_STATE)
    state_path = final or latest_checkpoint(path / "checkpoints")
    if state_path is None:
        raise CheckpointError(
            f"{path} holds no saved state (no {FINAL_STATE}/ or checkpoints/): run it to its end with this "
            "saht, or with --checkpoint-every"
        )
    run = _build(resolved, path, written)
    restored = _restore(run, state_path)
    assert restored is not None
    test_goals = _test_goals(path, run.env)
    return LoadedRun(
        path=path,
        config=written,
        learner=run.learner,
        env=run.env,
        eval_env=run.eval_env,
        test_goals=test_goals,
        evaluator=make_evaluator(run.config, run.eval_env, test_goals),
        episode=run.learner.episode,
        finished=final is not None,
        results=restored.results,
        state_path=state_path,
    )


def _test_goals(path: Path, env: Environment) -> dict[str, np.ndarray]:
    """The run's test goals (``test_goals.npz``), which must be those the environment gives."""
    try:
        saved = load_test_goals(path / "test_goals.npz")
    except SahtError as err:
        raise ConfigError(f"{path} is not a complete run directory: {err}") from None
    now = env.test_goals()
    if saved.keys() != now.keys() or not all(np.array_equal(saved[k], now[k]) for k in now):
        raise ConfigError(
            f"{path}/test_goals.npz holds other test goals than the environment gives now; the "
            "environment changed since the run"
        )
    return saved
