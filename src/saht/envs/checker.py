"""``check_environment``: the checker users run on their own environments (STYLE 8)."""

from __future__ import annotations

import numpy as np

from saht.envs.base import Environment, Outcomes
from saht.errors import EnvironmentFailure
from saht.spaces import Box

__all__ = ["check_environment", "validate_outcomes"]


def validate_outcomes(env: Environment, outcomes: object) -> Outcomes:
    """Check one ``execute`` result: a dict of known subspaces to finite points of the right shape.

    Raises:
        EnvironmentFailure: naming the subspace and what is wrong with it.
    """
    if not isinstance(outcomes, dict):
        raise EnvironmentFailure(f"execute() must return a dict of outcomes, got {type(outcomes).__name__}")
    spaces = env.outcome_spaces
    for name, value in outcomes.items():
        space = spaces.get(name)
        if space is None:
            raise EnvironmentFailure(
                f"execute() returned unknown outcome subspace {name!r}; known: {', '.join(spaces)}"
            )
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise EnvironmentFailure(f"outcome {name!r} is not numeric: {value!r:.80}") from None
        if arr.shape != (space.dim,):
            raise EnvironmentFailure(f"outcome {name!r} has shape {arr.shape}, expected ({space.dim},)")
        if not np.isfinite(arr).all():
            raise EnvironmentFailure(f"outcome {name!r} contains NaN or infinity: {arr.tolist()}")
    return outcomes


def _check_spaces(env: Environment) -> None:
    if not isinstance(getattr(env, "policy_space", None), Box):
        raise EnvironmentFailure("env.policy_space must be a saht.spaces.Box")
    spaces = getattr(env, "outcome_spaces", None)
    if not isinstance(spaces, dict) or not spaces:
        raise EnvironmentFailure("env.outcome_spaces must be a non-empty dict name -> Box")
    for name, space in spaces.items():
        if not isinstance(space, Box) or space.name != name:
            raise EnvironmentFailure(f"outcome space {name!r} must be a Box named {name!r}")
    if not isinstance(env.reset_every, int) or env.reset_every < 1:
        raise EnvironmentFailure("env.reset_every must be an integer >= 1")


def _check_test_goals(env: Environment) -> None:
    goals = env.test_goals()
    if not isinstance(goals, dict) or not goals:
        raise EnvironmentFailure("test_goals() must return a non-empty dict name -> (n, dim) array")
    for name, points in goals.items():
        arr = np.asarray(points, dtype=float)
        space = env.outcome_spaces.get(env.test_set_subspace(name))
        if space is None:
            raise EnvironmentFailure(f"test set {name!r} names no known outcome subspace")
        if arr.ndim != 2 or arr.shape[1] != space.dim or arr.shape[0] == 0:
            raise EnvironmentFailure(f"test goals for {name!r} have shape {arr.shape}, want (n, {space.dim})")
        if not np.isfinite(arr).all():
            raise EnvironmentFailure(f"test goals for {name!r} contain NaN or infinity")
    if not _same_goals(goals, env.test_goals()):
        raise EnvironmentFailure("test_goals() must return the same goals every time it is called")


def _same_goals(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def _rollout(env: Environment, seed: int, primitives: np.ndarray) -> list[Outcomes]:
    env.reset(seed=seed)
    env.begin_episode()
    return [validate_outcomes(env, env.execute(p)) for p in primitives]


def check_environment(env: Environment, n_primitives: int = 20, seed: int = 0) -> None:
    """Check that ``env`` follows saht's environment contract; raise EnvironmentFailure if not.

    Checks the spaces, the test set (shapes, finiteness, stability), that ``execute`` returns valid
    outcomes for random primitives run in sequence, and that the same seed gives the same outcomes.

    Example:
        >>> import saht
        >>> check_environment(saht.make("simple-arm", "low_dimensional"))
    """
    if not isinstance(env, Environment):
        raise EnvironmentFailure("the environment must subclass saht.envs.Environment")
    _check_spaces(env)
    _check_test_goals(env)
    rng = np.random.default_rng(seed)
    primitives = env.policy_space.sample(rng, n_primitives)
    first = _rollout(env, seed, primitives)
    second = _rollout(env, seed, primitives)
    for k, (a, b) in enumerate(zip(first, second, strict=True)):
        if a.keys() != b.keys() or not all(np.array_equal(a[n], b[n]) for n in a):
            raise EnvironmentFailure(
                f"reset(seed={seed}) then the same primitives gave different outcomes at step {k}: "
                "the environment is not deterministic given its seed"
            )
