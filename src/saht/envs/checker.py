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
    goals = _call(env, "test_goals()", env.test_goals)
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
        _check_in_box(space, arr, f"test goals of {name!r}")
    if not _same_goals(goals, _call(env, "test_goals()", env.test_goals)):
        raise EnvironmentFailure("test_goals() must return the same goals every time it is called")


def _same_goals(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def _call(env: Environment, what: str, function, *args):
    """Call one of the environment's methods; its own exceptions become EnvironmentFailure."""
    try:
        return function(*args)
    except EnvironmentFailure:
        raise
    except Exception as err:
        detail = str(err).splitlines()[0] if str(err) else ""
        raise EnvironmentFailure(
            f"{type(env).__name__}.{what} raised {type(err).__name__}: {detail}"
        ) from err


def _check_in_box(space: Box, points: np.ndarray, what: str, slack: float = 1e-9) -> None:
    points = np.atleast_2d(points)
    margin = slack * space.range
    outside = np.any((points < space.low - margin) | (points > space.high + margin), axis=1)
    if outside.any():
        first = points[int(outside.argmax())].tolist()
        raise EnvironmentFailure(
            f"{what} lie outside the box of {space.name!r} ({space.low.tolist()} to {space.high.tolist()}), "
            f"e.g. {first}"
        )


def _rollout(env: Environment, seed: int, primitives: np.ndarray) -> list[Outcomes]:
    _call(env, f"reset(seed={seed})", env.reset, seed)
    _call(env, "begin_episode()", env.begin_episode)
    prefixes = []
    for primitive in primitives:
        outcomes = validate_outcomes(env, _call(env, "execute()", env.execute, primitive))
        for name, value in outcomes.items():
            _check_in_box(env.outcome_spaces[name], np.asarray(value, dtype=float), "outcomes of execute()")
        prefixes.append(outcomes)
    return prefixes


def _check_observe(env: Environment) -> None:
    """``observe()`` (CHIME's observables), if the environment has it, covers every outcome subspace."""
    if type(env).observe is Environment.observe:
        return
    _call(env, "reset(seed=0)", env.reset, 0)
    _call(env, "begin_episode()", env.begin_episode)
    observed = _call(env, "observe()", env.observe)
    if not isinstance(observed, dict):
        raise EnvironmentFailure(
            f"observe() must return a dict of observables, got {type(observed).__name__}"
        )
    missing = [name for name in env.outcome_spaces if name not in observed]
    if missing:
        raise EnvironmentFailure(f"observe() must give every outcome subspace; it lacks {', '.join(missing)}")
    validate_outcomes(env, {name: observed[name] for name in env.outcome_spaces})


def _check_teachers(env: Environment, n: int, seed: int, tolerance: float) -> None:
    """Each teacher's demonstrations, if any, reach what they claim (policies, replayed from the
    reset state) or name known subspaces (procedures); claimed outcomes lie in their box."""
    subspaces = getattr(env, "teacher_subspaces", None)
    if subspaces is None:
        return
    if not isinstance(subspaces, dict) or not set(subspaces) <= {"policy", "procedure"}:
        raise EnvironmentFailure('teacher_subspaces must be a dict with keys "policy" and/or "procedure"')
    for kind, names in subspaces.items():
        method = f"{kind}_demonstrations"
        if names and not callable(getattr(env, method, None)):
            raise EnvironmentFailure(f"teacher_subspaces names {kind} teachers but {method}() is missing")
        for name in names:
            if name not in env.outcome_spaces:
                raise EnvironmentFailure(f"teacher_subspaces[{kind!r}] names unknown subspace {name!r}")
            demos = _call(env, f"{method}({name!r}, {n}, {seed})", getattr(env, method), name, n, seed)
            for demo, claimed in demos:
                space = env.outcome_spaces[name]
                claimed = space.check(claimed, f"the outcome a {kind} teacher claims for {name!r}")
                _check_in_box(space, claimed, f"outcomes claimed by the {kind} teacher of {name!r}")
                if kind == "policy":
                    _check_policy_demonstration(env, name, np.atleast_2d(demo), claimed, seed, tolerance)
                else:
                    _check_procedure(env, name, demo)


def _check_policy_demonstration(
    env, name: str, policy: np.ndarray, claimed: np.ndarray, seed: int, tolerance: float
) -> None:
    if policy.ndim != 2 or policy.shape[1] != env.policy_space.dim:
        raise EnvironmentFailure(
            f"a policy demonstration for {name!r} has shape {policy.shape}, want (n, {env.policy_space.dim})"
        )
    reached = _rollout(env, seed, policy)[-1].get(name)
    space = env.outcome_spaces[name]
    if reached is None or space.distance(claimed, np.asarray(reached, dtype=float)) > tolerance:
        raise EnvironmentFailure(
            f"a policy demonstration for {name!r} claims {np.round(claimed, 4).tolist()} but, replayed "
            f"from reset, reaches {None if reached is None else np.round(reached, 4).tolist()}"
        )


def _check_procedure(env, name: str, procedure) -> None:
    try:
        parts = [(str(sub), np.asarray(goal, dtype=float)) for sub, goal in procedure]
    except (TypeError, ValueError):
        raise EnvironmentFailure(f"a procedure for {name!r} must be pairs (subspace, outcome)") from None
    for sub, goal in parts:
        space = env.outcome_spaces.get(sub)
        if space is None or goal.shape != (space.dim,):
            raise EnvironmentFailure(
                f"a procedure for {name!r} has a part {sub!r} that is not an outcome of a known subspace"
            )


def check_environment(
    env: Environment,
    n_primitives: int = 20,
    seed: int = 0,
    n_demonstrations: int = 5,
    demonstration_tolerance: float = 0.05,
) -> None:
    """Check that ``env`` follows saht's environment contract; raise EnvironmentFailure if not.

    Checks the spaces, the test set (shapes, finiteness, stability, inside their boxes), that
    ``execute`` returns valid outcomes inside their boxes for random primitives run in sequence,
    that the same seed gives the same outcomes, and the optional parts when present: that
    ``observe()`` covers every outcome subspace, and that ``n_demonstrations`` of each teacher's
    demonstrations are well formed and, for policy teachers, reach (within
    ``demonstration_tolerance``, normalised) what they claim. Every exception the environment
    raises becomes an EnvironmentFailure naming the call. The contract is described in
    ``docs/environments/your-own.md``.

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
    _check_observe(env)
    _check_teachers(env, n_demonstrations, seed, demonstration_tolerance)
