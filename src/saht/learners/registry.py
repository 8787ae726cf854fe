"""Registry of learners by name: ``make_learner("sagg-riac", env, seed=0)``."""

from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from saht.envs.base import CONTRACT_DOC, Environment, TeachingEnvironment, missing_members
from saht.envs.registry import BUILT_IN, claim_name
from saht.errors import ConfigError
from saht.learners.base import Learner, LearnerParams

__all__ = [
    "LearnerSpec",
    "register_learner",
    "make_learner",
    "learner_spec",
    "registered_learners",
    "resolve_params",
    "capability_problem",
]

PARAM_NAMES = tuple(f.name for f in dataclasses.fields(LearnerParams))


@dataclass(frozen=True)
class LearnerSpec:
    """A registered learner: how to build it, its default parameters and the ones it uses.

    Attributes:
        name: registered name, e.g. ``"sgim-pb"``.
        build: ``(env, params, seed) -> Learner``.
        description: one line for ``saht learners``.
        defaults: parameter values that differ from :class:`LearnerParams`' defaults.
        parameters: names of the parameters this learner uses (others are rejected).
        requires: environment capabilities needed (e.g. ``"teachers"``, ``"observe"``).
        origin: who registered it (see :attr:`saht.envs.registry.EnvSpec.origin`).
        replaced: the origin of the registration it replaced, or None.
    """

    name: str
    build: Callable[[Environment, LearnerParams, int], Learner]
    description: str
    defaults: dict[str, Any] = field(default_factory=dict)
    parameters: tuple[str, ...] = PARAM_NAMES
    requires: tuple[str, ...] = ()
    origin: str = BUILT_IN
    replaced: str | None = None


_LEARNERS: dict[str, LearnerSpec] = {}


def register_learner(spec: LearnerSpec, replace: bool = False) -> None:
    """Register a learner configuration under ``spec.name``.

    Args:
        replace: replace a learner of that name registered by saht or by another import
            (recorded in the run's ``config.json`` and shown in reports); without it such a name
            is refused.

    Raises:
        ConfigError: unknown default parameters, or ``spec.name`` is taken (built in or by
            another import) and ``replace`` is False.
    """
    unknown = set(spec.defaults) - set(PARAM_NAMES)
    if unknown:
        raise ConfigError(f"learner {spec.name!r}: unknown default parameters {sorted(unknown)}")
    origin, replaced = claim_name("learner", spec.name, _LEARNERS.get(spec.name), spec.build, replace)
    _LEARNERS[spec.name] = dataclasses.replace(spec, origin=origin, replaced=replaced)


def registered_learners() -> dict[str, LearnerSpec]:
    """All registered learners, by name."""
    return dict(_LEARNERS)


def learner_spec(name: str) -> LearnerSpec:
    """The spec of a registered learner, or a ConfigError listing valid names."""
    if not isinstance(name, str) or name not in _LEARNERS:
        hint = difflib.get_close_matches(str(name), list(_LEARNERS), n=1)
        extra = f" (did you mean {hint[0]!r}?)" if hint else ""
        raise ConfigError(f"unknown learner {name!r}{extra}; valid: {', '.join(sorted(_LEARNERS))}")
    return _LEARNERS[name]


def _coerce(key: str, value: Any, default: Any) -> Any:
    """Convert a user-given value to the type of the parameter's default, or raise ConfigError."""
    if default is None:  # optional integers such as max_policy_length
        default = 0
        if value is None:
            return None
    try:
        if isinstance(default, bool):
            if isinstance(value, str) and value.lower() in ("true", "false", "1", "0"):
                return value.lower() in ("true", "1")
            if isinstance(value, bool):
                return value
            raise TypeError
        if isinstance(default, int):
            if isinstance(value, bool) or (isinstance(value, float) and not value.is_integer()):
                raise TypeError
            return int(value)
        if isinstance(default, float):
            if isinstance(value, bool):
                raise TypeError
            return float(value)
        if isinstance(default, tuple):
            items = value.split(",") if isinstance(value, str) else list(value)
            if any(isinstance(v, bool) for v in items):
                raise TypeError
            return tuple(float(v) for v in items)
    except (TypeError, ValueError, AttributeError, OverflowError):
        raise ConfigError(
            f"learner parameter {key!r} must be of type {type(default).__name__}, got {value!r}"
        ) from None
    return value


def resolve_params(name: str, overrides: dict[str, Any] | None = None) -> LearnerParams:
    """The learner's parameters: LearnerParams defaults, then its own, then ``overrides``."""
    spec = learner_spec(name)
    base = LearnerParams()
    values = dict(spec.defaults)
    if not isinstance(overrides or {}, dict):
        raise ConfigError(f"learner parameters must be a mapping, got {overrides!r}")
    for key, value in (overrides or {}).items():
        if not isinstance(key, str) or key not in spec.parameters:
            raise ConfigError(
                f"unknown parameter {key!r} for learner {name!r}; valid: {', '.join(spec.parameters)}"
            )
        values[key] = _coerce(key, value, getattr(base, key))
    return LearnerParams(**values)


def make_learner(name: str, env: Environment, seed: int = 0, params: dict[str, Any] | None = None) -> Learner:
    """Build the registered learner ``name`` on ``env`` with the given seed and parameters.

    Raises:
        ConfigError: unknown learner or parameter, a bad value, or an environment lacking
            what the learner needs (e.g. teachers): one line naming the missing members.
    """
    spec = learner_spec(name)
    resolved = resolve_params(name, params)
    for capability in spec.requires:
        problem = capability_problem(env, capability)
        if problem is not None:
            raise ConfigError(f"learner {name!r} needs an environment with {capability}: {problem}")
    return spec.build(env, resolved, int(seed))


def capability_problem(env: Environment, capability: str) -> str | None:
    """Why ``env`` lacks ``capability`` (e.g. ``"teachers"``, ``"observe"``), in one line naming
    the missing members and where the contract is documented, or ``None`` if it has it.

    ``observe`` must also cover every outcome subspace, checked by calling it once (it reads the
    world's state and changes nothing); if it raises now, the learner finds out at run time.
    """
    name = type(env).__name__
    missing = missing_members(env, capability)
    if missing:
        methods = (Environment, TeachingEnvironment)
        members = ", ".join(
            f"{m}()" if any(callable(getattr(c, m, None)) for c in methods) else m for m in missing
        )
        return f"{name} lacks {members} (the contract: {CONTRACT_DOC})"
    if capability == "observe":
        try:
            state = env.observe()
        except Exception:
            return None
        absent = [n for n in env.outcome_spaces if not isinstance(state, dict) or n not in state]
        if absent:
            return (
                f"{name}.observe() gives no {', '.join(absent)}; it must give every outcome subspace "
                f"(the contract: {CONTRACT_DOC})"
            )
    return None
