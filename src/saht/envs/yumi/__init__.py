"""The ``yumi-table`` world: the environment, its world state and solver, and its building blocks
(arm kinematics, tip DMP, reach map, table). Importing it registers ``yumi-table``."""

from saht.envs.yumi.dmp import TipDMP
from saht.envs.yumi.environment import START_JOINTS, SUBSPACES, YumiTable
from saht.envs.yumi.kinematics import ArmChain, joint_table, load_right_arm
from saht.envs.yumi.reach import ReachMap, build_reach_map
from saht.envs.yumi.solver import TableWorld, YumiSolver
from saht.envs.yumi.state import WorldState
from saht.envs.yumi.table import Holding, SoundMaps, drag_objects

__all__ = [
    "START_JOINTS",
    "SUBSPACES",
    "ArmChain",
    "Holding",
    "ReachMap",
    "SoundMaps",
    "TableWorld",
    "TipDMP",
    "WorldState",
    "YumiSolver",
    "YumiTable",
    "build_reach_map",
    "drag_objects",
    "joint_table",
    "load_right_arm",
]
