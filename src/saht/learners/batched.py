"""A world's batched execution of a whole complex policy, as the episode loop uses it.

A world may offer ``policy_executor()`` (the simple arm does): a callable that runs the n
primitives of a policy in one call, with the outcomes n ``execute`` calls would observe. The loop
(:meth:`saht.learners.base.Learner.execute`) then makes one call per episode instead of n, and
checks the outcomes as one by one (:func:`saht.envs.checker.validate_outcomes`) only when one
is not plainly inside its box, so the errors and the clipping stay the same.
"""

from __future__ import annotations

import numpy as np

from saht.envs.base import Environment, Outcomes
from saht.envs.checker import OUTCOME_TOLERANCE, outcome_bounds, validate_outcomes

__all__ = ["execute_batched", "policy_executor"]


def policy_executor(env: Environment) -> tuple | None:
    """(executor, subspace, its box) of a world that runs a whole complex policy in one call
    and has one outcome subspace (the simple arm's ``policy_executor``), or None."""
    make = getattr(env, "policy_executor", None)
    executor = make() if callable(make) else None
    if executor is None or len(env.outcome_spaces) != 1:
        return None
    ((name, space),) = env.outcome_spaces.items()
    return executor, name, space


def execute_batched(env: Environment, batched: tuple, policy: np.ndarray) -> list[Outcomes]:
    """The outcomes of every prefix of ``policy`` from one call of the world's executor
    (``batched``: :func:`policy_executor`'s answer): the same outcomes as primitive after
    primitive, validated one by one when one is not plainly inside its box (then the same
    errors, or the same clipping)."""
    executor, name, space = batched
    bounds = outcome_bounds(env)
    if bounds is not None and bounds.mode == "clip":
        low, high = space.low, space.high
    else:
        low, high = space.padded_bounds(OUTCOME_TOLERANCE)
    if type(policy) is not np.ndarray or policy.dtype != np.float64 or not policy.flags.c_contiguous:
        policy = np.ascontiguousarray(policy, dtype=float)
    hands, inside = executor(policy, low, high)
    outcomes = [{name: hand} for hand in hands]
    if inside:
        return outcomes
    return [validate_outcomes(env, outcome) for outcome in outcomes]
