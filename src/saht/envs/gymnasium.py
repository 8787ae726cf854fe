"""``gym:ID``: any Gymnasium environment with a continuous (``Box``) action space as an SGIM-SAHT setup.

The adapter :class:`GymnasiumEnvironment` turns a Gymnasium environment into a saht
:class:`~saht.envs.Environment` without writing a class (``docs/environments/gymnasium.md``):

* **primitives**: a primitive π_θ is a parametrised open-loop action sequence over ``steps``
  environment steps (:class:`PrimitiveForm`: :class:`RBFSequence`, the default "dmp" form,
  :class:`ConstantAction`, :class:`PiecewiseLinear`), clipped to the action space; a complex
  policy runs its primitives one after the other without resetting;
* **outcome subspaces** Ω_i are named parts of what the environment shows
  (:class:`OutcomeExtractor`): slices or keys of the observation (Dict observations such as
  ``achieved_goal`` included) or of ``info``, sums and differences of them, or a user's function
  ``(obs, info) -> vector``; their boxes are given, or estimated once from random rollouts with a
  fixed seed (:func:`estimate_bounds`) and recorded in :meth:`~GymnasiumEnvironment.get_config`;
* **test goals** per subspace are outcomes reached by random policies from a stream of their own
  (:func:`spread_subset` keeps a set that covers what they reach), or given by the user.

``saht.make("gym:Pendulum-v1", steps=50)`` and ``saht run --env gym:Pendulum-v1 --env-param
steps=50`` build it through the registry's ``gym`` family. Gymnasium itself is imported only when
an environment is built, so this module (and the family) exist without the optional extra
``saht[gymnasium]``.
"""

from __future__ import annotations

import functools
import importlib
import re
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from saht.envs.base import Environment, Outcomes
from saht.envs.registry import EnvSpec, register_family
from saht.errors import ConfigError
from saht.seeding import stream
from saht.spaces import Box

__all__ = [
    "PRIMITIVE_FORMS",
    "ConstantAction",
    "GymnasiumEnvironment",
    "OutcomeExtractor",
    "PiecewiseLinear",
    "PrimitiveForm",
    "RBFSequence",
    "estimate_bounds",
    "gym_env_spec",
    "spread_subset",
]

#: What a user function of an outcome subspace is: ``(obs, info) -> vector`` (None: absent).
OutcomeFunction = Callable[[Any, dict], Any]

INSTALL_HINT = "pip install 'saht[gymnasium]'"


def _gymnasium():
    """The ``gymnasium`` module, or a ConfigError saying how to install the optional extra."""
    try:
        return importlib.import_module("gymnasium")
    except ImportError:
        raise ConfigError(f"gym:ID environments need the optional extra: {INSTALL_HINT}") from None


def _first_line(err: BaseException) -> str:
    text = str(err).strip()
    return f"{type(err).__name__}: {text.splitlines()[0]}" if text else type(err).__name__


# -- primitives π_θ ----------------------------------------------------------------------------
class PrimitiveForm:
    """How a primitive π_θ ∈ Π becomes an open-loop action sequence ``(steps, action_dim)``.

    Every form is linear in θ: θ holds ``k`` parameters per action dimension, and the action at
    step ``t`` of dimension ``d`` is ``clip(Σ_j M[t, j]·θ[d, j])`` with a fixed ``(steps, k)``
    matrix ``M`` of the form. The parameters of dimension ``d`` range over the action bounds,
    widened about their centre by ``amplitude`` (> 1 lets the sequence saturate at the bounds).

    Args:
        action_low: lower action bound per dimension (finite).
        action_high: upper action bound per dimension (finite).
        steps: environment steps per primitive.
        n_basis: parameters per action dimension (forms with one parameter ignore it).
        amplitude: half-width of each parameter's range, in half-widths of the action range.
    """

    name = ""
    label = "p"

    def __init__(
        self,
        action_low: np.ndarray,
        action_high: np.ndarray,
        steps: int,
        n_basis: int = 3,
        amplitude: float = 1.0,
    ) -> None:
        self.action_low = np.asarray(action_low, dtype=float).reshape(-1)
        self.action_high = np.asarray(action_high, dtype=float).reshape(-1)
        self.steps = int(steps)
        self.n_basis = int(n_basis)
        self.amplitude = float(amplitude)
        self.matrix = self._matrix()
        self.k = self.matrix.shape[1]

    def _matrix(self) -> np.ndarray:
        raise NotImplementedError

    @property
    def action_dim(self) -> int:
        """Dimensions of one action."""
        return self.action_low.size

    def space(self) -> Box:
        """The primitive policy space Π: ``k`` parameters per action dimension."""
        centre = (self.action_low + self.action_high) / 2.0
        half = self.amplitude * (self.action_high - self.action_low) / 2.0
        low, high = np.repeat(centre - half, self.k), np.repeat(centre + half, self.k)
        suffix = [""] if self.k == 1 else [f".{self.label}{j + 1}" for j in range(self.k)]
        labels = [f"a{d}{s}" for d in range(self.action_dim) for s in suffix]
        return Box("primitive", low, high, labels)

    def actions(self, theta: np.ndarray) -> np.ndarray:
        """The action sequence of π_θ: ``(steps, action_dim)``, inside the action bounds."""
        params = np.asarray(theta, dtype=float).reshape(self.action_dim, self.k)
        return np.clip(self.matrix @ params.T, self.action_low, self.action_high)


class ConstantAction(PrimitiveForm):
    """The ``constant`` form: θ is one action, held for every step of the primitive."""

    name = "constant"
    label = "a"

    def _matrix(self) -> np.ndarray:
        return np.ones((self.steps, 1))


class RBFSequence(PrimitiveForm):
    """The ``dmp`` form (the default), the DMP forcing term: a normalised weighted sum of ``n_basis``
    Gaussian radial basis functions per action dimension over the primitive's phase.

    ``a_d(t) = clip(Σ_j ψ_j(s) w_dj / Σ_j ψ_j(s))`` with phase ``s = t / (steps − 1)``, centres
    evenly spaced in [0, 1] and width σ = 0.5 / (n_basis − 1) (neighbours overlap at e^-2); one
    basis function gives a constant action.
    """

    name = "dmp"
    label = "w"

    def _matrix(self) -> np.ndarray:
        n = self.n_basis
        if n == 1:
            return np.ones((self.steps, 1))
        phase = np.linspace(0.0, 1.0, self.steps)[:, None] if self.steps > 1 else np.zeros((1, 1))
        centres = np.linspace(0.0, 1.0, n)[None, :]
        sigma = 0.5 / (n - 1)
        psi = np.exp(-0.5 * ((phase - centres) / sigma) ** 2)
        return psi / psi.sum(axis=1, keepdims=True)


class PiecewiseLinear(PrimitiveForm):
    """The ``piecewise-linear`` form: ``n_basis`` knots per action dimension at evenly spaced steps
    (the first and the last step included), linearly interpolated in between."""

    name = "piecewise-linear"
    label = "k"

    def _matrix(self) -> np.ndarray:
        n = self.n_basis
        if n == 1:
            return np.ones((self.steps, 1))
        t = np.arange(self.steps, dtype=float)
        knots = np.linspace(0.0, max(self.steps - 1, 0), n)
        return np.stack([np.interp(t, knots, np.eye(n)[j]) for j in range(n)], axis=1)


#: The primitive forms by name (``primitive=`` of :class:`GymnasiumEnvironment`).
PRIMITIVE_FORMS: dict[str, type[PrimitiveForm]] = {
    form.name: form for form in (RBFSequence, ConstantAction, PiecewiseLinear)
}


# -- outcome subspaces Ω_i -----------------------------------------------------------------------
_IDENT = r"[A-Za-z_][A-Za-z0-9_]*"
_TERM = re.compile(rf"\s*(?P<sign>[+-])?\s*(?P<source>{_IDENT})(?P<access>(?:\s*\[[^\[\]]*\])*)\s*")
_ACCESSOR = re.compile(r"\[([^\[\]]*)\]")
_SLICE = re.compile(r"^\s*(-?\d+)?\s*:\s*(-?\d+)?\s*(?::\s*(-?\d+)?\s*)?$")
_INDEXES = re.compile(r"^\s*-?\d+\s*(,\s*-?\d+\s*)*$")
_FUNCTION = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_][\w.]*$")


class _Missing(Exception):
    """An ``info`` key that this step's info does not hold: the outcome is absent."""


class OutcomeKeyError(KeyError):
    """An outcome names a key that the observation does not have."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


def _accessor(text: str, spec: str) -> int | slice | list[int] | str:
    if _SLICE.match(text):
        parts = [int(p) if p not in (None, "") else None for p in _SLICE.match(text).groups()]
        return slice(*parts)
    if _INDEXES.match(text):
        values = [int(v) for v in text.split(",")]
        return values[0] if len(values) == 1 else values
    key = text.strip().strip("'\"")
    if not key:
        raise ConfigError(f"outcome {spec!r}: empty [] accessor")
    return key


def _parse(spec: str) -> list[tuple[int, str, list]]:
    """``obs[0:2] + info[x]`` → ``[(+1, "obs", [slice(0, 2)]), (+1, "info", ["x"])]``."""
    terms, pos = [], 0
    while pos < len(spec):
        match = _TERM.match(spec, pos)
        if match is None or match.end() == pos or (terms and match["sign"] is None):
            raise ConfigError(
                f"cannot read outcome {spec!r} at {spec[pos:]!r}; write e.g. obs[0:2], achieved_goal, "
                "info[key], obs[8:10]+obs[4:6] or module:function"
            )
        accessors = [_accessor(a, spec) for a in _ACCESSOR.findall(match["access"])]
        source = match["source"]
        if source not in ("obs", "info"):  # a Dict observation's key: achieved_goal = obs[achieved_goal]
            source, accessors = "obs", [source, *accessors]
        terms.append((-1 if match["sign"] == "-" else 1, source, accessors))
        pos = match.end()
    if not terms:
        raise ConfigError("an outcome specification must not be empty")
    return terms


def _keys(value: Any) -> str:
    return ", ".join(map(str, value)) if isinstance(value, Mapping) and value else "none"


class OutcomeExtractor:
    """Reads one outcome subspace Ω_i from what the environment shows after a step: ``(obs, info)``.

    ``spec`` is a string or a function:

    * ``"obs"``, ``"obs[0:2]"``, ``"obs[3]"``, ``"obs[0,2]"``: the (flattened) observation or part
      of it; ``"achieved_goal"`` or ``"obs[achieved_goal][0:2]"``: a key of a Dict observation;
    * ``"info[key]"``, ``"info[key][0]"``: an entry of ``info`` (absent from the outcomes when
      a step's ``info`` lacks the key);
    * terms joined by ``+`` or ``-``: ``"obs[8:10]+obs[4:6]"`` (Reacher's fingertip: the
      fingertip-to-target vector plus the target);
    * ``"module:function"`` or a callable ``function(obs, info) -> vector`` (None: absent).

    Args:
        name: the subspace's name.
        spec: what to read, as above.

    Raises:
        ConfigError: the string cannot be read, or a function reference cannot be imported.
    """

    def __init__(self, name: str, spec: str | OutcomeFunction) -> None:
        self.name = name
        self.spec = spec
        self.function: OutcomeFunction | None = None
        self.terms: list[tuple[int, str, list]] = []
        if callable(spec):
            self.function = spec
        elif isinstance(spec, str) and _FUNCTION.match(spec.strip()):
            self.function = _import_function(name, spec.strip())
        elif isinstance(spec, str):
            self.terms = _parse(spec)
        else:
            raise ConfigError(
                f"outcome {name!r} must be a string such as 'obs[0:2]' or a function (obs, info) -> vector, "
                f"got {spec!r}"
            )

    def __call__(self, obs: Any, info: dict) -> np.ndarray | None:
        """The outcome as a float vector, or None when it is absent from this step (an ``info``
        key this step lacks; a function that returns None or raises KeyError)."""
        if self.function is not None:
            try:
                value = self.function(obs, info)
            except KeyError:
                return None
            return None if value is None else np.asarray(value, dtype=float).reshape(-1)
        total = None
        try:
            for sign, source, accessors in self.terms:
                value = self._term(obs if source == "obs" else info, source, accessors)
                total = sign * value if total is None else total + sign * value
        except _Missing:
            return None
        return total

    def _term(self, value: Any, source: str, accessors: list) -> np.ndarray:
        where = "the observation" if source == "obs" else "info"
        for accessor in accessors:
            if isinstance(accessor, str):
                if not isinstance(value, Mapping):
                    raise OutcomeKeyError(f"{where} is not a Dict, it has no key {accessor!r}")
                if accessor not in value:
                    if source == "info":
                        raise _Missing(accessor)
                    raise OutcomeKeyError(f"{where} has no key {accessor!r}; keys: {_keys(value)}")
                value = value[accessor]
                where = f"{where}[{accessor}]"
            else:
                value = np.atleast_1d(np.asarray(value, dtype=float).reshape(-1)[accessor])
        if isinstance(value, Mapping):
            raise OutcomeKeyError(f"{where} is a Dict; name one of its keys: {_keys(value)}")
        return np.asarray(value, dtype=float).reshape(-1)

    def validate(self, reset: tuple[Any, dict], step: tuple[Any, dict]) -> int:
        """Read the outcome from the ``(obs, info)`` of a reset and of the step after it; return
        its dimension. Raises a one-line ConfigError naming what does not exist (a function must
        give a value after the step)."""
        infos = [reset[1], step[1]]
        if self.function is None:
            for _, source, accessors in self.terms:
                if source == "info" and not any(_has_path(i, accessors) for i in infos):
                    keys = sorted({str(k) for i in infos if isinstance(i, Mapping) for k in i})
                    raise ConfigError(
                        f"outcome {self.name!r}: info has no {_path('info', accessors)}; "
                        f"info keys: {', '.join(keys) or 'none'}"
                    )
        values = []
        for after_step, (obs, info) in enumerate((reset, step)):
            try:
                if self.function is not None and after_step:
                    value = self.function(obs, info)
                    value = None if value is None else np.asarray(value, dtype=float).reshape(-1)
                else:
                    value = self(obs, info)
            except OutcomeKeyError as err:
                raise ConfigError(f"outcome {self.name!r}: {err}") from None
            except Exception as err:
                raise ConfigError(f"outcome {self.name!r} ({self.spec!r}): {_first_line(err)}") from None
            if value is not None:
                values.append(value)
        if not values:
            raise ConfigError(f"outcome {self.name!r} ({self.spec!r}) gave no value after a reset and a step")
        dims = {v.size for v in values}
        if len(dims) != 1 or 0 in dims:
            raise ConfigError(f"outcome {self.name!r} ({self.spec!r}) gave vectors of sizes {sorted(dims)}")
        return dims.pop()

    def space_bounds(self, observation_space: Any) -> tuple[np.ndarray, np.ndarray] | None:
        """The outcome's bounds implied by a Box observation space (interval arithmetic over the
        terms), or None when some term is not a part of the observation with known bounds."""
        if self.function is not None:
            return None
        low = high = None
        for sign, source, accessors in self.terms:
            bounds = _space_part(observation_space, accessors) if source == "obs" else None
            if bounds is None:
                return None
            term_low, term_high = bounds if sign > 0 else (-bounds[1], -bounds[0])
            if low is not None and term_low.shape != low.shape:
                return None
            low = term_low if low is None else low + term_low
            high = term_high if high is None else high + term_high
        return low, high


def _has_path(info: Any, accessors: list) -> bool:
    for accessor in accessors:
        if not isinstance(accessor, str):
            return True
        if not isinstance(info, Mapping) or accessor not in info:
            return False
        info = info[accessor]
    return True


def _path(source: str, accessors: list) -> str:
    keys = [a for a in accessors if isinstance(a, str)]
    return f"key {keys[0]!r}" if len(keys) == 1 else f"entry {source}[{']['.join(keys)}]"


def _space_part(space: Any, accessors: list) -> tuple[np.ndarray, np.ndarray] | None:
    low = high = None
    for accessor in accessors:
        if isinstance(accessor, str):
            sub = getattr(space, "spaces", None)
            if low is not None or not isinstance(sub, Mapping) or accessor not in sub:
                return None
            space = sub[accessor]
        else:
            if low is None:
                if not hasattr(space, "low"):
                    return None
                low = np.asarray(space.low, dtype=float).reshape(-1)
                high = np.asarray(space.high, dtype=float).reshape(-1)
            low, high = np.atleast_1d(low[accessor]), np.atleast_1d(high[accessor])
    if low is None:
        if not hasattr(space, "low") or isinstance(getattr(space, "spaces", None), Mapping):
            return None
        low = np.asarray(space.low, dtype=float).reshape(-1)
        high = np.asarray(space.high, dtype=float).reshape(-1)
    return low, high


def _import_function(name: str, reference: str) -> OutcomeFunction:
    module_name, _, attribute = reference.partition(":")
    try:
        value: Any = importlib.import_module(module_name)
        for part in attribute.split("."):
            value = getattr(value, part)
    except Exception as err:
        raise ConfigError(f"outcome {name!r}: cannot import {reference!r}: {_first_line(err)}") from None
    if not callable(value):
        raise ConfigError(f"outcome {name!r}: {reference!r} is not a function (obs, info) -> vector")
    return value


def _outcome_specs(outcomes: Any, observation_space: Any) -> dict[str, str | OutcomeFunction]:
    """``outcomes=`` as an ordered dict name → spec (a string names the subspace after itself)."""
    if outcomes is None:
        spaces = getattr(observation_space, "spaces", None)
        if isinstance(spaces, Mapping):
            if "achieved_goal" in spaces:
                return {"achieved_goal": "achieved_goal"}
            raise ConfigError(
                f"the observation is a Dict ({', '.join(map(str, spaces))}): choose the outcomes, "
                'e.g. outcomes=KEY or outcomes={"name": "obs[KEY][0:2]"}'
            )
        return {"obs": "obs"}
    if isinstance(outcomes, str) or callable(outcomes):
        outcomes = [outcomes]
    if isinstance(outcomes, (list, tuple)):
        named: dict[str, Any] = {}
        for spec in outcomes:
            name = spec if isinstance(spec, str) else getattr(spec, "__name__", "outcome")
            named[name.strip() if name != "<lambda>" else "outcome"] = spec
        outcomes = named
    if not isinstance(outcomes, Mapping) or not outcomes:
        raise ConfigError(
            f"outcomes must be a specification such as 'obs[0:2]', a list of them or a dict name -> "
            f"specification, got {outcomes!r}"
        )
    for name in outcomes:
        if not isinstance(name, str) or not name.strip():
            raise ConfigError(f"outcome subspace names must be non-empty strings, got {name!r}")
    return dict(outcomes)


# -- bounds and test goals ---------------------------------------------------------------------
def estimate_bounds(
    samples: np.ndarray, margin: float, space_bounds: tuple[np.ndarray, np.ndarray] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The box of an outcome subspace Ω_i estimated from outcomes reached by random policies.

    The smallest box holding ``samples`` ``(n, dim)``, widened by ``margin`` × its width on each
    side (a dimension that never changed by ``margin`` × max(1, |value|)), then cut to the
    observation space's finite bounds ``space_bounds`` when they are known.
    """
    low, high = samples.min(axis=0), samples.max(axis=0)
    width = high - low
    flat = width <= 1e-12 * np.maximum(1.0, np.abs(high))
    pad = np.where(flat, margin * np.maximum(1.0, np.abs(high)), margin * width)
    pad = np.where(pad > 0, pad, 1e-6)
    low, high = low - pad, high + pad
    if space_bounds is not None:
        s_low, s_high = (np.asarray(b, dtype=float) for b in space_bounds)
        if s_low.shape == low.shape:
            cut_low = np.where(np.isfinite(s_low), np.maximum(low, s_low), low)
            cut_high = np.where(np.isfinite(s_high), np.minimum(high, s_high), high)
            keep = cut_high > cut_low
            low, high = np.where(keep, cut_low, low), np.where(keep, cut_high, high)
    return low, high


def spread_subset(points: np.ndarray, n: int) -> np.ndarray:
    """Indices of ``n`` of ``points`` that cover them evenly: greedy farthest-point sampling from
    the first point (each next point is the one farthest from those chosen). Fewer than ``n``
    when the points hold fewer distinct values."""
    points = np.asarray(points, dtype=float)
    if len(points) == 0:
        return np.zeros(0, dtype=int)
    chosen = [0]
    distance = np.linalg.norm(points - points[0], axis=1)
    while len(chosen) < min(n, len(points)):
        far = int(np.argmax(distance))
        if distance[far] <= 0.0:
            break
        chosen.append(far)
        distance = np.minimum(distance, np.linalg.norm(points - points[far], axis=1))
    return np.array(chosen, dtype=int)


def _bounds_pair(name: str, value: Any, dim: int) -> tuple[np.ndarray, np.ndarray]:
    try:
        low, high = (np.broadcast_to(np.asarray(v, dtype=float).reshape(-1), (dim,)) for v in value)
        Box(name, low, high)
    except Exception as err:
        raise ConfigError(
            f"bounds[{name!r}] must be [low, high] with {dim} finite values each, low < high: "
            f"{_first_line(err)}"
        ) from None
    return low.copy(), high.copy()


def _int(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ConfigError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _number(name: str, value: Any, minimum: float, inclusive: bool) -> float:
    number = isinstance(value, (int, float, np.number)) and not isinstance(value, bool)
    if not number or not np.isfinite(value) or value < minimum or (value == minimum and not inclusive):
        raise ConfigError(f"{name} must be a number {'>=' if inclusive else '>'} {minimum:g}, got {value!r}")
    return float(value)


def _mapping(name: str, value: Any) -> dict:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ConfigError(f"{name} must be a JSON object (a dict), got {value!r}")
    return dict(value)


# -- the environment ---------------------------------------------------------------------------
class GymnasiumEnvironment(Environment):
    """A Gymnasium environment with a continuous (``Box``) action space as an SGIM-SAHT world.

    A primitive π_θ ∈ Π is an open-loop action sequence of ``steps`` environment steps built by
    the ``primitive`` form; a complex policy runs primitive after primitive without reset. Each
    outcome subspace Ω_i is read from the observation and ``info`` at the end of the prefix
    executed so far (:class:`OutcomeExtractor`); outcomes are clipped into their box. An episode
    that Gymnasium ends (``terminated`` or ``truncated``, e.g. by its time limit) ends the current
    primitive at that step, and later primitives do nothing until the next reset.

    Args:
        env_id: the Gymnasium id, e.g. ``"Pendulum-v1"`` (``"module:Env-v0"`` imports ``module``).
        outcomes: the outcome subspaces: a specification (see :class:`OutcomeExtractor`), a list
            of them (each names its subspace) or a dict name → specification. Default: the whole
            observation (``"obs"``), or ``achieved_goal`` for a Dict observation that has it.
        primitive: the form of a primitive: ``"dmp"`` (RBF weights, default), ``"constant"`` or
            ``"piecewise-linear"`` (:data:`PRIMITIVE_FORMS`).
        steps: environment steps per primitive.
        n_basis: parameters per action dimension of the ``dmp`` and ``piecewise-linear`` forms.
        amplitude: half-width of a primitive parameter's range, in half-widths of the action range.
        bounds: dict name → ``[low, high]`` of outcome subspaces; the others are estimated (after
            construction this holds every subspace's box, so ``get_config`` records them).
        bounds_rollouts: random complex policies run to estimate the bounds.
        bounds_margin: each estimated box is widened by this fraction of its width on each side.
        reset_seed: the seed of every Gymnasium reset: the start state is the same at every reset
            and an outcome is a function of the policy (default 0). None: reset with the seed the
            learner or evaluator passes, so that the start state varies like the task's own.
        reset_options: ``options`` of Gymnasium's ``reset`` (e.g. Pendulum's ``x_init``).
        make_kwargs: keyword arguments of ``gymnasium.make`` (e.g. ``{"max_episode_steps": 400}``;
            the environment checker is off unless ``disable_env_checker`` is given).
        max_policy_length: n_max, the longest complex policy random exploration draws.
        reset_every: the learner resets the world every this many episodes.
        n_test_goals: test goals per subspace.
        test_goal_pool: the test goals are ``n_test_goals`` chosen by :func:`spread_subset` among
            the outcomes of ``n_test_goals × test_goal_pool`` random policies (1: the outcomes of
            ``n_test_goals`` random policies, as they come).
        given_test_goals: dict name → ``(n, dim)`` test goals replacing the drawn ones.
        test_set_seed: seed of the random policies behind the test goals and the bounds (each
            from its own stream, ``saht.seeding.stream(test_set_seed, "test-goals" | "bounds")``).

    Raises:
        ConfigError: in one line: Gymnasium or the id missing, an action space that is not a
            finite ``Box``, an outcome that names no part of the observation or ``info``, or a
            bad parameter value.
    """

    def __init__(
        self,
        env_id: str,
        outcomes: Any = None,
        primitive: str = "dmp",
        steps: int = 50,
        n_basis: int = 3,
        amplitude: float = 1.0,
        bounds: dict[str, Any] | None = None,
        bounds_rollouts: int = 200,
        bounds_margin: float = 0.1,
        reset_seed: int | None = 0,
        reset_options: dict[str, Any] | None = None,
        make_kwargs: dict[str, Any] | None = None,
        max_policy_length: int = 1,
        reset_every: int = 1,
        n_test_goals: int = 100,
        test_goal_pool: int = 10,
        given_test_goals: dict[str, Any] | None = None,
        test_set_seed: int = 0,
    ) -> None:
        if primitive not in PRIMITIVE_FORMS:
            raise ConfigError(f"unknown primitive form {primitive!r}; valid: {', '.join(PRIMITIVE_FORMS)}")
        self.env_id, self.primitive = str(env_id), primitive
        self.steps, self.n_basis = _int("steps", steps, 1), _int("n_basis", n_basis, 1)
        self.bounds_rollouts = _int("bounds_rollouts", bounds_rollouts, 1)
        self.max_policy_length = _int("max_policy_length", max_policy_length, 1)
        self.reset_every = _int("reset_every", reset_every, 1)
        self.n_test_goals = _int("n_test_goals", n_test_goals, 1)
        self.test_goal_pool = _int("test_goal_pool", test_goal_pool, 1)
        self.test_set_seed = _int("test_set_seed", test_set_seed, 0)
        self.reset_seed = None if reset_seed is None else _int("reset_seed", reset_seed, 0)
        self.amplitude = _number("amplitude", amplitude, 0.0, inclusive=False)
        self.bounds_margin = _number("bounds_margin", bounds_margin, 0.0, inclusive=True)
        self.reset_options = _mapping("reset_options", reset_options) or None
        self.make_kwargs = _mapping("make_kwargs", make_kwargs)
        self._env = self._make()
        self._form = self._primitive_form()
        self.policy_space = self._form.space()
        self.outcomes = _outcome_specs(outcomes, self._env.observation_space)
        self._extractors = {name: OutcomeExtractor(name, spec) for name, spec in self.outcomes.items()}
        dims = self._validate_outcomes()
        self._rng = np.random.default_rng(stream(self.test_set_seed, "gym-reset"))
        self.outcome_spaces = self._outcome_boxes(dims, _mapping("bounds", bounds))
        self.bounds = {n: [s.low.tolist(), s.high.tolist()] for n, s in self.outcome_spaces.items()}
        self.given_test_goals = self._given_goals(_mapping("given_test_goals", given_test_goals))
        self._test_goals: dict[str, np.ndarray] | None = None
        self.reset()

    # -- construction ---------------------------------------------------------------------------
    def _make(self):
        gym = _gymnasium()
        kwargs = {"disable_env_checker": True, **self.make_kwargs}
        try:
            env = gym.make(self.env_id, **kwargs)
        except Exception as err:
            raise ConfigError(f"gym:{self.env_id}: gymnasium.make failed: {_first_line(err)}") from None
        space = env.action_space
        if not isinstance(space, gym.spaces.Box):
            env.close()
            raise ConfigError(
                f"gym:{self.env_id} has a {type(space).__name__} action space; saht needs a continuous "
                "Box action space (primitives are parametrised action sequences)"
            )
        if not (np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))):
            env.close()
            raise ConfigError(
                f"gym:{self.env_id}: the action space has infinite bounds; saht needs finite ones"
            )
        return env

    def _primitive_form(self) -> PrimitiveForm:
        space = self._env.action_space
        self._action_dtype = space.dtype
        self._action_shape = space.shape
        form = PRIMITIVE_FORMS[self.primitive]
        return form(space.low.reshape(-1), space.high.reshape(-1), self.steps, self.n_basis, self.amplitude)

    def _validate_outcomes(self) -> dict[str, int]:
        """Each outcome read after a reset and one step; its dimension. Unknown keys: ConfigError."""
        obs, reset_info = self._gym_reset(self.reset_seed if self.reset_seed is not None else 0)
        centre = self._form.actions(self.policy_space.denormalize(np.full(self.policy_space.dim, 0.5)))[0]
        step_obs, _, _, _, step_info = self._env.step(
            centre.astype(self._action_dtype).reshape(self._action_shape)
        )
        return {
            name: extractor.validate((obs, reset_info), (step_obs, step_info))
            for name, extractor in self._extractors.items()
        }

    def _outcome_boxes(self, dims: dict[str, int], given: dict[str, Any]) -> dict[str, Box]:
        unknown = [n for n in given if n not in dims]
        if unknown:
            known = ", ".join(dims)
            raise ConfigError(f"bounds names unknown outcome subspace {unknown[0]!r}; known: {known}")
        boxes = {name: _bounds_pair(name, given[name], dims[name]) for name in given}
        missing = [name for name in dims if name not in boxes]
        if missing:
            samples = self._bounds_samples(missing)
            obs_space = self._env.observation_space
            for name in missing:
                if not samples[name]:
                    raise ConfigError(
                        f"outcome {name!r} never appeared in {self.bounds_rollouts} random rollouts: "
                        f'give its bounds (bounds={{"{name}": [low, high]}})'
                    )
                points = np.array(samples[name])
                space_bounds = self._extractors[name].space_bounds(obs_space)
                boxes[name] = estimate_bounds(points, self.bounds_margin, space_bounds)
        return {name: Box(name, *boxes[name]) for name in dims}

    def _bounds_samples(self, names: list[str]) -> dict[str, list[np.ndarray]]:
        """Raw outcomes of random complex policies (every prefix and the reset state)."""
        rng = np.random.default_rng(stream(self.test_set_seed, "bounds"))
        samples: dict[str, list[np.ndarray]] = {name: [] for name in names}
        for _ in range(self.bounds_rollouts):
            for outcomes in self._random_rollout(rng):
                for name in names:
                    if outcomes.get(name) is not None and np.isfinite(outcomes[name]).all():
                        samples[name].append(outcomes[name])
        return samples

    def _random_rollout(self, rng: np.random.Generator) -> list[dict[str, np.ndarray]]:
        """Reset, then a random complex policy (length uniform in 1..n_max); the raw outcomes
        after the reset and after each primitive."""
        seed = self.reset_seed if self.reset_seed is not None else int(rng.integers(2**31))
        length = int(rng.integers(1, self.max_policy_length + 1))
        primitives = self.policy_space.sample(rng, length)
        obs, info = self._gym_reset(seed)
        self._done = False
        reached = [self._read(obs, info)]
        for primitive in primitives:
            self._run(primitive)
            reached.append(self._read(self._obs, self._info))
        return reached

    def _given_goals(self, given: dict[str, Any]) -> dict[str, list]:
        goals = {}
        for name, points in given.items():
            space = self.outcome_spaces.get(name)
            if space is None:
                known = ", ".join(self.outcome_spaces)
                raise ConfigError(f"given_test_goals names unknown outcome subspace {name!r}; known: {known}")
            arr = np.asarray(points, dtype=float)
            if arr.ndim == 1 and space.dim == 1:
                arr = arr[:, None]
            if arr.ndim != 2 or arr.shape[1] != space.dim or len(arr) == 0 or not np.isfinite(arr).all():
                raise ConfigError(f"given_test_goals[{name!r}] must be finite (n, {space.dim}) points")
            if not all(space.contains(p) for p in arr):
                raise ConfigError(
                    f"given_test_goals[{name!r}] lie outside the box of {name!r} "
                    f"({space.low.tolist()} to {space.high.tolist()}): widen it with bounds"
                )
            goals[name] = arr.tolist()
        return goals

    # -- stepping --------------------------------------------------------------------------------
    def _gym_reset(self, seed: int) -> tuple[Any, dict]:
        obs, info = self._env.reset(seed=int(seed), options=self.reset_options)
        self._obs, self._info, self._done, self._last_reset = obs, info, False, int(seed)
        return obs, info

    def _run(self, primitive: np.ndarray) -> None:
        """Run π_θ's action sequence; stop at the step where Gymnasium ends the episode."""
        actions = self._form.actions(primitive).astype(self._action_dtype)
        env = self._env
        for action in actions:
            if self._done:
                break
            obs, _, terminated, truncated, info = env.step(action.reshape(self._action_shape))
            self._obs, self._info = obs, info
            self._done = bool(terminated or truncated)

    def _read(self, obs: Any, info: dict) -> dict[str, np.ndarray]:
        """The raw (unclipped) outcomes of every subspace present in this step."""
        values = {}
        for name, extractor in self._extractors.items():
            value = extractor(obs, info)
            if value is not None:
                values[name] = value
        return values

    def _clipped(self, raw: dict[str, np.ndarray]) -> Outcomes:
        return {name: self.outcome_spaces[name].clip(value) for name, value in raw.items()}

    # -- the contract ----------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        """Reset the Gymnasium environment: with ``reset_seed`` if set (the same start state every
        time), else with ``seed``, else with the next seed of the adapter's own generator."""
        if self.reset_seed is not None:
            gym_seed = self.reset_seed
        elif seed is not None:
            gym_seed = int(seed)
        else:
            gym_seed = int(self._rng.integers(2**63))
        self._gym_reset(gym_seed)

    def execute(self, primitive: np.ndarray) -> Outcomes:
        """Run one primitive π_θ from the current state; the outcomes of the prefix run since the
        episode began: each subspace read from the last observation and ``info``, clipped into
        its box (an ``info`` outcome the last step lacks is left out)."""
        self._run(primitive)
        return self._clipped(self._read(self._obs, self._info))

    def observe(self) -> Outcomes:
        """Every outcome subspace's current value (CHIME's observables), clipped into its box; one
        that the current ``info`` lacks (e.g. right after a reset) is given as its box's centre."""
        read = self._clipped(self._read(self._obs, self._info))
        return {
            name: read[name] if name in read else (space.low + space.high) / 2.0
            for name, space in self.outcome_spaces.items()
        }

    def test_goals(self) -> dict[str, np.ndarray]:
        """The fixed test sets, one per subspace: ``given_test_goals``, or ``n_test_goals``
        outcomes reached by random policies drawn from ``stream(test_set_seed, "test-goals")``
        (a stream nothing else uses), spread over what they reach (:func:`spread_subset` on
        normalised outcomes). Computed on first call (the world is then back in the state of its last
        reset), then the same at every call."""
        if self._test_goals is None:
            last_reset = self._last_reset
            self._test_goals = self._draw_test_goals()
            self._gym_reset(last_reset)  # back to the state of the last reset
        return {name: goals.copy() for name, goals in self._test_goals.items()}

    def _draw_test_goals(self) -> dict[str, np.ndarray]:
        drawn = [n for n in self.outcome_spaces if n not in self.given_test_goals]
        goals = {n: np.array(self.given_test_goals[n], dtype=float) for n in self.given_test_goals}
        if drawn:
            rng = np.random.default_rng(stream(self.test_set_seed, "test-goals"))
            pool: dict[str, list[np.ndarray]] = {name: [] for name in drawn}
            for _ in range(self.n_test_goals * self.test_goal_pool):
                final = self._random_rollout(rng)[-1]
                for name in drawn:
                    if name in final and np.isfinite(final[name]).all():
                        pool[name].append(self.outcome_spaces[name].clip(final[name]))
            for name in drawn:
                if not pool[name]:
                    raise ConfigError(
                        f"no random policy reached outcome {name!r}: give its test goals (given_test_goals)"
                    )
                points = np.array(pool[name])
                space = self.outcome_spaces[name]
                goals[name] = points[spread_subset(space.normalize(points), self.n_test_goals)]
        return {name: goals[name] for name in self.outcome_spaces}

    def close(self) -> None:
        """Close the Gymnasium environment."""
        self._env.close()

    def __repr__(self) -> str:
        outcomes = list(self.outcomes)
        return f"GymnasiumEnvironment({self.env_id!r}, outcomes={outcomes}, primitive={self.primitive!r})"


# -- the registry's gym family -----------------------------------------------------------------
FAMILY_DESCRIPTION = (
    "any Gymnasium environment with a Box action space, e.g. gym:Pendulum-v1 "
    "(--env-param outcomes=obs[0:2] steps=50 ...; docs/environments/gymnasium.md)"
)


def gym_env_spec(env_id: str) -> EnvSpec:
    """The registry entry of ``gym:ENV_ID``: the adapter with the id bound.

    Raises:
        ConfigError: Gymnasium is not installed, or does not know ``env_id``.
    """
    gym = _gymnasium()
    module, _, name = env_id.rpartition(":")
    try:
        if module:
            importlib.import_module(module)
        gym.spec(name)
    except Exception as err:
        raise ConfigError(f"unknown Gymnasium environment gym:{env_id}: {_first_line(err)}") from None
    description = f"Gymnasium's {env_id} through saht's adapter (docs/environments/gymnasium.md)"
    return EnvSpec(f"gym:{env_id}", functools.partial(GymnasiumEnvironment, env_id), description)


register_family("gym", gym_env_spec, FAMILY_DESCRIPTION)
