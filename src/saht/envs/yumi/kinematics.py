"""Kinematics of the ABB YuMi's right arm from its URDF joint table (docs/environments/yumi-table.md).

The chain is the URDF's: ``yumi_joint_1_r, 2_r, 7_r, 3_r, 4_r, 5_r, 6_r``, each a revolute joint
about its frame's z axis, with the real joint origins (xyz, rpy) and limits. The gripper tip sits
0.13 m along the last link's z axis. Everything is batched numpy: configurations of shape ``(7,)``
or ``(m, 7)``, tip positions in the URDF world frame (the robot's base is 0.1 m above its origin).
The numbers ship in ``saht/data/yumi_right_arm.json`` with the URDF's BSD-2 notice
(``saht/data/YUMI-LICENSE.txt``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

import numpy as np

__all__ = ["JOINT_TABLE_FILE", "ArmChain", "joint_table", "load_right_arm", "rpy_matrix"]

JOINT_TABLE_FILE = "yumi_right_arm.json"


def rpy_matrix(rpy: np.ndarray | list[float]) -> np.ndarray:
    """URDF roll-pitch-yaw angles to a rotation matrix: ``Rz(yaw) @ Ry(pitch) @ Rx(roll)``."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _transform(xyz: list[float], rpy: list[float]) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = rpy_matrix(rpy)
    out[:3, 3] = xyz
    return out


@dataclass(frozen=True)
class ArmChain:
    """A serial chain of revolute joints about their local z axes, with a tool point.

    Attributes:
        names: joint names in chain order.
        origins: ``(n, 4, 4)`` fixed transforms parent link → joint frame (the base transform is
            folded into the first one).
        lower, upper: joint limits in radians, shape ``(n,)``.
        tool: tool point in the last link's frame, shape ``(3,)``.
    """

    names: tuple[str, ...]
    origins: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    tool: np.ndarray

    @property
    def n_joints(self) -> int:
        """Number of joints (7 for the YuMi arm)."""
        return len(self.names)

    def clip(self, q: np.ndarray) -> np.ndarray:
        """Project joint configurations onto the joint limits."""
        return np.clip(q, self.lower, self.upper)

    def _frames(self, q: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Joint-frame rotations ``(3, 3, m)`` and origins ``(3, m)`` in the world frame.

        Works on ``(m, n)`` configurations, structure-of-arrays layout (fast for large batches).
        """
        m = q.shape[0]
        cos, sin = np.cos(q).T, np.sin(q).T
        rotations, origins = [], []
        rot = np.broadcast_to(np.eye(3)[:, :, None], (3, 3, m))
        pos = np.zeros((3, m))
        for i, origin in enumerate(self.origins):
            pos = pos + np.einsum("ikm,k->im", rot, origin[:3, 3])
            a = np.einsum("ikm,kj->ijm", rot, origin[:3, :3])
            rot = np.empty((3, 3, m))
            rot[:, 0] = a[:, 0] * cos[i] + a[:, 1] * sin[i]
            rot[:, 1] = a[:, 1] * cos[i] - a[:, 0] * sin[i]
            rot[:, 2] = a[:, 2]
            rotations.append(rot)
            origins.append(pos)
        return rotations, origins

    def _tip(self, rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
        return (np.einsum("ikm,k->im", rot, self.tool) + pos).T

    def forward_kinematics(self, q: np.ndarray) -> np.ndarray:
        """Gripper tip position(s) in the world frame for ``(7,)`` or ``(m, 7)`` joint angles."""
        q = np.asarray(q, dtype=float)
        rotations, origins = self._frames(np.atleast_2d(q))
        tip = self._tip(rotations[-1], origins[-1])
        return tip[0] if q.ndim == 1 else tip

    def jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positional Jacobian ∂tip/∂q and the tip.

        Column i is ``z_i × (tip − o_i)``, with ``z_i`` and ``o_i`` joint i's axis and origin.

        Returns:
            ``(J, tip)``: ``J`` of shape ``(3, 7)`` or ``(m, 3, 7)``, ``tip`` ``(3,)`` or ``(m, 3)``.
        """
        q = np.asarray(q, dtype=float)
        rotations, origins = self._frames(np.atleast_2d(q))
        tip = self._tip(rotations[-1], origins[-1])
        ax, ay, az = np.stack([rot[:, 2] for rot in rotations], axis=2)  # (m, n) each
        lx, ly, lz = tip.T[:, :, None] - np.stack(origins, axis=2)
        jac = np.stack([ay * lz - az * ly, az * lx - ax * lz, ax * ly - ay * lx], axis=1)
        return (jac[0], tip[0]) if q.ndim == 1 else (jac, tip)

    def solve_ik(
        self,
        targets: np.ndarray,
        q0: np.ndarray,
        iterations: int = 20,
        damping: float = 0.05,
        max_step: float = 0.3,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Damped-least-squares inverse kinematics within the joint limits (batched).

        Each iteration takes ``Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e`` towards the target, limits every joint
        step to ``max_step`` radians and clips to the joint limits; unreachable targets end at a
        nearby reachable point (the tip goes as far as it can).

        Args:
            targets: tip targets, ``(3,)`` or ``(m, 3)``.
            q0: initial configurations, ``(7,)`` or ``(m, 7)`` (broadcast to the targets).
            iterations: number of DLS iterations.
            damping: λ, in metres.
            max_step: largest joint change per iteration, radians.

        Returns:
            ``(q, tip)``: final configurations and their tip positions.
        """
        targets = np.asarray(targets, dtype=float)
        single = targets.ndim == 1
        goal = np.atleast_2d(targets)
        q = self.clip(np.broadcast_to(np.asarray(q0, dtype=float), (goal.shape[0], self.n_joints)))
        eye = (damping**2) * np.eye(3)
        for _ in range(iterations):
            jac, tip = self.jacobian(q)
            err = goal - tip
            gram = jac @ np.swapaxes(jac, 1, 2) + eye
            step = np.swapaxes(jac, 1, 2) @ np.linalg.solve(gram, err[:, :, None])
            q = self.clip(q + np.clip(step[:, :, 0], -max_step, max_step))
        tip = self.forward_kinematics(q)
        return (q[0], tip[0]) if single else (q, tip)

    def track(
        self,
        path: np.ndarray,
        q0: np.ndarray,
        every: int = 1,
        iterations: int = 4,
        damping: float = 0.05,
    ) -> np.ndarray:
        """Follow a tip path by DLS IK from ``q0``, sequentially (exact but slow: milliseconds).

        IK is solved at every ``every``-th point of the path (and its last), each warm-started
        from the previous solution; joint angles are interpolated linearly in between.

        Returns:
            ``(len(path), 7)`` joint configurations, all within the limits.
        """
        path = np.asarray(path, dtype=float)
        n = len(path)
        steps = np.unique(np.append(np.arange(every - 1, n, every), n - 1))
        q = self.clip(np.asarray(q0, dtype=float))
        knots = [q]
        for k in steps:
            q = self.solve_ik(path[k], q, iterations=iterations, damping=damping)[0]
            knots.append(q)
        times = np.concatenate([[-1.0], steps])
        knots_arr = np.array(knots)
        grid = np.arange(n, dtype=float)
        return np.stack([np.interp(grid, times, knots_arr[:, j]) for j in range(self.n_joints)], 1)


def _chain_from_table(table: dict) -> ArmChain:
    base = np.eye(4)
    for link in table["base"]:
        base = base @ _transform(link["xyz"], link["rpy"])
    origins = []
    for joint in table["joints"]:
        if joint["type"] != "revolute" or not np.allclose(joint["axis"], [0.0, 0.0, 1.0]):
            raise ValueError(f"joint {joint['name']!r}: only revolute joints about z are supported")
        origins.append(_transform(joint["xyz"], joint["rpy"]))
    origins[0] = base @ origins[0]
    return ArmChain(
        names=tuple(j["name"] for j in table["joints"]),
        origins=np.array(origins),
        lower=np.array([j["lower"] for j in table["joints"]]),
        upper=np.array([j["upper"] for j in table["joints"]]),
        tool=np.array(table["tool"]["xyz"], dtype=float),
    )


def joint_table() -> dict:
    """The shipped URDF joint table of the right arm (``saht/data/yumi_right_arm.json``)."""
    text = resources.files("saht").joinpath("data", JOINT_TABLE_FILE).read_text(encoding="utf-8")
    return json.loads(text)


@lru_cache(maxsize=1)
def load_right_arm() -> ArmChain:
    """The YuMi right arm as an :class:`ArmChain` (world frame, tool 0.13 m along link 7's z)."""
    return _chain_from_table(joint_table())
