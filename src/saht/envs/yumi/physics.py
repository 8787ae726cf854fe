"""``yumi-table`` in MuJoCo: a DMP primitive run through the arm's joints (docs/environments/yumi-table.md).

``YumiTable(physics="mujoco")`` keeps the kinematic table's policy space and outcome rules and
lets MuJoCo decide where the tip and the objects go:

1. the primitive's DMP tip path (from the tip's sensed position) is kept in the workspace box and
   turned into joint angles by the arm's kinematics, exactly as on the kinematic table (the reach
   map's posture, or sequential DLS with ``tracking="dls"``), 50 knots over 1 s;
2. the joint path, linearly interpolated to the control rate (200 Hz), is sent to the right arm's
   position servos, then held for a short settling time (0.1 s); the arm is gravity-compensated,
   its joints are limited, and only its gripper meets the table and the objects
   (:mod:`saht.envs.yumi.scene`);
3. the table's sensors are read once per control step (one copy of ``sensordata``: the tool
   point, the gripper's touch force, the objects' positions), never with Python contact loops.

The outcomes are then computed from the sensed positions with the kinematic table's rules: a
*touch* is a control step with the sensed tool point within ``contact_margin`` of the table over
the play area, and an object *moved* when its sensed centre ends more than ``move_threshold``
from where the episode began. The objects move only by contact: pressed and dragged by friction
under the fingers, or pushed sideways. The whole MuJoCo state (``mjSTATE_INTEGRATION``: positions,
velocities, controls, warm start) travels with the world state, so a run is a function of its
start state and primitives: the same seed gives the same bits.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from saht.envs.yumi.scene import RIGHT_JOINTS, SceneConfig, build_model

if TYPE_CHECKING:  # the table as its solver sees it (no import of the environment: no circle)
    from saht.envs.yumi.solver import TableWorld
    from saht.envs.yumi.state import WorldState

__all__ = [
    "PrimitiveRun",
    "TablePhysics",
    "physics_policy_demonstrations",
    "physics_procedure_demonstrations",
    "scene_config",
]

_INSTALL_HINT = "physics='mujoco' needs MuJoCo 3 (pip install 'saht[mujoco]', which installs mujoco>=3.2,<4)"


def _mujoco():
    try:
        import mujoco
    except ImportError as exc:  # the optional extra is missing
        raise ImportError(_INSTALL_HINT) from exc
    major = int(mujoco.__version__.split(".")[0])
    if major != 3:
        raise ImportError(f"{_INSTALL_HINT}; found mujoco {mujoco.__version__}")
    return mujoco


@dataclass
class PrimitiveRun:
    """What one primitive did in MuJoCo, sampled once per control step.

    Attributes:
        tips: ``(n, 3)`` sensed tool-point positions.
        contact: ``(n,)`` the gripper's total contact normal force (N), from its touch sensor.
        objects: ``(n, 2, 3)`` sensed object centres.
        targets: ``(n, 7)`` the joint targets sent to the servos.
    """

    tips: np.ndarray
    contact: np.ndarray
    objects: np.ndarray
    targets: np.ndarray


def scene_config(env: TableWorld) -> SceneConfig:
    """The scene matching an environment's geometry (table, play area, objects, start posture)."""
    return SceneConfig(
        table_height=env.table_height,
        play_low=env.play_low,
        play_high=env.play_high,
        object_radius=env.object_radius,
        object_starts=(env.object1_start, env.object2_start),
        object_height=env.contact_margin,
        start_joints=env.start_joints,
    )


class TablePhysics:
    """The MuJoCo simulation of the YuMi table: executes joint paths, senses tip, contacts, objects.

    Args:
        config: the scene's parameters.
        duration: duration of a primitive's joint path (s): the DMP's.
        settle_time: how long the last target is held after the path (s).

    Example:
        >>> physics = TablePhysics(SceneConfig())
        >>> sim = physics.start_state()
        >>> tip, joints, objects = physics.sense(sim)
        >>> objects.round(3).tolist()
        [[0.35, -0.25], [0.45, -0.05]]
    """

    def __init__(self, config: SceneConfig, duration: float = 1.0, settle_time: float = 0.1) -> None:
        mujoco = _mujoco()
        self._mj = mujoco
        self.config = config
        self.duration = float(duration)
        self.settle_time = float(settle_time)
        self.model = build_model(config)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in RIGHT_JOINTS])
        self._obj_qadr = np.array([m.jnt_qposadr[m.joint(f"object{i}_free").id] for i in (1, 2)])
        self._spec = mujoco.mjtState.mjSTATE_INTEGRATION
        self._state_size = mujoco.mj_stateSize(m, self._spec)
        adr = {m.sensor(i).name: (m.sensor_adr[i], m.sensor_dim[i]) for i in range(m.nsensor)}
        self._tool = slice(adr["tool"][0], adr["tool"][0] + 3)
        self._touch = adr["gripper_touch"][0]
        self._objects = [slice(adr[f"object{i}"][0], adr[f"object{i}"][0] + 3) for i in (1, 2)]
        self._tool_site = m.site("tool_r").id
        self._object_bodies = [m.body(f"object{i}").id for i in (1, 2)]
        self.n_control = round(self.duration * config.control_rate)
        self.n_settle = round(self.settle_time * config.control_rate)
        # the velocity lead of each servo's set-point: kv / kp (see control_targets)
        self._lead = -m.actuator_biasprm[:, 2] / m.actuator_gainprm[:, 0]
        self._start = self._settled_start()
        #: what the sensors read during the latest primitive (``None`` before the first)
        self.last_run: PrimitiveRun | None = None

    # ----------------------------------------------------------------- state
    def _get(self) -> np.ndarray:
        out = np.empty(self._state_size)
        self._mj.mj_getState(self.model, self.data, out, self._spec)
        return out

    def _set(self, sim: np.ndarray) -> None:
        self._mj.mj_setState(self.model, self.data, sim, self._spec)

    def _settled_start(self) -> np.ndarray:
        """The reset state: arm in the start posture at rest, objects settled on the table."""
        mj, m, d = self._mj, self.model, self.data
        mj.mj_resetData(m, d)
        q0 = np.array(self.config.start_joints)
        d.qpos[self._qadr] = q0
        d.ctrl[:] = q0
        mj.mj_step(m, d, round(0.3 / m.opt.timestep))  # the objects sink to their resting depth
        d.qvel[:] = 0.0
        d.qpos[self._qadr] = q0  # the arm exactly in its posture (a servo at rest holds it)
        d.time = 0.0
        mj.mj_forward(m, d)
        return self._get()

    def start_state(self) -> np.ndarray:
        """A copy of the reset state (MuJoCo ``mjSTATE_INTEGRATION`` vector)."""
        return self._start.copy()

    def sense(self, sim: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tool point ``(3,)``, arm joints ``(7,)`` and object centres ``(2, 2)`` in ``sim``."""
        self._set(sim)
        self._mj.mj_kinematics(self.model, self.data)
        return self._sensed()

    def _sensed(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        d = self.data
        tip = d.site_xpos[self._tool_site].copy()
        joints = d.qpos[self._qadr].copy()
        objects = d.xpos[self._object_bodies, :2].copy()
        return tip, joints, objects

    # ----------------------------------------------------------------- one primitive
    def control_targets(self, q_now: np.ndarray, knots: np.ndarray) -> np.ndarray:
        """Servo set-points at the control rate for a joint path.

        ``knots`` ``(k, 7)`` are the joint angles at ``t = duration · (i + 1) / k``, joined
        linearly from ``q_now`` at t = 0 and sampled at the control instants; the last is held for
        the settling time. Each set-point leads the path by ``(kv / kp) · q̇``: a servo's force
        ``kp (q* − q) − kv q̇`` is then ``kp (q_path − q) + kv (q̇_path − q̇)``, PD tracking with
        velocity feed-forward (no lag on a path of constant speed).
        """
        k = len(knots)
        rate = self.config.control_rate
        times = self.duration * np.arange(k + 1) / k
        grid = np.arange(0, self.n_control + 1) / rate
        path = np.vstack([q_now, knots])
        q = np.empty((self.n_control + 1, path.shape[1]))
        for j in range(path.shape[1]):
            q[:, j] = np.interp(grid, times, path[:, j])
        out = np.empty((self.n_control + self.n_settle, path.shape[1]))
        # during control step j the path goes from q[j] to q[j + 1]: aim at its end, with the lead
        out[: self.n_control] = q[1:] + self._lead * ((q[1:] - q[:-1]) * rate)
        out[self.n_control :] = knots[-1]
        return out

    def run(self, sim: np.ndarray, knots: np.ndarray) -> tuple[np.ndarray, PrimitiveRun]:
        """Execute a joint path from ``sim``; return the end state and what the sensors read.

        Args:
            sim: the start state (not modified).
            knots: ``(k, 7)`` joint angles over the primitive's duration (see :meth:`control_targets`).
        """
        mj, m, d = self._mj, self.model, self.data
        self._set(sim)
        targets = self.control_targets(d.qpos[self._qadr], knots)
        n, substeps = len(targets), self.config.substeps
        readings = np.empty((n, m.nsensordata))
        ctrl, sensordata, step = d.ctrl, d.sensordata, mj.mj_step
        for j in range(n):  # per control step: set the targets, step, copy the sensors (no loops)
            ctrl[:] = targets[j]
            step(m, d, substeps)
            readings[j] = sensordata
        # the sensors of a step are computed before its integration: the last positions are
        # refreshed from the final state
        mj.mj_kinematics(m, d)
        tip, _, objects = self._sensed()
        readings[-1, self._tool] = tip
        tips = readings[:, self._tool]
        objs = np.stack([readings[:, s] for s in self._objects], axis=1)
        objs[-1, :, :2] = objects
        return self._get(), PrimitiveRun(tips, readings[:, self._touch].copy(), objs, targets)

    # ----------------------------------------------------------------- the environment's step
    def joint_knots(self, env: TableWorld, state: WorldState, primitive: np.ndarray) -> np.ndarray:
        """The primitive's joint path from ``state``, ``(n_steps, 7)``, through the arm's kinematics.

        The DMP path from the sensed tip, kept in the workspace box (its floor is the table), then
        the reach map's posture at each point (``tracking="map"``) or sequential DLS tracking from
        the sensed joints (``tracking="dls"``): the kinematic table's joint trajectory.
        """
        path = env.dmp._rollout_packed(state.tip, primitive)
        low = np.array([*env.workspace_xy_low, env.table_height])
        high = np.array([*env.workspace_xy_high, env.workspace_top])
        np.clip(path, low, high, out=path)
        if env.tracking == "map":
            return env.reach_map.joints_at(path)
        return env.arm.track(path, state.joints)

    def step(
        self, env: TableWorld, state: WorldState, primitive: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Run ``primitive`` (already clipped and noised) from ``state``, advancing it in place.

        Sets ``state.sim``, ``state.tip``, ``state.joints`` and ``state.objects`` (clipped to the
        play area) from the sensors. Returns the sensed tip path ``(n, 3)`` (one row per control
        step) and whether the tip touched the table at each step (within ``contact_margin``).
        """
        sim = self._start if state.sim is None else state.sim
        end, record = self.run(sim, self.joint_knots(env, state, primitive))
        tip, joints, objects = self._sensed()
        state.sim = end
        state.tip = tip
        state.joints = joints
        state.objects = np.clip(objects, env.play_low, env.play_high)
        self.last_run = record
        return record.tips, record.tips[:, 2] <= env.table_height + env.contact_margin

    def prepare(self, state: WorldState) -> None:
        """Make a reset :class:`WorldState` the physics reset state (its tip, joints, objects)."""
        state.sim = self.start_state()
        tip, joints, objects = self.sense(state.sim)
        state.tip, state.joints, state.objects = tip, joints, objects
        state.episode_objects = objects.copy()


# --------------------------------------------------------------------- teachers validated in physics
def _replay(env: TableWorld, policy: np.ndarray, subspace: str) -> np.ndarray | None:
    """The ``subspace`` outcome that ``policy`` reaches in physics from a fresh reset, if any."""
    _, history = env.run(policy)
    return history[-1].get(subspace)


def physics_policy_demonstrations(
    env: TableWorld, subspace: str, n: int, seed: int, tries_per_demo: int = 3
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Up to ``n`` (policy, outcome reached in physics) pairs for uniform goals of ``subspace``.

    The kinematic solver (``env.solver``) proposes its verified policies goal after goal (one
    stream from ``default_rng(seed)``); each is replayed in physics from a fresh reset and kept,
    with the outcome it reaches there, when it reaches the subspace at all. At most
    ``tries_per_demo · n + 10`` proposals are tried.
    """
    rng = np.random.default_rng(seed)
    out: list[tuple[np.ndarray, np.ndarray]] = []
    for _ in range(tries_per_demo * n + 10):
        if len(out) >= n:
            break
        proposal = env.solver.policy_solutions(subspace, 1, rng)
        if not proposal:
            break
        policy = proposal[0][0]
        reached = _replay(env, policy, subspace)
        if reached is not None:
            out.append((policy, reached))
    return out


def physics_procedure_demonstrations(
    env: TableWorld, subspace: str, n: int, seed: int, tries_per_demo: int = 3
) -> list[tuple[tuple, np.ndarray]]:
    """Up to ``n`` (procedure, outcome reached in physics) pairs for uniform goals of ``subspace``.

    The kinematic solver proposes procedures (two (subspace, goal) parts); each part is solved by
    the solver from a fresh reset, the two policies run one after the other in physics, and the
    procedure is kept with the outcome reached there when it reaches the subspace.
    """
    rng = np.random.default_rng(seed)
    out: list[tuple[tuple, np.ndarray]] = []
    for _ in range(tries_per_demo * n + 10):
        if len(out) >= n:
            break
        proposal = env.solver.procedure_solutions(subspace, 1, rng)
        if not proposal:
            break
        procedure = proposal[0][0]
        parts = [env.solver.solve(name, goal) for name, goal in procedure]
        if any(part is None for part in parts):
            continue
        reached = _replay(env, np.vstack([part[0] for part in parts]), subspace)
        if reached is not None:
            out.append((procedure, reached))
    return out
