"""``simple-arm``: Explauto's planar arm benchmark (docs/algorithms.md §7).

A planar arm of n revolute joints whose link lengths form a geometric series of the given
ratio and sum to 1. A primitive π_θ is the vector of joint angles; the outcome is the hand
position (x, y), observed with Gaussian noise. A complex policy's outcome after each primitive is
the hand position of that primitive's posture (the posture before does not matter); the only
state is where the hand is, which :meth:`SimpleArm.observe` reports (CHIME's planning root).

The arm also knows its own solutions: inverse kinematics (:func:`inverse_kinematics`, damped
least squares from the rest posture with a smoothness secondary task, within the joint limits)
gives the policy teacher of subspace ``hand`` (SGIM-ACTS / SGIM-PB's teachers, docs/algorithms.md §4).
"""

from __future__ import annotations

import math

import numpy as np

from saht.core._numeric import compiled
from saht.envs.base import Environment, Outcomes
from saht.core.spaces import Box

__all__ = ["SimpleArm", "PRESETS", "arm_lengths", "arm_jacobian", "inverse_kinematics"]

PRESETS: dict[str, dict] = {
    "low_dimensional": dict(
        n_joints=3,
        joint_limit=np.pi / 3,
        length_ratio=3.0,
        hand_low=(-0.5, -1.0),
        hand_high=(1.0, 1.0),
        test_goals_in="reach",
    ),
    "mid_dimensional": dict(
        n_joints=7,
        joint_limit=np.pi / 3,
        length_ratio=1.5,
        hand_low=(-0.5, -1.0),
        hand_high=(1.0, 1.0),
        test_goals_in="reach",
    ),
    "high_dimensional": dict(
        n_joints=50,
        joint_limit=np.pi / 12,
        length_ratio=1.0,
        hand_low=(-1.0, -1.0),
        hand_high=(1.0, 1.0),
        test_goals_in="disk",
    ),
}


def arm_lengths(n_joints: int, length_ratio: float) -> np.ndarray:
    """Link lengths l_i ∝ ratio^(−i), summing to 1 (Explauto's ``compute_lengths``)."""
    lengths = length_ratio ** -np.arange(n_joints, dtype=float)
    return lengths / lengths.sum()


def arm_jacobian(angles: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """∂hand/∂angles of a planar arm: ``(2, n)`` for angles ``(n,)``, ``(m, 2, n)`` for ``(m, n)``.

    With c_i the cumulative angles, ∂x/∂q_j = −Σ_{i≥j} l_i sin c_i and ∂y/∂q_j = Σ_{i≥j} l_i cos c_i.
    """
    cumulative = np.cumsum(angles, axis=-1)
    dx = -np.flip(np.cumsum(np.flip(lengths * np.sin(cumulative), -1), axis=-1), -1)
    dy = np.flip(np.cumsum(np.flip(lengths * np.cos(cumulative), -1), axis=-1), -1)
    return np.stack([dx, dy], axis=-2)


def inverse_kinematics(
    goals: np.ndarray,
    lengths: np.ndarray,
    limit: float,
    start: np.ndarray | None = None,
    iterations: int = 300,
    damping: float = 0.01,
    smoothing: float = 0.1,
    max_step: float = 0.2,
) -> np.ndarray:
    """Joint angles ``(m, n)`` putting a planar arm's hand on each of ``goals`` ``(m, 2)``.

    Damped least squares (Levenberg–Marquardt steps J^T (J J^T + λ² I)^{-1} e, each at most
    ``max_step`` rad long), started from the same posture for every goal (``start``, default the
    rest posture: all angles 0), clipped to the joint limits [−limit, limit] after every step.
    A secondary task in the Jacobian's null space smooths the arm: it lowers the sum of squared
    differences between consecutive joint angles without moving the hand (to first order), so
    that a long arm curls evenly. Batched over goals; deterministic. The caller checks how close
    each solution came (an unreachable goal ends as near as the limits let it).
    """
    goals = np.atleast_2d(np.asarray(goals, dtype=float))
    lengths = np.ascontiguousarray(lengths, dtype=float)
    n = len(lengths)
    q = (
        np.zeros((len(goals), n))
        if start is None
        else np.tile(np.asarray(start, dtype=float), (len(goals), 1))
    )
    for _ in range(iterations):
        error = goals - _hands(q, lengths)
        jac = arm_jacobian(q, lengths)
        pinv_x, pinv_y = _damped_pseudo_inverse(jac, damping)
        step = pinv_x * error[:, :1] + pinv_y * error[:, 1:]
        smooth = np.zeros_like(q)
        if n > 1:
            diff = np.diff(q, axis=-1)
            smooth[:, :-1] += diff
            smooth[:, 1:] -= diff
        smooth -= _along(pinv_x, pinv_y, jac, smooth)
        step += smoothing * smooth
        norm = np.sqrt(np.add.reduce(step * step, axis=-1, keepdims=True))
        step *= np.minimum(1.0, max_step / np.maximum(norm, 1e-300))
        q = np.clip(q + step, -limit, limit)
    return q


def _damped_pseudo_inverse(jac: np.ndarray, damping: float) -> tuple[np.ndarray, np.ndarray]:
    """The columns of J^T (J J^T + λ² I)^{-1} for Jacobians ``(m, 2, n)``: two ``(m, n)``
    arrays, the 2 × 2 inverse written out and every sum in index order (no BLAS, no LAPACK)."""
    dx, dy = jac[:, 0], jac[:, 1]
    a = np.add.reduce(dx * dx, axis=-1, keepdims=True) + damping**2
    b = np.add.reduce(dx * dy, axis=-1, keepdims=True)
    d = np.add.reduce(dy * dy, axis=-1, keepdims=True) + damping**2
    det = a * d - b * b
    return (dx * d - dy * b) / det, (dy * a - dx * b) / det


def _along(pinv_x: np.ndarray, pinv_y: np.ndarray, jac: np.ndarray, v: np.ndarray) -> np.ndarray:
    """J^+ (J v) for every row: ``v`` projected onto the hand's motion and back to the joints."""
    hand_x = np.add.reduce(jac[:, 0] * v, axis=-1, keepdims=True)
    hand_y = np.add.reduce(jac[:, 1] * v, axis=-1, keepdims=True)
    return pinv_x * hand_x + pinv_y * hand_y


_MASK64 = (1 << 64) - 1
_GOLDEN = 0x9E3779B97F4A7C15  # SplitMix64's increment


@compiled
def _hand(angles, lengths):  # pragma: no cover - compiled
    """Hand (x, y) of one posture: Σ_i l_i (cos c_i, sin c_i), c_i = θ_1 + … + θ_i, in joint order."""
    c = x = y = 0.0
    for i in range(angles.shape[0]):
        c += angles[i]
        x += lengths[i] * math.cos(c)
        y += lengths[i] * math.sin(c)
    return x, y


@compiled
def _hands(postures, lengths):  # pragma: no cover - compiled
    """:func:`_hand` of every row of ``postures`` ``(m, n)``: ``(m, 2)``."""
    out = np.empty((postures.shape[0], 2))
    for row in range(postures.shape[0]):
        out[row, 0], out[row, 1] = _hand(postures[row], lengths)
    return out


@compiled
def _mix64(z):  # pragma: no cover - compiled
    """SplitMix64's output function of a 64-bit word."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@compiled
def _unit(key, draw):  # pragma: no cover - compiled
    """Draw ``draw`` of SplitMix64 seeded with ``key``, as a float in [0, 1) (its top 53 bits)."""
    z = _mix64(np.uint64(key) + np.uint64(draw + 1) * np.uint64(0x9E3779B97F4A7C15))
    return float(z >> np.uint64(11)) * (2.0**-53)


@compiled
def _observed_hand(angles, lengths, noise, key, draw):  # pragma: no cover - compiled
    """The hand of ``angles`` plus Gaussian noise of σ ``noise``: one Box–Muller pair from draws
    ``draw`` and ``draw + 1`` of the stream ``key``."""
    x, y = _hand(angles, lengths)
    out = np.empty(2)
    if noise > 0.0:
        radius = math.sqrt(-2.0 * math.log(1.0 - _unit(key, draw)))
        turn = 2.0 * math.pi * _unit(key, draw + 1)
        x += noise * (radius * math.cos(turn))
        y += noise * (radius * math.sin(turn))
    out[0], out[1] = x, y
    return out


@compiled
def _observed_hands(policy, lengths, noise, key, draw, low, high):  # pragma: no cover - compiled
    """:func:`_observed_hand` of every primitive (row) of ``policy``, the k-th from draws
    ``draw + 2k`` and ``draw + 2k + 1``: ``(n, 2)``; and whether every hand lies within
    [``low``, ``high``] (False for NaN)."""
    out = np.empty((policy.shape[0], 2))
    inside = True
    for k in range(policy.shape[0]):
        hand = _observed_hand(policy[k], lengths, noise, key, draw + 2 * k)
        for j in range(2):
            out[k, j] = hand[j]
            if not (low[j] <= hand[j] <= high[j]):
                inside = False
    return out, inside


def hand_reference(angles: np.ndarray, lengths: np.ndarray) -> tuple[float, float]:
    """The compiled forward kinematics in plain Python: the same sums in the same order."""
    c = x = y = 0.0
    for angle, length in zip(angles.tolist(), lengths.tolist(), strict=True):
        c += angle
        x += length * math.cos(c)
        y += length * math.sin(c)
    return x, y


def _mix64_reference(z: int) -> int:
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK64
    return z ^ (z >> 31)


def unit_reference(key: int, draw: int) -> float:
    """Draw ``draw`` of SplitMix64 seeded with ``key`` as a float in [0, 1), in Python integers."""
    word = _mix64_reference(((key & _MASK64) + (draw + 1) * _GOLDEN) & _MASK64)
    return (word >> 11) * (2.0**-53)


def observed_hand_reference(angles, lengths, noise: float, key: int, draw: int) -> np.ndarray:
    """:meth:`SimpleArm.execute`'s compiled observation in plain Python (the property tests'
    reference): the hand plus a Box–Muller pair of normals from the counter-based stream."""
    x, y = hand_reference(np.asarray(angles, dtype=float), np.asarray(lengths, dtype=float))
    if noise > 0.0:
        radius = math.sqrt(-2.0 * math.log(1.0 - unit_reference(key, draw)))
        turn = 2.0 * math.pi * unit_reference(key, draw + 1)
        x += noise * (radius * math.cos(turn))
        y += noise * (radius * math.sin(turn))
    return np.array([x, y])


def noise_key(seed: int) -> int:
    """The noise stream's key of a reset seed: SplitMix64's output of the seed (distinct seeds,
    unrelated streams), as the signed 64-bit integer of the same bits (what numba passes)."""
    key = _mix64_reference((int(seed) + _GOLDEN) & _MASK64)
    return key - (1 << 64) if key >> 63 else key


class SimpleArm(Environment):
    """Planar n-joint arm: Π = joint angles in [−m, m]^n, one outcome subspace ``hand`` (x, y).

    Args:
        n_joints: number of joints (3, 7 or 50 in Explauto's configurations).
        joint_limit: m, the bound of every joint angle in radians.
        length_ratio: ratio between consecutive link lengths.
        noise: standard deviation of the Gaussian noise on the hand position.
        hand_low, hand_high: bounds of the outcome subspace ``hand``.
        n_test_goals: size of the fixed test set.
        test_goals_in: ``"disk"`` (uniform in the unit disk) or ``"reach"`` (hand positions of
            uniformly random postures).
        test_set_seed: seed of the test set (fixed, independent of the run's seed).
        teacher_tolerance: a teacher's inverse-kinematics solution is kept only if its
            noise-free hand lies within this normalised distance of the goal.

    The policy teacher (``teacher_subspaces``, :meth:`policy_demonstrations`) demonstrates
    postures found by :func:`inverse_kinematics` for goals drawn uniformly in ``hand`` (those out
    of reach rejected); the arm has no procedural teacher (one subspace: a procedure
    (``hand``, ``hand``) would be two postures, the second of which alone sets the hand).
    """

    deterministic = True  # reset(seed=s) restarts the hand noise: same primitives, same outcomes

    def __init__(
        self,
        n_joints: int = 7,
        joint_limit: float = np.pi / 3,
        length_ratio: float = 1.5,
        noise: float = 0.02,
        hand_low: tuple[float, float] = (-1.0, -1.0),
        hand_high: tuple[float, float] = (1.0, 1.0),
        n_test_goals: int = 100,
        test_goals_in: str = "reach",
        test_set_seed: int = 0,
        teacher_tolerance: float = 0.001,
    ) -> None:
        if int(n_joints) != n_joints or n_joints < 1:
            raise ValueError(f"n_joints must be a positive integer, got {n_joints!r}")
        if not joint_limit > 0 or not length_ratio > 0 or not noise >= 0:
            raise ValueError("joint_limit and length_ratio must be > 0 and noise >= 0")
        if test_goals_in not in ("disk", "reach"):
            raise ValueError(f"test_goals_in must be 'disk' or 'reach', got {test_goals_in!r}")
        if int(n_test_goals) != n_test_goals or n_test_goals < 1:
            raise ValueError(f"n_test_goals must be a positive integer, got {n_test_goals!r}")
        if not teacher_tolerance > 0:
            raise ValueError(f"teacher_tolerance must be > 0, got {teacher_tolerance!r}")
        self.n_joints = int(n_joints)
        self.joint_limit = float(joint_limit)
        self.length_ratio = float(length_ratio)
        self.noise = float(noise)
        self.hand_low = tuple(float(v) for v in hand_low)
        self.hand_high = tuple(float(v) for v in hand_high)
        self.n_test_goals = int(n_test_goals)
        self.test_goals_in = test_goals_in
        self.test_set_seed = int(test_set_seed)
        self.teacher_tolerance = float(teacher_tolerance)
        self.lengths = arm_lengths(self.n_joints, self.length_ratio)
        limits = np.full(self.n_joints, self.joint_limit)
        self.policy_space = Box("joints", -limits, limits)
        self.outcome_spaces = {"hand": Box("hand", self.hand_low, self.hand_high, ("x", "y"))}
        self.dependencies = {"hand": ("joints",)}  # the true graph: the joint angles set the hand
        self._noise_key = noise_key(0)  # until the first reset(seed=...)
        self._draw = 0
        self._rest_hand = self.forward(np.zeros(self.n_joints))
        self._hand = self._rest_hand

    def reset(self, seed: int | None = None) -> None:
        """Back to the rest posture (all angles 0); a seed restarts the hand noise.

        The noise is counter-based: the normals of the k-th observation after a reset come from
        draws 2k and 2k + 1 of a SplitMix64 stream keyed by the seed (:func:`noise_key`), so a
        reset costs one integer hash (learners reseed at every reset: the hot path).
        """
        self._hand = self._rest_hand
        if seed is not None:
            self._noise_key = noise_key(seed)
            self._draw = 0

    def forward(self, angles: np.ndarray) -> np.ndarray:
        """Noise-free hand position(s) for joint angles of shape ``(n_joints,)`` or ``(m, n)``:
        the links' vectors summed in joint order (the same bits on every CPU, no BLAS)."""
        angles = np.asarray(angles, dtype=float)
        if angles.ndim == 1:
            return np.array(_hand(angles, self.lengths))
        return _hands(np.ascontiguousarray(angles.reshape(-1, angles.shape[-1])), self.lengths).reshape(
            *angles.shape[:-1], 2
        )

    def execute(self, primitive: np.ndarray) -> Outcomes:
        """Move to the posture ``primitive`` and observe the noisy hand position."""
        if type(primitive) is not np.ndarray or primitive.dtype != np.float64:
            primitive = np.asarray(primitive, dtype=float)
        hand = _observed_hand(primitive, self.lengths, self.noise, self._noise_key, self._draw)
        self._draw += 2
        self._hand = hand
        return {"hand": hand}

    def policy_executor(self):
        """The arm's batched :meth:`execute` of a whole complex policy, or None for a subclass
        that overrides :meth:`execute` (the learner's episode loop calls each primitive then).

        The executor takes a float64 ``(n, n_joints)`` policy and the bounds ``(low, high)`` an
        outcome must lie in, runs the n primitives in one compiled call with the noise draws
        that n :meth:`execute` calls would use, and returns the ``(n, 2)`` hands observed after
        each and whether all lie within the bounds.
        """
        if type(self).execute is not SimpleArm.execute:
            return None
        return self._execute_policy

    def _execute_policy(
        self, policy: np.ndarray, low: np.ndarray, high: np.ndarray
    ) -> tuple[np.ndarray, bool]:
        hands, inside = _observed_hands(
            policy, self.lengths, self.noise, self._noise_key, self._draw, low, high
        )
        self._draw += 2 * len(policy)
        self._hand = hands[-1]
        return hands, inside

    def observe(self) -> Outcomes:
        """Where the hand is (CHIME's planning root): as last sensed by :meth:`execute` (noise
        included), or the rest posture's hand after :meth:`reset`. Reads no new noise."""
        return {"hand": np.array(self._hand, dtype=float)}

    def test_goals(self) -> dict[str, np.ndarray]:
        """100 fixed goals: uniform in the unit disk, or hand positions of random postures."""
        rng = np.random.default_rng(self.test_set_seed)
        if self.test_goals_in == "disk":
            radius = np.sqrt(rng.random(self.n_test_goals))
            angle = 2 * np.pi * rng.random(self.n_test_goals)
            goals = np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=1)
        else:
            goals = self.forward(self.policy_space.sample(rng, self.n_test_goals))
        return {"hand": self.outcome_spaces["hand"].clip(goals)}

    # ----------------------------------------------------------------- teachers (docs/algorithms.md §4)
    @property
    def teacher_subspaces(self) -> dict[str, tuple[str, ...]]:
        """A policy teacher for ``hand``; no procedural teacher (one subspace)."""
        return {"policy": ("hand",), "procedure": ()}

    def policy_demonstrations(self, subspace: str, n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """The policy teacher's demonstrations: ``n`` pairs (posture ``(1, n_joints)``, reached hand).

        Goals are drawn uniformly in ``hand`` from ``numpy.random.default_rng(seed)`` only, in
        batches; :func:`inverse_kinematics` solves each from the rest posture, and a solution is
        kept when its noise-free hand lies within ``teacher_tolerance`` of the goal (the hand it
        reached is the outcome returned; a learner repeating it meets the hand noise). Fewer than
        ``n`` only if 100·n + 100 goals gave fewer reachable ones.

        Raises:
            ValueError: a subspace other than ``hand``.
        """
        if subspace not in self.teacher_subspaces["policy"]:
            raise ValueError(f"no policy teacher for subspace {subspace!r}; valid: hand")
        rng, space = np.random.default_rng(seed), self.outcome_spaces["hand"]
        out: list[tuple[np.ndarray, np.ndarray]] = []
        drawn = 0
        while len(out) < n and drawn < 100 * n + 100:
            batch = min(4 * (n - len(out)) + 16, 100 * n + 100 - drawn)
            goals = space.sample(rng, batch)
            drawn += batch
            postures = inverse_kinematics(goals, self.lengths, self.joint_limit)
            hands = self.forward(postures)
            for posture, hand, goal in zip(postures, hands, goals, strict=True):
                if space.distance(hand, goal) <= self.teacher_tolerance and len(out) < n:
                    out.append((posture[None, :], hand))
        return out

    def procedure_demonstrations(self, subspace: str, n: int, seed: int) -> list:
        """The arm has no procedural teacher (``teacher_subspaces["procedure"]`` is empty).

        Raises:
            ValueError: always, naming the subspace.
        """
        raise ValueError(f"no procedure teacher for subspace {subspace!r}; the arm has none")
