"""Random and autonomous exploration of the policy space Π^N (docs/algorithms.md §4)."""

from __future__ import annotations

import math

import numpy as np

from saht.learners.strategies.base import FeatureSequence, Strategy

__all__ = ["RandomPolicyExploration", "AutonomousPolicyExploration", "random_probability"]


def random_policy(learner, max_length: int) -> np.ndarray:
    """A random complex policy of uniformly random length 1..max_length."""
    length = 1 if max_length == 1 else int(learner.rng.integers(1, max_length + 1))
    return learner.env.policy_space.sample(learner.rng, length)


def random_probability(mean_distance: float, error: float, scale: float) -> float:
    """p_random = 0.8·(sigmoid(x) − 0.5) + 0.5 with x = (d̄ − error) / scale (SGIM's rule).

    d̄ is the normalised mean distance from the goal to its nearest reached outcomes: far from
    anything known, the learner explores randomly (p → 0.9); close, it refines (p → 0.1).
    """
    x = (mean_distance - error) / scale
    sigmoid = 1.0 / (1.0 + math.exp(-x)) if x > -700 else 0.0
    return 0.8 * (sigmoid - 0.5) + 0.5


class RandomPolicyExploration(Strategy):
    """Random policy exploration (motor babbling): a random policy of random length 1..n_max."""

    name = "random"
    needs_goal = False

    def build(self, subspace: str | None, goal: np.ndarray | None) -> FeatureSequence:
        """Draw a random complex policy, ignoring any goal."""
        learner = self.learner
        return FeatureSequence(random_policy(learner, learner.params.max_policy_length))


class AutonomousPolicyExploration(Strategy):
    """Autonomous (goal-directed) policy space exploration of SAGG-RIAC / SGIM-ACTS.

    Takes the known policy whose outcome best reaches the goal under the cost-weighted distance
    ‖ω − ω_g‖·γ^n and perturbs every primitive with Gaussian noise (``exploration_noise`` of each
    dimension's range); with probability :func:`random_probability` of the mean distance to the
    ``random_neighbours`` nearest reached outcomes, it explores randomly instead. With the
    learner's ``context`` on, "nearest" is in the joint (outcome, start context) space from the
    context the episode starts from (:mod:`saht.core.memory`).
    """

    name = "autonomous"

    def build(self, subspace: str | None, goal: np.ndarray | None) -> FeatureSequence:
        """Perturb the best known policy for ``goal``, or explore randomly when far from known."""
        learner = self.learner
        params = learner.params
        memory = learner.memory
        weighted = params.gamma != 1.0
        n_random = params.random_neighbours
        n = params.candidates if weighted else 1
        k = n_random if n_random > n else n
        if not memory.contextual and getattr(learner, "fast", False):  # the same numbers, one call
            dist, idx, mean_distance = memory.nearest_with_mean(subspace, goal, k, n_random)
            if len(dist) == 0:
                return self._random()
        else:
            dist, idx = memory.nearest(subspace, goal, k, learner.start_context)
            if len(dist) == 0:
                return self._random()
            near = dist[:n_random]
            mean_distance = float(np.add.reduce(near)) / len(near)  # ndarray.mean(), fewer calls
        if learner.rng.random() < random_probability(mean_distance, params.random_error, params.random_scale):
            return self._random()
        if weighted:
            point, _ = memory.choose_point(subspace, dist[:n], idx[:n], params.gamma)
        else:
            point = memory.nearest_point(subspace, int(idx[0]))
        return FeatureSequence(learner.perturb(memory.point_policy(point)), info={"random": False})

    def _random(self) -> FeatureSequence:
        policy = random_policy(self.learner, self.learner.params.max_policy_length)
        return FeatureSequence(policy, info={"random": True})
