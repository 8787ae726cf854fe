"""The ``yumi-table``'s world state between two primitives: the arm, the objects and what the
episode has seen (docs/environments/yumi-table.md). The environment advances it; its solver runs
policies from copies of it."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from saht.envs.yumi.table import Holding

__all__ = ["WorldState"]


@dataclass
class WorldState:
    """The world between two primitives: arm, objects, and what the current episode has seen.

    Attributes:
        tip: gripper tip position (m).
        joints: joint angles (only tracked with ``tracking="dls"``; ``None`` with the reach map).
        objects: ``(2, 2)`` object centres.
        holding: what the tip holds.
        episode_objects: object centres when the episode began.
        last_touch: where the tip last touched the interactive area (in the latest primitive, or in
            this episode: ``touch_scope``), or ``None``.
        sim: with ``physics="mujoco"``, the whole MuJoCo state (``None`` on the kinematic table).
    """

    tip: np.ndarray
    joints: np.ndarray | None
    objects: np.ndarray
    holding: Holding = field(default_factory=Holding)
    episode_objects: np.ndarray | None = None
    last_touch: np.ndarray | None = None
    sim: np.ndarray | None = None

    def copy(self) -> WorldState:
        """An independent copy."""
        return replace(
            self,
            tip=self.tip.copy(),
            joints=None if self.joints is None else self.joints.copy(),
            objects=self.objects.copy(),
            holding=Holding(self.holding.state, self.holding.offset),
            episode_objects=self.objects.copy()
            if self.episode_objects is None
            else self.episode_objects.copy(),
            sim=None if self.sim is None else self.sim.copy(),
        )
