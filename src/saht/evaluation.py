"""The evaluation protocol (docs/algorithms.md §8): fixed test sets, best policy, normalised error."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from saht.envs.base import Environment
from saht.envs.checker import checked_outcome, outcome_bounds
from saht.errors import EnvironmentFailure

__all__ = ["Evaluator", "EvaluationResult", "save_test_goals", "load_test_goals"]


@dataclass(frozen=True)
class EvaluationResult:
    """Mean error of one test set at one point of learning.

    Attributes:
        episode: episodes done when evaluated.
        test_set: the test set's name (usually its subspace's name).
        mean_error: mean normalised distance (÷√dim, in [0, 1]); an absent outcome counts 1.
        mean_raw_error: the same in the subspace's own units; an absent outcome counts the box's
            diagonal (for comparison with published figures such as Explauto's).
    """

    episode: int
    test_set: str
    mean_error: float
    mean_raw_error: float


class Evaluator:
    """Evaluates a learner on fixed test goals, each on a freshly reset environment.

    Every goal i is attempted with the learner's best policy (no exploration noise) after
    ``env.reset(seed=seed + i)``, so every learner and evaluation round meets the same noise.
    A learner that acts closed loop (CHIME's plans) defines ``attempt(env, subspace, goal)``:
    it is then called on the reset environment instead, and returns the outcomes of everything
    it executed there.

    On a :attr:`~saht.envs.base.Environment.deterministic` environment, a goal whose best policy
    is the one it had at the previous evaluation is not run again: its outcome is the one that
    policy reached then (the same reset seed and primitives give the same outcome), and the
    outcomes it had clipped onto the box are counted again.

    Args:
        env: an environment instance used only for evaluation.
        test_goals: test-set name → ``(n, dim)`` goals.
        seed: base seed of the evaluation resets.
    """

    def __init__(self, env: Environment, test_goals: dict[str, np.ndarray], seed: int = 0) -> None:
        self.env = env
        self.test_goals = {k: np.asarray(v, dtype=float) for k, v in test_goals.items()}
        self.seed = int(seed)
        self.lengths: dict[str, np.ndarray] = {}
        self.lengths_episode: int | None = None
        self._reuse = getattr(env, "deterministic", False) is True
        self._last_runs: dict[int, tuple[bytes, np.ndarray | None, int]] = {}

    def evaluate(self, learner, episode: int | None = None) -> list[EvaluationResult]:
        """Mean error per test set for ``learner`` now.

        Also sets :attr:`lengths`: per test set, the number of primitives of the policy the learner
        chose for each goal (0 when it had none), the paper's Fig. 7 measure, and
        :attr:`lengths_episode`.
        """
        episode = learner.episode if episode is None else episode
        results = []
        self.lengths = {}
        for name, attempts in self.goal_errors(learner).items():
            self.lengths[name] = attempts[:, 2].astype(int)
            results.append(
                EvaluationResult(episode, name, float(attempts[:, 0].mean()), float(attempts[:, 1].mean()))
            )
        self.lengths_episode = episode
        return results

    def goal_errors(self, learner) -> dict[str, np.ndarray]:
        """Per test set, one row per test goal: (normalised error, raw error, primitives
        executed), each goal attempted on the environment reset as :meth:`evaluate` does."""
        errors = {}
        offset = 0
        for name, goals in self.test_goals.items():
            subspace = self.env.test_set_subspace(name)
            attempts = [self._error(learner, subspace, g, offset + i) for i, g in enumerate(goals)]
            errors[name] = np.array(attempts, dtype=float).reshape(len(goals), 3)
            offset += len(goals)
        return errors

    def chosen_lengths(self, learner) -> dict[str, np.ndarray]:
        """Per test set, the length of the policy ``learner`` chooses now for each goal (Fig. 7).

        Reuses the lengths of the latest :meth:`evaluate` when it was at the learner's current
        episode, else evaluates again (evaluation never changes what a learner has learned).
        """
        if self.lengths_episode != learner.episode:
            self.evaluate(learner)
        return {name: lengths.copy() for name, lengths in self.lengths.items()}

    def _error(self, learner, subspace: str, goal: np.ndarray, index: int) -> tuple[float, float, int]:
        """(normalised error, raw error, number of primitives executed) of one test goal."""
        space = self.env.outcome_spaces[subspace]
        absent = (1.0, float(np.linalg.norm(space.range)))
        if hasattr(learner, "attempt"):  # closed-loop learners (CHIME): act with feedback
            reached, length = self._attempt(learner, subspace, goal, index)
        else:
            policy = learner.best_policy(subspace, goal)
            if policy is None or len(policy) == 0:
                return (*absent, 0)
            reached, length = self._run(policy, subspace, index), len(policy)
        if reached is None:
            return (*absent, length)
        return float(space.distance(goal, reached)), float(np.linalg.norm(goal - reached)), length

    def _attempt(self, learner, subspace: str, goal: np.ndarray, index: int) -> tuple[np.ndarray | None, int]:
        """Let the learner act on the freshly reset environment with feedback.

        ``learner.attempt(env, subspace, goal)`` runs primitives on ``env`` (observing it after
        each) and returns the outcomes of everything it ran since the episode began.

        Returns:
            The outcome reached in ``subspace`` (None if absent) and the primitives executed.
        """
        env = self.env
        counted = _CountingEnvironment(env)
        try:
            env.reset(seed=self.seed + index)
            env.begin_episode()
            outcomes = learner.attempt(counted, subspace, goal) or {}
        except Exception:  # the attempt failed: the goal counts as not reached
            return None, counted.executed
        return self._reached(outcomes, subspace), counted.executed

    def _run(self, policy: np.ndarray, subspace: str, index: int) -> np.ndarray | None:
        """The outcome ``policy`` reaches in ``subspace`` from the reset of test goal ``index``
        (reused when the environment is deterministic and the policy is the last one run there)."""
        if not self._reuse:
            return self._run_now(policy, subspace, index)
        key = policy.tobytes()
        last = self._last_runs.get(index)
        bounds = outcome_bounds(self.env)
        if last is not None and last[0] == key:
            if bounds is not None:
                bounds.clipped += last[2]
            return last[1]
        clipped = bounds.clipped if bounds is not None else 0
        reached = self._run_now(policy, subspace, index)
        clipped = (bounds.clipped if bounds is not None else 0) - clipped
        self._last_runs[index] = (key, reached, clipped)
        return reached

    def _run_now(self, policy: np.ndarray, subspace: str, index: int) -> np.ndarray | None:
        env = self.env
        outcomes: dict = {}
        try:
            env.reset(seed=self.seed + index)
            env.begin_episode()
            for primitive in policy:
                outcomes = env.execute(primitive)
        except Exception:
            return None
        return self._reached(outcomes, subspace)

    def _reached(self, outcomes: dict, subspace: str) -> np.ndarray | None:
        """The valid outcome reached in ``subspace`` (see :func:`checked_outcome`), else None."""
        reached = outcomes.get(subspace) if isinstance(outcomes, dict) else None
        if reached is None:
            return None
        try:
            return checked_outcome(self.env, subspace, reached)
        except EnvironmentFailure:  # NaN, wrong shape, outside the box...: not reached
            return None


class _CountingEnvironment:
    """The evaluation environment as a closed-loop learner sees it, counting ``execute`` calls."""

    def __init__(self, env: Environment) -> None:
        self._env = env
        self.executed = 0

    def execute(self, primitive: np.ndarray):
        self.executed += 1
        return self._env.execute(primitive)

    def __getattr__(self, name: str):
        return getattr(self._env, name)


def save_test_goals(path, test_goals: dict[str, np.ndarray]) -> None:
    """Save the test sets with the run (``.npz``, one array per test set)."""
    np.savez(path, **test_goals)


def load_test_goals(path) -> dict[str, np.ndarray]:
    """Load test sets saved by :func:`save_test_goals`."""
    try:
        with np.load(path) as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError) as err:
        raise EnvironmentFailure(f"cannot read test goals from {path}: {err}") from err
