"""``check_environment``: the checker users run on their own environments."""

from __future__ import annotations

from typing import Any

import numpy as np

from saht.envs.base import Environment, Outcomes
from saht.core.errors import EnvironmentFailure
from saht.core.spaces import Box

__all__ = [
    "ATTEMPTS",
    "OUTCOME_TOLERANCE",
    "OutcomeBounds",
    "bound_outcomes",
    "outcome_bounds",
    "call_environment",
    "check_environment",
    "checked_outcome",
    "validate_outcomes",
]


#: How far (a fraction of each dimension's range) an outcome may lie outside its box before it is
#: a failure: sensor noise at the edge of a box is not (the simple arm's noisy hand reaches 2 %).
OUTCOME_TOLERANCE = 0.1


class OutcomeBounds:
    """What :func:`validate_outcomes` does with an outcome outside its subspace's box.

    ``"fail"`` (the default): an outcome more than :data:`OUTCOME_TOLERANCE` of the box's range
    outside it is an :class:`EnvironmentFailure`, so the episode is recorded as failed;
    ``"clip"``: any outcome outside the box is moved onto it and counted in :attr:`clipped`. Attach
    one to an environment with :func:`bound_outcomes` (``saht run --outside-box clip``).
    """

    MODES = ("fail", "clip")

    def __init__(self, mode: str = "fail") -> None:
        if mode not in self.MODES:
            raise ValueError(f"outside_box must be one of {', '.join(self.MODES)}, got {mode!r}")
        self.mode = mode
        self.clipped = 0


def bound_outcomes(env: Environment, mode: str) -> OutcomeBounds:
    """Attach a new :class:`OutcomeBounds` of ``mode`` to ``env`` and return it.

    Raises:
        EnvironmentFailure: ``mode`` is ``"clip"`` and the environment accepts no attribute.
    """
    bounds = OutcomeBounds(mode)
    try:
        env._saht_outcome_bounds = bounds
    except (AttributeError, TypeError):
        if mode != "fail":
            raise EnvironmentFailure(
                f"{type(env).__name__} cannot clip outcomes: it accepts no attribute"
            ) from None
    return bounds


def outcome_bounds(env: Environment) -> OutcomeBounds | None:
    """The :class:`OutcomeBounds` attached to ``env`` by :func:`bound_outcomes`, if any."""
    return getattr(env, "_saht_outcome_bounds", None)


def checked_outcome(env: Environment, name: str, value: object, check_box: bool = True) -> np.ndarray:
    """One outcome of ``execute`` as a float point of its subspace: known subspace, real numbers,
    the right shape, finite and (with ``check_box``) inside the box (up to
    :data:`OUTCOME_TOLERANCE`), or clipped onto it when the environment's :class:`OutcomeBounds`
    say so.

    Raises:
        EnvironmentFailure: naming the subspace and what is wrong with the outcome.
    """
    space = env.outcome_spaces.get(name)
    if _plainly_inside(env, space, value, check_box):
        return value  # what the checks below return for it, without their cost
    if space is None:
        known = ", ".join(env.outcome_spaces)
        raise EnvironmentFailure(f"execute() returned unknown outcome subspace {name!r}; known: {known}")
    try:
        raw = np.asarray(value)
        if raw.dtype.kind not in "biuf":
            raise TypeError(raw.dtype)
        arr = np.asarray(raw, dtype=float)
    except (TypeError, ValueError):
        raise EnvironmentFailure(f"outcome {name!r} is not real-valued: {value!r:.80}") from None
    if arr.shape != (space.dim,):
        raise EnvironmentFailure(f"outcome {name!r} has shape {arr.shape}, expected ({space.dim},)")
    if not np.isfinite(arr).all():
        raise EnvironmentFailure(f"outcome {name!r} contains NaN or infinity: {arr.tolist()}")
    bounds = outcome_bounds(env) if check_box else None
    clip = bounds is not None and bounds.mode == "clip"
    if check_box and not clip and _outside(space, arr, OUTCOME_TOLERANCE).any():
        raise EnvironmentFailure(
            f"outcome {name!r} {np.round(arr, 6).tolist()} lies outside its box "
            f"({space.low.tolist()} to {space.high.tolist()})"
        )
    if clip and _outside(space, arr).any():
        bounds.clipped += 1
        arr = np.clip(arr, space.low, space.high)
    return arr


def _plainly_inside(env: Environment, space: Box | None, value: object, check_box: bool) -> bool:
    """Whether ``value`` is a float64 point of ``space`` inside its box up to
    :data:`OUTCOME_TOLERANCE` with nothing to clip: the common case, decided with two
    comparisons (False for NaN and infinities, which fail them)."""
    if not check_box or space is None or type(value) is not np.ndarray or value.dtype != np.float64:
        return False
    if value.shape != (space.dim,):
        return False
    bounds = outcome_bounds(env)
    if bounds is not None and bounds.mode == "clip":
        return False
    low, high = space.padded_bounds(OUTCOME_TOLERANCE)
    # in Python floats: for a few numbers numpy's comparisons and .all() cost several times more
    return all(lo <= x <= hi for x, lo, hi in zip(value.tolist(), low.tolist(), high.tolist(), strict=True))


def validate_outcomes(env: Environment, outcomes: object, check_box: bool = True) -> Outcomes:
    """Check one ``execute`` result: a dict of known subspaces to finite real points of the right
    shape inside their boxes (see :func:`checked_outcome`).

    Returns:
        ``outcomes`` itself, or a copy with the clipped points when some were clipped.

    Raises:
        EnvironmentFailure: naming the subspace and what is wrong with it.
    """
    if not isinstance(outcomes, dict):
        raise EnvironmentFailure(f"execute() must return a dict of outcomes, got {type(outcomes).__name__}")
    bounds = outcome_bounds(env)
    clipped = bounds.clipped if bounds is not None else 0
    result = outcomes
    for name, value in outcomes.items():
        arr = checked_outcome(env, name, value, check_box)
        if bounds is not None and bounds.clipped != clipped:
            result = dict(outcomes) if result is outcomes else result
            result[name], clipped = arr, bounds.clipped
    return result


def _check_spaces(env: Environment) -> None:
    if not isinstance(getattr(env, "policy_space", None), Box):
        raise EnvironmentFailure("env.policy_space must be a saht.core.spaces.Box")
    spaces = getattr(env, "outcome_spaces", None)
    if not isinstance(spaces, dict) or not spaces:
        raise EnvironmentFailure("env.outcome_spaces must be a non-empty dict name -> Box")
    for name, space in spaces.items():
        if not isinstance(space, Box) or space.name != name:
            raise EnvironmentFailure(f"outcome space {name!r} must be a Box named {name!r}")
    if not isinstance(env.reset_every, int) or env.reset_every < 1:
        raise EnvironmentFailure("env.reset_every must be an integer >= 1")


def _check_declared(env: Environment) -> None:
    """What the environment declares besides its spaces: ``max_policy_length`` (an integer
    ≥ 1), ``deterministic`` (True or False), ``robot_heading`` (CHIME's context, a finite
    number, when present) and ``dependencies`` (the true graph, when declared): checked before
    the first episode, not found wrong when the run writes ``hierarchy.csv``."""
    length = env.max_policy_length
    if isinstance(length, bool) or not isinstance(length, (int, np.integer)) or length < 1:
        raise EnvironmentFailure(f"env.max_policy_length must be an integer >= 1, got {length!r}")
    if not isinstance(env.deterministic, (bool, np.bool_)):
        raise EnvironmentFailure(f"env.deterministic must be True or False, got {env.deterministic!r}")
    if hasattr(env, "robot_heading"):
        heading = env.robot_heading
        if (
            isinstance(heading, bool)
            or not isinstance(heading, (int, float, np.number))
            or not np.isfinite(heading)
        ):
            raise EnvironmentFailure(
                f"env.robot_heading (CHIME's heading context) must be a finite number, got {heading!r}"
            )
    if env.dependencies is not None:
        _check_dependencies(env, env.dependencies)


def _check_dependencies(env: Environment, dependencies: object) -> None:
    """``dependencies``: outcome subspace → the other outcome subspaces or the policy space it
    directly depends on (``docs/environments/your-own.md``)."""
    outcomes, policy = list(env.outcome_spaces), env.policy_space.name
    if not isinstance(dependencies, dict):
        raise EnvironmentFailure(
            f"env.dependencies must be a dict outcome subspace -> spaces, got {type(dependencies).__name__}"
        )
    for outcome, needs in dependencies.items():
        if outcome not in outcomes:
            raise EnvironmentFailure(
                f"env.dependencies: {outcome!r} is not an outcome subspace ({', '.join(outcomes)})"
            )
        if isinstance(needs, str) or not isinstance(needs, (list, tuple)):
            raise EnvironmentFailure(
                f"env.dependencies[{outcome!r}] must be a list of space names, got {needs!r}"
            )
        for feature in needs:
            if feature == outcome or (feature not in outcomes and feature != policy):
                raise EnvironmentFailure(
                    f"env.dependencies[{outcome!r}]: {feature!r} is not another outcome subspace "
                    f"({', '.join(o for o in outcomes if o != outcome)}) or the policy space {policy!r}"
                )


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


def call_environment(env: Environment, what: str, function, *args):
    """Call one of the environment's methods; its own exceptions (``SystemExit`` and
    ``KeyboardInterrupt`` aside) become one-line EnvironmentFailure naming the class and call."""
    try:
        return function(*args)
    except EnvironmentFailure:
        raise
    except Exception as err:
        detail = str(err).splitlines()[0] if str(err) else ""
        raise EnvironmentFailure(
            f"{type(env).__name__}.{what} raised {type(err).__name__}: {detail}"
        ) from err


_call = call_environment


def _outside(space: Box, points: np.ndarray, slack: float = 1e-9) -> np.ndarray:
    """Per point (row), whether it lies outside the box by more than ``slack`` of its range."""
    points = np.atleast_2d(points)
    margin = slack * space.range
    return np.any((points < space.low - margin) | (points > space.high + margin), axis=1)


def _check_in_box(space: Box, points: np.ndarray, what: str, slack: float = 1e-9) -> None:
    points = np.atleast_2d(points)
    outside = _outside(space, points, slack)
    if outside.any():
        first = points[int(outside.argmax())].tolist()
        raise EnvironmentFailure(
            f"{what} lie outside the box of {space.name!r} ({space.low.tolist()} to {space.high.tolist()}), "
            f"e.g. {first}"
        )


#: Seeds a check tries before it refuses an environment whose first call after reset raises.
ATTEMPTS = 3


def _rollout(
    env: Environment, seed: int, primitives: np.ndarray
) -> tuple[list[Outcomes], EnvironmentFailure | None]:
    """Reset with ``seed`` and run the primitives; return the outcomes of every prefix, and the
    failure of the call that raised, if one did (the rollout stops there). An invalid outcome is
    refused at once (the contract), a call that raises only now and then is not (such episodes
    fail during learning, counted)."""
    prefixes: list[Outcomes] = []
    try:
        _call(env, f"reset(seed={seed})", env.reset, seed)
        _call(env, "begin_episode()", env.begin_episode)
        clip = getattr(outcome_bounds(env), "mode", "fail") == "clip"
        for primitive in primitives:
            raw = _call(env, "execute()", env.execute, primitive)
            outcomes = validate_outcomes(env, raw, check_box=False)
            for name, value in outcomes.items() if not clip else ():
                space, point = env.outcome_spaces[name], np.asarray(value, dtype=float)
                _check_in_box(space, point, "outcomes of execute()", OUTCOME_TOLERANCE)
            prefixes.append(outcomes)
    except EnvironmentFailure as failure:
        if failure.__cause__ is None:  # an invalid outcome, not an exception of the environment
            raise
        return prefixes, failure
    return prefixes, None


def _check_rollouts(env: Environment, seed: int, primitives: np.ndarray) -> None:
    """Random primitives run in sequence give valid outcomes, the same twice from the same seed.

    A rollout whose first call raises is tried again from the next seed, up to :data:`ATTEMPTS`
    seeds, so that an environment failing on a few calls is accepted whatever the seeds (its
    failures are counted during learning) and one whose calls always raise is refused."""
    failure = None
    for attempt in range(ATTEMPTS):
        first, failure = _rollout(env, seed + attempt, primitives)
        if first:
            second, _ = _rollout(env, seed + attempt, primitives)
            _compare(first, second, seed + attempt)
            return
    raise failure


def _compare(first: list[Outcomes], second: list[Outcomes], seed: int) -> None:
    for k, (a, b) in enumerate(zip(first, second, strict=False)):  # a call may have raised
        if a.keys() != b.keys() or not all(np.array_equal(a[n], b[n]) for n in a):
            raise EnvironmentFailure(
                f"reset(seed={seed}) then the same primitives gave different outcomes at step {k}: "
                "the environment is not deterministic given its seed"
            )


def _plain_config(env: Environment) -> dict[str, Any]:
    """``env.get_config()`` with tuples and numpy values as the lists and numbers that
    ``config.json`` records of them (other values, e.g. an outcome function, as they are)."""
    config = _call(env, "get_config()", env.get_config)
    if not isinstance(config, dict):
        raise EnvironmentFailure(
            f"get_config() must return a dict of parameters, got {type(config).__name__}"
        )
    return _plain(config)


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {key: _plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    if isinstance(value, (np.ndarray, np.generic)):
        return _plain(value.tolist())
    return value


def _check_config_round_trip(env: Environment, seed: int, primitives: np.ndarray) -> None:
    """``type(env)(**env.get_config())`` is the same world: it has the same configuration and,
    after the same reset, gives the same outcomes for the same primitives (every copy saht
    builds of a world, CHIME's replay copy and ``saht render``'s, is built so)."""
    config = _plain_config(env)
    try:
        copy = type(env)(**config)
    except Exception as err:
        detail = str(err).splitlines()[0] if str(err) else ""
        raise EnvironmentFailure(
            f"{type(env).__name__}(**get_config()) raised {type(err).__name__}: {detail}"
        ) from err
    bound_outcomes(copy, getattr(outcome_bounds(env), "mode", "fail"))
    again = _plain_config(copy)
    for name in sorted(set(config) | set(again)):
        if config.get(name) != again.get(name):
            raise EnvironmentFailure(
                f"parameter {name!r} does not survive get_config(): {type(env).__name__}(**get_config()) "
                f"has {name}={again.get(name)!r}, the original {config.get(name)!r}"
            )
    if _same_outcomes(env, copy, seed, primitives):
        return
    raise EnvironmentFailure(
        f"{type(env).__name__}(**get_config()) gives other outcomes than the original after "
        f"reset(seed={seed}): get_config() lacks a parameter of the world "
        f"(it gives {', '.join(config) or 'none'})"
    )


def _same_outcomes(env: Environment, copy: Environment, seed: int, primitives: np.ndarray) -> bool:
    """Whether the original and its copy give the same outcomes, as far as both rollouts went
    (a call that raises only now and then stops a rollout; it is not a difference)."""
    first, _ = _rollout(env, seed, primitives)
    second, _ = _rollout(copy, seed, primitives)
    pairs = zip(first, second, strict=False)
    return all(a.keys() == b.keys() and all(np.array_equal(a[n], b[n]) for n in a) for a, b in pairs)


def _check_observe(env: Environment) -> None:
    """``observe()`` (CHIME's observables), if the environment has it, covers every outcome subspace."""
    if type(env).observe is Environment.observe:
        return
    for attempt in range(ATTEMPTS):  # a call that raises only now and then is not refused
        try:
            _call(env, f"reset(seed={attempt})", env.reset, attempt)
            _call(env, "begin_episode()", env.begin_episode)
            observed = _call(env, "observe()", env.observe)
            break
        except EnvironmentFailure:
            if attempt == ATTEMPTS - 1:
                raise
    if not isinstance(observed, dict):
        raise EnvironmentFailure(
            f"observe() must return a dict of observables, got {type(observed).__name__}"
        )
    missing = [name for name in env.outcome_spaces if name not in observed]
    if missing:
        raise EnvironmentFailure(f"observe() must give every outcome subspace; it lacks {', '.join(missing)}")
    validate_outcomes(env, {name: observed[name] for name in env.outcome_spaces}, check_box=False)


def _check_context(env: Environment, primitives: np.ndarray) -> None:
    """The context, if declared: a Box, and ``context()`` a finite point of it after a reset and
    after each primitive, that reading does not change (two reads, the same point)."""
    space = getattr(env, "context_space", None)
    if space is None:  # not declared (a context() method alone declares nothing)
        return
    if not isinstance(space, Box) or type(env).context is Environment.context:
        raise EnvironmentFailure(
            "a context needs both context_space (a saht.core.spaces.Box) and a context() method"
        )
    _call(env, "reset(seed=0)", env.reset, 0)
    _call(env, "begin_episode()", env.begin_episode)
    for step in range(len(primitives) + 1):
        if step:
            _call(env, "execute()", env.execute, primitives[step - 1])
        first = np.asarray(_call(env, "context()", env.context), dtype=float)
        again = np.asarray(_call(env, "context()", env.context), dtype=float)
        if first.shape != (space.dim,) or not np.isfinite(first).all():
            raise EnvironmentFailure(
                f"context() must return {space.dim} finite numbers (context_space), got {first!r}"
            )
        if not np.array_equal(first, again):
            raise EnvironmentFailure("context() gave two points in a row: reading it must change nothing")
        _check_in_box(space, first[None, :], "context()", OUTCOME_TOLERANCE)


def _check_relative(env: Environment, primitives: np.ndarray) -> None:
    """Relative outcomes, if declared: a Box per known outcome subspace of its dimension, a
    context to be relative to, and ``relative_outcome`` giving finite points of that dimension,
    row by row the same as for a batch (it broadcasts and is a pure function)."""
    spaces = getattr(env, "relative_outcome_spaces", None)
    if spaces is None:
        return
    if (
        getattr(env, "context_space", None) is None
        or type(env).relative_outcome is Environment.relative_outcome
    ):
        raise EnvironmentFailure(
            "relative outcomes need relative_outcome_spaces, a relative_outcome() method and a context"
        )
    if not isinstance(spaces, dict):
        raise EnvironmentFailure("relative_outcome_spaces must be a dict of subspace name -> Box")
    for name, box in spaces.items():
        space = env.outcome_spaces.get(name)
        if space is None or not isinstance(box, Box) or box.dim != space.dim:
            raise EnvironmentFailure(
                f"relative_outcome_spaces[{name!r}] must be a Box of a known outcome subspace's dimension"
            )
    _call(env, "reset(seed=0)", env.reset, 0)
    _call(env, "begin_episode()", env.begin_episode)
    start = np.asarray(_call(env, "context()", env.context), dtype=float)
    for name, box in spaces.items():
        outcomes = env.outcome_spaces[name].sample(np.random.default_rng(0), 3)
        batch = np.asarray(_call(env, "relative_outcome()", env.relative_outcome, name, outcomes, start))
        rows = [
            np.asarray(_call(env, "relative_outcome()", env.relative_outcome, name, o, start))
            for o in outcomes
        ]
        if batch.shape != outcomes.shape or not np.isfinite(batch).all():
            raise EnvironmentFailure(
                f"relative_outcome({name!r}, ...) must return {box.dim} finite numbers per outcome, "
                f"got {batch!r}"
            )
        if not all(np.array_equal(row, b) for row, b in zip(rows, batch, strict=True)):
            raise EnvironmentFailure(
                f"relative_outcome({name!r}, ...) gave another value for a row of a batch: it must broadcast"
            )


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
            failures = []
            for demo, claimed in demos:
                space = env.outcome_spaces[name]
                claimed = space.check(claimed, f"the outcome a {kind} teacher claims for {name!r}")
                if getattr(outcome_bounds(env), "mode", "fail") == "fail":
                    what = f"outcomes claimed by the {kind} teacher of {name!r}"
                    _check_in_box(space, claimed, what, OUTCOME_TOLERANCE)
                if kind == "policy":
                    policy = np.atleast_2d(demo)
                    failures += _check_policy_demonstration(env, name, policy, claimed, seed, tolerance)
                else:
                    _check_procedure(env, name, demo)
            if failures and len(failures) == len(demos):  # every replay raised
                raise failures[-1]


def _check_policy_demonstration(
    env, name: str, policy: np.ndarray, claimed: np.ndarray, seed: int, tolerance: float
) -> list[EnvironmentFailure]:
    """Replay one demonstration; return the failure of a call that raised during it ([] if none)."""
    if policy.ndim != 2 or policy.shape[1] != env.policy_space.dim:
        raise EnvironmentFailure(
            f"a policy demonstration for {name!r} has shape {policy.shape}, want (n, {env.policy_space.dim})"
        )
    prefixes, failure = _rollout(env, seed, policy)
    if failure is not None:
        return [failure]
    if _declared_stochastic(env) or not getattr(env, "demonstrations_from_reset", True):
        return []  # under noise, or from another start than the reset's, a replay lands elsewhere
    reached = prefixes[-1].get(name)
    space = env.outcome_spaces[name]
    if reached is None or space.distance(claimed, np.asarray(reached, dtype=float)) > tolerance:
        raise EnvironmentFailure(
            f"a policy demonstration for {name!r} claims {np.round(claimed, 4).tolist()} but, replayed "
            f"from reset, reaches {None if reached is None else np.round(reached, 4).tolist()}"
        )
    return []


def _declared_stochastic(env: Environment) -> bool:
    """Whether the environment itself says it is not deterministic (``deterministic = False`` set
    by its class or on the instance, e.g. a noisy configuration), rather than leaving the
    contract's default unchanged."""
    if env.deterministic:
        return False
    declared = [vars(cls) for cls in type(env).__mro__ if cls is not Environment] + [vars(env)]
    return any("deterministic" in names for names in declared)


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

    Checks the spaces, what the environment declares (``max_policy_length``,
    ``deterministic``, ``robot_heading``, ``dependencies``), the test set (shapes, finiteness,
    stability, inside their boxes), that
    ``execute`` returns valid outcomes inside their boxes for random primitives run in sequence,
    that the same seed gives the same outcomes, that the configuration round-trips
    (``type(env)(**env.get_config())`` has the same configuration and gives the same outcomes for
    the same primitives after the same reset), and the optional parts when present: that
    ``observe()`` covers every outcome subspace, that a declared context (``context_space`` and
    ``context()``) gives a finite point of its box after a reset and after each primitive, that
    declared relative outcomes (``relative_outcome_spaces``, ``relative_outcome``) are finite and
    broadcast, and that
    ``n_demonstrations`` of each teacher's
    demonstrations are well formed and, for policy teachers, replay without error and reach (within
    ``demonstration_tolerance``, normalised) what they claim, unless the environment declares itself
    not deterministic (then a replay need not reach what the teacher saw). Every exception the
    environment raises becomes an EnvironmentFailure naming the call. An invalid outcome is refused
    at once; a call that raises only now and then is not (the rollout is tried again from another
    seed when its first call raised, up to :data:`ATTEMPTS` seeds, and a demonstration whose replay
    raised is skipped), so that whether such an environment is accepted does not depend on which
    calls the check happens to make: its failures are counted during learning. The contract is
    described in ``docs/environments/your-own.md``.

    Example:
        >>> import saht
        >>> check_environment(saht.make("simple-arm", "low_dimensional"))
    """
    if not isinstance(env, Environment):
        raise EnvironmentFailure("the environment must subclass saht.envs.Environment")
    try:
        _check_all(env, n_primitives, seed, n_demonstrations, demonstration_tolerance)
    except EnvironmentFailure:
        raise
    except Exception as err:  # e.g. a property of the environment that raises
        detail = str(err).splitlines()[0] if str(err) else ""
        raise EnvironmentFailure(f"{type(env).__name__} raised {type(err).__name__}: {detail}") from err


def _check_all(env: Environment, n_primitives: int, seed: int, n_demos: int, tolerance: float) -> None:
    _check_spaces(env)
    _check_declared(env)
    _check_test_goals(env)
    rng = np.random.default_rng(seed)
    primitives = env.policy_space.sample(rng, n_primitives)
    _check_rollouts(env, seed, primitives)
    _check_config_round_trip(env, seed, primitives)
    _check_observe(env)
    _check_context(env, primitives)
    _check_relative(env, primitives)
    _check_teachers(env, n_demos, seed, tolerance)
