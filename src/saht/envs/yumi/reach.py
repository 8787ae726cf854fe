"""The arm's reach as a grid map: where the tip ends up, sent to a point (docs/environments/yumi-table.md).

Damped-least-squares IK within the joint limits, run once on a grid of targets covering the
workspace above the table, gives for every node the tip position the arm actually reaches (the
target itself where it is reachable, the nearest point the arm gets to otherwise) and the joint
configuration. Tracking a DMP path is then a trilinear interpolation in that map: fast, and the
arm's posture is a fixed function of its tip position (one redundancy resolution, continued from
the start posture). The map is built coarse to fine: IK from the start posture on a grid twice as
coarse, then a few iterations on the fine grid warm-started from the coarse solution.
"""

from __future__ import annotations

import numpy as np

from saht.envs.yumi.kinematics import ArmChain

__all__ = ["ReachMap", "build_reach_map"]


class ReachMap:
    """Grid map target point → reached tip position and joint configuration.

    Args:
        low, high: corners of the grid box (m); targets outside it are first clipped to it.
        spacing: grid spacing (m).
        tips: ``(nx, ny, nz, 3)`` reached tip positions at the nodes.
        joints: ``(nx, ny, nz, 7)`` joint configurations at the nodes.
    """

    def __init__(
        self,
        low: np.ndarray,
        high: np.ndarray,
        spacing: float,
        tips: np.ndarray,
        joints: np.ndarray,
    ) -> None:
        self.low = np.asarray(low, dtype=float)
        self.high = np.asarray(high, dtype=float)
        self.spacing = float(spacing)
        self.shape = np.array(tips.shape[:3])
        self._tips = tips.reshape(-1, 3)
        self._joints = joints.reshape(-1, joints.shape[-1])
        sy, sz = self.shape[1] * self.shape[2], self.shape[2]
        corners = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
        self._strides = np.array([sy, sz, 1])
        self._corner_offsets = corners @ self._strides
        self._corners = corners.astype(float)

    @staticmethod
    def grid(low: np.ndarray, high: np.ndarray, spacing: float) -> np.ndarray:
        """Nodes of the grid, ``(nx, ny, nz, 3)``; ``high`` is rounded up to a whole number of cells."""
        counts = np.ceil((np.asarray(high) - low) / spacing - 1e-9).astype(int) + 1
        axes = [low[d] + spacing * np.arange(counts[d]) for d in range(3)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)

    def _weights(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Flat corner indices ``(m, 8)`` and trilinear weights ``(m, 8)`` of each point's cell."""
        u = (np.clip(points, self.low, self.high) - self.low) / self.spacing
        cell = np.minimum(u.astype(int), self.shape - 2)
        frac = u - cell
        index = cell @ self._strides
        w = np.where(self._corners[None], frac[:, None, :], 1.0 - frac[:, None, :]).prod(axis=2)
        return index[:, None] + self._corner_offsets, w

    def project(self, points: np.ndarray) -> np.ndarray:
        """Tip positions reached when the arm is sent to ``points`` ``(m, 3)``."""
        index, w = self._weights(points)
        return np.einsum("mc,mcd->md", w, self._tips[index])

    def joints_at(self, points: np.ndarray) -> np.ndarray:
        """Joint configurations ``(m, 7)`` for targets ``points`` ``(m, 3)`` (within the limits)."""
        index, w = self._weights(points)
        return np.einsum("mc,mcd->md", w, self._joints[index])


def build_reach_map(
    chain: ArmChain,
    seed: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    spacing: float,
    coarse_iterations: int = 40,
    fine_iterations: int = 8,
    damping: float = 0.05,
) -> ReachMap:
    """Solve DLS IK on a grid and return the :class:`ReachMap` (takes a fraction of a second).

    Args:
        chain: the arm.
        seed: start posture, the initial configuration of the coarse solve.
        low, high: grid box corners (m).
        spacing: fine grid spacing (m).
        coarse_iterations, fine_iterations: DLS iterations on the coarse and the fine grid.
        damping: DLS damping λ (m).
    """
    low = np.asarray(low, dtype=float)
    nodes = ReachMap.grid(low, np.asarray(high, dtype=float), spacing)
    coarse_nodes = nodes[::2, ::2, ::2]
    if min(coarse_nodes.shape[:3]) < 2:
        raise ValueError("the reach map's box must span at least two coarse cells per axis")
    flat = coarse_nodes.reshape(-1, 3)
    q, tip = chain.solve_ik(flat, seed, iterations=coarse_iterations, damping=damping)
    shape = coarse_nodes.shape[:3]
    coarse = ReachMap(
        low, coarse_nodes[-1, -1, -1], 2 * spacing, tip.reshape(*shape, 3), q.reshape(*shape, -1)
    )
    flat = nodes.reshape(-1, 3)
    q, tip = chain.solve_ik(flat, coarse.joints_at(flat), iterations=fine_iterations, damping=damping)
    shape = nodes.shape[:3]
    return ReachMap(low, nodes[-1, -1, -1], spacing, tip.reshape(*shape, 3), q.reshape(*shape, -1))
