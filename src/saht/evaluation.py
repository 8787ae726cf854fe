"""Evaluation protocol of SPEC §8: fixed test sets, best policy without noise, normalised error."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from saht.envs.base import Environment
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

    Args:
        env: an environment instance used only for evaluation.
        test_goals: test-set name → ``(n, dim)`` goals.
        seed: base seed of the evaluation resets.
    """

    def __init__(self, env: Environment, test_goals: dict[str, np.ndarray], seed: int = 0) -> None:
        self.env = env
        self.test_goals = {k: np.asarray(v, dtype=float) for k, v in test_goals.items()}
        self.seed = int(seed)

    def evaluate(self, learner, episode: int | None = None) -> list[EvaluationResult]:
        """Mean error per test set for ``learner`` now."""
        episode = learner.episode if episode is None else episode
        results = []
        offset = 0
        for name, goals in self.test_goals.items():
            subspace = self.env.test_set_subspace(name)
            errors = np.array([self._error(learner, subspace, g, offset + i) for i, g in enumerate(goals)])
            offset += len(goals)
            results.append(
                EvaluationResult(episode, name, float(errors[:, 0].mean()), float(errors[:, 1].mean()))
            )
        return results

    def _error(self, learner, subspace: str, goal: np.ndarray, index: int) -> tuple[float, float]:
        space = self.env.outcome_spaces[subspace]
        absent = (1.0, float(np.linalg.norm(space.range)))
        if hasattr(learner, "attempt"):  # closed-loop learners (CHIME): act with feedback
            reached = self._attempt(learner, subspace, goal, index)
        else:
            policy = learner.best_policy(subspace, goal)
            if policy is None or len(policy) == 0:
                return absent
            reached = self._run(policy, subspace, index)
        if reached is None:
            return absent
        return float(space.distance(goal, reached)), float(np.linalg.norm(goal - reached))

    def _attempt(self, learner, subspace: str, goal: np.ndarray, index: int) -> np.ndarray | None:
        """Let the learner act on the freshly reset environment with feedback.

        ``learner.attempt(env, subspace, goal)`` runs primitives on ``env`` (observing it after
        each) and returns the outcomes of everything it ran since the episode began.
        """
        env = self.env
        env.reset(seed=self.seed + index)
        env.begin_episode()
        try:
            outcomes = learner.attempt(env, subspace, goal) or {}
        except Exception:
            return None
        return self._reached(outcomes, subspace)

    def _run(self, policy: np.ndarray, subspace: str, index: int) -> np.ndarray | None:
        env = self.env
        env.reset(seed=self.seed + index)
        env.begin_episode()
        outcomes: dict = {}
        try:
            for primitive in policy:
                outcomes = env.execute(primitive)
        except Exception:
            return None
        return self._reached(outcomes, subspace)

    def _reached(self, outcomes: dict, subspace: str) -> np.ndarray | None:
        env = self.env
        reached = outcomes.get(subspace)
        if reached is None:
            return None
        reached = np.asarray(reached, dtype=float)
        if reached.shape != (env.outcome_spaces[subspace].dim,) or not np.isfinite(reached).all():
            return None
        return reached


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
