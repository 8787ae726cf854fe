"""``simple-arm``: Explauto's planar arm benchmark (SPEC §7.3).

A planar arm of n revolute joints whose link lengths form a geometric series of the given
ratio and sum to 1. A primitive π_θ is the vector of joint angles; the outcome is the hand
position (x, y), observed with Gaussian noise. The arm has no state across primitives: a
complex policy's outcome after each primitive is the hand position of that primitive's posture.
"""

from __future__ import annotations

import numpy as np

from saht.envs.base import Environment, Outcomes
from saht.spaces import Box

__all__ = ["SimpleArm", "PRESETS", "arm_lengths"]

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


_MASK64 = (1 << 64) - 1
_PCG_INCREMENT = 0xDA3E39CB94B95BDB_5851F42D4C957F2D  # any odd 128-bit constant


def _splitmix64(x: int) -> int:
    x = (x + 0x9E3779B97F4A7C15) & _MASK64
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _MASK64
    return x ^ (x >> 31)


def _pcg64_state(seed: int) -> dict:
    """A PCG64 state derived from ``seed`` by SplitMix64 (distinct seeds, distinct streams)."""
    high = _splitmix64(seed & _MASK64)
    low = _splitmix64(high ^ (seed >> 64))
    return {
        "bit_generator": "PCG64",
        "state": {"state": (high << 64) | low, "inc": _PCG_INCREMENT},
        "has_uint32": 0,
        "uinteger": 0,
    }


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
    """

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
    ) -> None:
        if int(n_joints) != n_joints or n_joints < 1:
            raise ValueError(f"n_joints must be a positive integer, got {n_joints!r}")
        if not joint_limit > 0 or not length_ratio > 0 or not noise >= 0:
            raise ValueError("joint_limit and length_ratio must be > 0 and noise >= 0")
        if test_goals_in not in ("disk", "reach"):
            raise ValueError(f"test_goals_in must be 'disk' or 'reach', got {test_goals_in!r}")
        if int(n_test_goals) != n_test_goals or n_test_goals < 1:
            raise ValueError(f"n_test_goals must be a positive integer, got {n_test_goals!r}")
        self.n_joints = int(n_joints)
        self.joint_limit = float(joint_limit)
        self.length_ratio = float(length_ratio)
        self.noise = float(noise)
        self.hand_low = tuple(float(v) for v in hand_low)
        self.hand_high = tuple(float(v) for v in hand_high)
        self.n_test_goals = int(n_test_goals)
        self.test_goals_in = test_goals_in
        self.test_set_seed = int(test_set_seed)
        self.lengths = arm_lengths(self.n_joints, self.length_ratio)
        limits = np.full(self.n_joints, self.joint_limit)
        self.policy_space = Box("joints", -limits, limits)
        self.outcome_spaces = {"hand": Box("hand", self.hand_low, self.hand_high, ("x", "y"))}
        self._rng = np.random.Generator(np.random.PCG64())

    def reset(self, seed: int | None = None) -> None:
        """The arm has no state; a seed restarts the hand noise's generator.

        Reseeding sets the PCG64 state directly from the seed (about 1 µs, against ~10 µs for a
        new ``default_rng``): learners reseed at every reset, so this is on the hot path.
        """
        if seed is not None:
            self._rng.bit_generator.state = _pcg64_state(int(seed))

    def forward(self, angles: np.ndarray) -> np.ndarray:
        """Noise-free hand position(s) for joint angles of shape ``(n_joints,)`` or ``(m, n)``."""
        cumulative = np.cumsum(angles, axis=-1)
        return np.stack([np.cos(cumulative) @ self.lengths, np.sin(cumulative) @ self.lengths], axis=-1)

    def execute(self, primitive: np.ndarray) -> Outcomes:
        """Move to the posture ``primitive`` and observe the noisy hand position."""
        hand = self.forward(primitive)
        if self.noise:
            hand = hand + self.noise * self._rng.standard_normal(2)
        return {"hand": hand}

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
