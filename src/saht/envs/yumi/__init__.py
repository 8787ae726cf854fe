"""Building blocks of the ``yumi-table`` environment: arm kinematics, tip DMP, reach map, table."""

from saht.envs.yumi.dmp import TipDMP
from saht.envs.yumi.kinematics import ArmChain, joint_table, load_right_arm
from saht.envs.yumi.reach import ReachMap, build_reach_map
from saht.envs.yumi.table import Holding, SoundMaps, drag_objects

__all__ = [
    "ArmChain",
    "Holding",
    "ReachMap",
    "SoundMaps",
    "TipDMP",
    "build_reach_map",
    "drag_objects",
    "joint_table",
    "load_right_arm",
]
