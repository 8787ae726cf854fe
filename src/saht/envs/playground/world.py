"""``playground``: CHIME's 2-D mobile-robot world (docs/algorithms.md §7, paper Fig. 3).

A round robot drives in the arena [−1, 1]² (walls all around, plus an inner wall from (0, −0.5)
to (0, 0.5), 0.05 thick) and can push two round objects onto two spots. A primitive policy
π_θ = (w_r, w_t) ∈ [−1, 1]² rotates the robot in place by w_r·π/2, then drives it w_t·0.3
along its heading (backwards when w_t < 0) in a fixed duration: one primitive moves the robot at
most 0.3. The physics is pymunk's, seen from above (no gravity): the robot is velocity-controlled,
so walls stop it and it pushes objects; floor friction is emulated, as in pymunk's tank example,
by a velocity-only pivot joint of limited force between each object and the static body.

Outcome subspaces Ω_i (in this order), measured after each policy prefix since
:meth:`Playground.begin_episode`:

* ``robot`` (x, y): the robot's position (always present);
* ``object1``, ``object2`` (x, y): the object's position, present only if it is more than
  ``move_threshold`` away from where it was when the episode began;
* ``reward`` (v,): the fraction of spots covered by an object (an object's centre within a spot's
  radius), present only if it differs from its value at the episode's start or is nonzero;
* with ``distractors=True`` (``--env-config distractors``), two more (x, y) subspaces the robot
  cannot influence (markers, not bodies: the robot drives through them): ``moving_distractor``
  takes a Gaussian random step every primitive (from the environment's generator, reseeded by
  ``reset(seed)``), ``still_distractor`` never moves; each is present once more than
  ``move_threshold`` from where it was at the episode's start (``still_distractor`` never is).

True dependencies (:attr:`Playground.dependencies`): robot → wheels, object1 → robot, object2 →
robot, reward → object1 and object2; the distractors depend on nothing.

Geometry (*ours*; module constants below, start positions are constructor parameters): the robot
starts at (−0.5, 0) facing +x (towards the inner wall); object 1 starts near it on the same side at
(−0.3, 0.2); object 2 starts behind the inner wall at (0.5, −0.3); spot 1 is at (−0.6, −0.4) on the
robot's side and spot 2 at (0.5, 0.4) on the far side, both at least 0.3 from every wall so the
robot can get behind an object and push it onto them from any direction.

Teachers (*ours*, docs/algorithms.md §4): the world's solver (:mod:`saht.envs.playground.solver`) demonstrates
robot moves, pushes and spot coverings within the learners' n_max (``max_policy_length``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pymunk
from pymunk._chipmunk import ffi as _ffi
from pymunk._chipmunk import lib as _lib  # pymunk's C calls, without its Python wrappers (hot loop)

from saht.envs.base import Environment, Outcomes
from saht.envs.playground import geometry
from saht.envs.playground.geometry import (
    ARENA_HALF_WIDTH,
    INNER_WALL,
    MAX_ROTATION,
    MAX_TRANSLATION,
    OBJECT_RADIUS,
    PRIMITIVE_DURATION,
    ROBOT_RADIUS,
    SPOT_RADIUS,
    WALL_THICKNESS,
    circle_waypoints,
    drive_policy,
    wrap_angle,
)
from saht.envs.playground import starts
from saht.envs.playground.arguments import integer as _integer
from saht.envs.playground.arguments import nonnegative as _nonnegative
from saht.envs.playground.arguments import number as _number
from saht.envs.playground.arguments import pair as _pair
from saht.envs.playground.arguments import positive as _positive
from saht.envs.playground.solver import PlaygroundSolver, Procedure
from saht.core.seeding import derive_seed
from saht.core.spaces import Box

__all__ = ["Playground"]

_ROBOT_FRICTION = 1.0  # contact friction = product of the two shapes' coefficients
_OBJECT_FRICTION = 0.5
_WALL_FRICTION = 0.0  # robot and objects slide along walls
_SETTLE_STEPS = 2  # extra physics steps at rest resolving the last overlaps of a primitive
_OVERLAP_CORRECTION = 0.8  # fraction of an overlap pymunk corrects per step
_TOLERANCE = 1e-3  # start positions may overlap walls or bodies this much (resting contact)
_DISTRACTOR_STARTS = {"moving_distractor": (0.5, -0.75), "still_distractor": (-0.75, 0.75)}
_DISTRACTOR_LIMIT = 0.95  # the moving distractor stays inside the arena
_CONTEXT_NAMES = ("robot_x", "robot_y", "heading_cos", "heading_sin", "object1_x", "object1_y")
_CONTEXT_NAMES += ("object2_x", "object2_y")


class Playground(Environment):
    """CHIME's playground: Π = wheels (w_r, w_t), Ω = robot, object1, object2, reward.

    Args:
        reset_every: the learner resets the world every this many episodes (10, as in CHIME's code).
        noise: standard deviation of Gaussian motor noise added to (w_r, w_t) before clipping to
            [−1, 1], drawn from the environment's generator (reseeded by ``reset(seed)``).
        n_test_goals: size of each position test set (``robot``, ``robot-behind-obstacle``,
            ``object1``).
        n_reward_goals: size of the ``reward`` test set (alternately v = 0.5 and v = 1.0), each
            goal from its own initial configuration (:meth:`reset_for_test`).
        test_set_seed: seed of the test sets (fixed, independent of the run's seed).
        robot_start: the robot's start position (x, y).
        robot_start_heading: the robot's start heading (radians, 0 = facing +x).
        object1_start, object2_start: the objects' start positions.
        spots: centres of the spots, ((x1, y1), (x2, y2), ...).
        physics_steps: pymunk steps per primitive (dt = PRIMITIVE_DURATION / physics_steps).
        robot_mass, object_mass: masses (the robot pushes the lighter objects).
        floor_friction: the objects' floor-friction deceleration (force / mass): an object stops
            within one step once nothing pushes it.
        move_threshold: an object counts as moved (its outcome present) once this far from where
            it was at the episode's start.
        max_policy_length: n_max, the longest complex policy learners draw here unless told
            otherwise (1, as before teachers existed), and the teachers' budget: a policy
            demonstration has at most this many primitives, and so has each part of a procedure
            demonstration, so that every demonstration can be repeated by a learner with this n_max.
        teacher_tolerance: a teacher's solution is kept only if, run from the reset state, it
            reaches within this normalised distance of its goal (0.005: 0.014 in the arena's units).
        sensing_noise: standard deviation of Gaussian noise on every sensed position (the
            (x, y) outcomes and observables, clipped to the arena), drawn from the environment's
            generator; presence is decided on the true positions; the reward is exact.
        distractors: add ``moving_distractor`` and ``still_distractor`` (see the module).
        distractor_step: standard deviation of the moving distractor's step per primitive.
        start_regime: ``"reset"`` (every reset to the start positions, CHIME's) or ``"random"``
            (every reset to random places and heading; test starts from the test stream), see
            :mod:`saht.envs.playground.starts`.
        push_goals: add the test set ``object1-push`` (push object 1 by a displacement from its
            own start, the CHIME authors' relative goals).

    With ``noise`` or ``sensing_noise`` above 0 the world is not :attr:`deterministic` (the
    evaluation runs every attempt rather than reusing an outcome).

    The world's state is the bodies' positions and ``robot_heading`` (every primitive ends with
    all bodies at rest), plus pymunk's solver caches: ``reset`` rebuilds the space, so a reset and
    the same primitives give the same outcomes bit for bit.

    The world knows its own solutions (:attr:`solver`): it builds the policy and procedural
    teachers of SGIM-ACTS and SGIM-PB (:attr:`teacher_subspaces`, :meth:`policy_demonstrations`,
    :meth:`procedure_demonstrations`), within ``max_policy_length`` primitives.

    Attributes:
        context_space: the context (:meth:`context`): robot (x, y), heading (cos, sin), objects' (x, y).
        relative_outcome_spaces: robot, object1 and object2 in the robot's start frame
            (:meth:`relative_outcome`, for learners with ``context=relative``).
        robot_heading: the robot's current heading (radians, in [−π, π)); not an outcome, but
            a primitive's effect on ``robot`` depends on it.
        spot_radius, robot_radius, object_radius: the geometry constants of this module.
    """

    robot_radius = ROBOT_RADIUS
    object_radius = OBJECT_RADIUS
    spot_radius = SPOT_RADIUS
    deterministic = True  # reset rebuilds the pymunk space and reseeds: same primitives, same outcomes

    def __init__(
        self,
        reset_every: int = 10,
        noise: float = 0.0,
        n_test_goals: int = 50,
        n_reward_goals: int = 20,
        test_set_seed: int = 0,
        robot_start: tuple[float, float] = (-0.5, 0.0),
        robot_start_heading: float = 0.0,
        object1_start: tuple[float, float] = (-0.3, 0.2),
        object2_start: tuple[float, float] = (0.5, -0.3),
        spots: tuple[tuple[float, float], ...] = ((-0.6, -0.4), (0.5, 0.4)),
        physics_steps: int = 20,
        robot_mass: float = 20.0,
        object_mass: float = 1.0,
        floor_friction: float = 2.0,
        move_threshold: float = 0.01,
        max_policy_length: int = 1,
        teacher_tolerance: float = 0.005,
        sensing_noise: float = 0.0,
        distractors: bool = False,
        distractor_step: float = 0.1,
        start_regime: str = "reset",
        push_goals: bool = False,
    ) -> None:
        self.reset_every = _integer("reset_every", reset_every)
        self.n_test_goals = _integer("n_test_goals", n_test_goals)
        self.n_reward_goals = _integer("n_reward_goals", n_reward_goals)
        self.physics_steps = _integer("physics_steps", physics_steps)
        self.test_set_seed = _integer("test_set_seed", test_set_seed, low=-math.inf)
        self.noise = _nonnegative("noise", noise)
        self.robot_mass = _positive("robot_mass", robot_mass)
        self.object_mass = _positive("object_mass", object_mass)
        self.floor_friction = _positive("floor_friction", floor_friction)
        self.move_threshold = _positive("move_threshold", move_threshold)
        self.max_policy_length = _integer("max_policy_length", max_policy_length)
        if self.max_policy_length > 100:
            raise ValueError(f"max_policy_length must be at most 100, got {max_policy_length!r}")
        self.teacher_tolerance = _positive("teacher_tolerance", teacher_tolerance)
        self.sensing_noise = _nonnegative("sensing_noise", sensing_noise)
        if not isinstance(distractors, bool):
            raise ValueError(f"distractors must be true or false, got {distractors!r}")
        self.distractors = distractors
        if start_regime not in starts.START_REGIMES:
            raise ValueError(
                f"start_regime must be one of {', '.join(starts.START_REGIMES)}, got {start_regime!r}"
            )
        if not isinstance(push_goals, bool):
            raise ValueError(f"push_goals must be true or false, got {push_goals!r}")
        self.start_regime, self.push_goals = start_regime, push_goals
        self.demonstrations_from_reset = start_regime == "reset"  # teachers show from the fixed start
        self.distractor_step = _nonnegative("distractor_step", distractor_step)
        if self.noise or self.sensing_noise:
            self.deterministic = False
        self.robot_start_heading = _number(
            "robot_start_heading", robot_start_heading, -math.inf, strict=False
        )
        self.robot_start = self._free_start("robot_start", robot_start, ROBOT_RADIUS)
        self.object1_start = self._free_start("object1_start", object1_start, OBJECT_RADIUS)
        self.object2_start = self._free_start("object2_start", object2_start, OBJECT_RADIUS)
        self.spots = self._check_spots(spots)
        self._check_no_overlap()
        self.policy_space = Box("wheels", [-1.0, -1.0], [1.0, 1.0], ("w_r", "w_t"))
        self.outcome_spaces = {
            name: Box(name, [-1.0, -1.0], [1.0, 1.0], ("x", "y")) for name in ("robot", "object1", "object2")
        }
        self.outcome_spaces["reward"] = Box("reward", [0.0], [1.0], ("v",))
        self.dependencies = {
            "robot": ("wheels",),
            "object1": ("robot",),
            "object2": ("robot",),
            "reward": ("object1", "object2"),
        }
        self.context_space = Box("context", [-1.0] * 8, [1.0] * 8, _CONTEXT_NAMES)
        self.relative_outcome_spaces = {
            name: Box(name, [-2.0, -2.0], [2.0, 2.0], ("ahead", "left"))
            for name in ("robot", "object1", "object2")
        }
        for name in _DISTRACTOR_STARTS if distractors else ():
            self.outcome_spaces[name] = Box(name, [-1.0, -1.0], [1.0, 1.0], ("x", "y"))
            self.dependencies[name] = ()
        self._rng = np.random.default_rng()
        self._solver: PlaygroundSolver | None = None
        self.reset()

    # ----------------------------------------------------------------- validation
    def _free_start(self, name: str, value: Sequence[float], radius: float) -> tuple[float, float]:
        point = _pair(name, value)
        if not self.is_free(point, radius - _TOLERANCE):
            raise ValueError(f"{name} {point} puts a body of radius {radius} inside a wall")
        return point

    def _check_spots(self, spots: Sequence[Sequence[float]]) -> tuple[tuple[float, float], ...]:
        try:
            points = tuple(_pair("spots", s) for s in spots)
        except TypeError as err:
            raise ValueError(f"spots must be a sequence of (x, y) pairs, got {spots!r}") from err
        if not points:
            raise ValueError("spots must hold at least one (x, y) spot centre")
        for point in points:
            if not self.is_free(point, OBJECT_RADIUS):
                raise ValueError(f"spots: {point} is not a place an object can reach")
        return points

    def _check_no_overlap(self) -> None:
        bodies = {
            "robot_start": (self.robot_start, ROBOT_RADIUS),
            "object1_start": (self.object1_start, OBJECT_RADIUS),
            "object2_start": (self.object2_start, OBJECT_RADIUS),
        }
        names = list(bodies)
        for i, first in enumerate(names):
            for second in names[i + 1 :]:
                (p, r), (q, s) = bodies[first], bodies[second]
                if math.dist(p, q) < r + s - _TOLERANCE:
                    raise ValueError(f"{first} {p} and {second} {q} overlap")

    # ------------------------------------------------------------------- geometry
    def is_free(self, point: Sequence[float], radius: float = ROBOT_RADIUS, margin: float = 0.0) -> bool:
        """Whether a disc of ``radius`` centred at ``point`` fits between the walls (+ margin)."""
        return geometry.is_free(point, radius, margin)

    def segment_blocked(self, a: Sequence[float], b: Sequence[float], radius: float = ROBOT_RADIUS) -> bool:
        """Whether a disc of ``radius`` moving straight from ``a`` to ``b`` hits a wall.

        Purely geometric (no physics, objects ignored): the move is blocked when its end points
        leave the arena's free square or the segment passes within ``radius`` of the inner wall.
        """
        return geometry.segment_blocked(a, b, radius)

    # -------------------------------------------------------------------- physics
    def _build_space(self) -> None:
        """Build the pymunk world in its start state (a fresh space: exact, deterministic)."""
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.iterations = 10
        space.collision_slop = 1e-4
        dt = PRIMITIVE_DURATION / self.physics_steps
        space.collision_bias = (1.0 - _OVERLAP_CORRECTION) ** (1.0 / dt)
        self._add_walls(space)
        self._robot = pymunk.Body(self.robot_mass, math.inf)
        self._robot.position = self.robot_start
        if not hasattr(self, "_drive_callback"):  # one C callback per world, kept alive with it
            self._drive_callback = _ffi.callback("cpBodyVelocityFunc", self._drive)
        _lib.cpBodySetVelocityUpdateFunc(self._robot._body, self._drive_callback)
        robot_shape = pymunk.Circle(self._robot, ROBOT_RADIUS)
        robot_shape.friction = _ROBOT_FRICTION
        space.add(self._robot, robot_shape)
        self._objects = [self._add_object(space, p) for p in (self.object1_start, self.object2_start)]
        self._space = space
        self._command = (0.0, 0.0)
        self.robot_heading = wrap_angle(self.robot_start_heading)
        self._distractors = (
            {n: np.array(p) for n, p in _DISTRACTOR_STARTS.items()} if self.distractors else {}
        )

    @staticmethod
    def _add_walls(space: pymunk.Space) -> None:
        half, edge = WALL_THICKNESS / 2, ARENA_HALF_WIDTH + WALL_THICKNESS / 2
        corners = [(-edge, -edge), (edge, -edge), (edge, edge), (-edge, edge)]
        walls = [pymunk.Segment(space.static_body, corners[i - 1], corners[i], half) for i in range(4)]
        walls.append(pymunk.Segment(space.static_body, *INNER_WALL, half))
        for wall in walls:
            wall.friction = _WALL_FRICTION
        space.add(*walls)

    def _add_object(self, space: pymunk.Space, position: tuple[float, float]) -> pymunk.Body:
        body = pymunk.Body(self.object_mass, math.inf)
        body.position = position
        shape = pymunk.Circle(body, OBJECT_RADIUS)
        shape.friction = _OBJECT_FRICTION
        floor = pymunk.PivotJoint(space.static_body, body, (0.0, 0.0), (0.0, 0.0))
        floor.max_bias = 0.0  # velocity-only: Coulomb-like floor friction
        floor.max_force = self.object_mass * self.floor_friction
        space.add(body, shape, floor)
        return body

    def _drive(self, body, gravity, damping, dt) -> None:
        """Chipmunk velocity callback of the robot's body (a C pointer): the wheels hold the
        commanded velocity (contacts act after). Called straight from C rather than through
        pymunk's ``velocity_func`` (same effect, a fraction of the overhead)."""
        _lib.cpBodySetVelocity(body, self._command)

    def _simulate(self, wheels: np.ndarray) -> None:
        """Turn by w_r·π/2, drive w_t·MAX_TRANSLATION for PRIMITIVE_DURATION, stop and settle.

        The settle steps, with every body stopped, only push apart what still overlaps.
        """
        self.robot_heading = wrap_angle(self.robot_heading + float(wheels[0]) * MAX_ROTATION)
        speed = float(wheels[1]) * MAX_TRANSLATION / PRIMITIVE_DURATION
        self._command = (speed * math.cos(self.robot_heading), speed * math.sin(self.robot_heading))
        set_velocity, space_step, space = _lib.cpBodySetVelocity, _lib.cpSpaceStep, self._space._space
        bodies = [body._body for body in (self._robot, *self._objects)]
        set_velocity(bodies[0], self._command)
        dt = PRIMITIVE_DURATION / self.physics_steps
        # pymunk's Space.step only adds bookkeeping (post-step callbacks, deferred removals) that
        # this world never uses around cpSpaceStep
        for _ in range(self.physics_steps):
            space_step(space, dt)
        self._command = (0.0, 0.0)
        for step in range(_SETTLE_STEPS + 1):
            for body in bodies:
                set_velocity(body, (0.0, 0.0))
            if step < _SETTLE_STEPS:
                space_step(space, dt)

    # ----------------------------------------------------------- the contract
    def reset(self, seed: int | None = None) -> None:
        """Rebuild the world in its start state (and begin an episode); reseed the motor noise."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self._build_space()
        if self.start_regime == "random":
            drawn = seed if seed is not None else int(self._rng.integers(2**63))
            starts.place_randomly(self, np.random.default_rng(derive_seed(drawn % 2**63, "random start")))
        self.begin_episode()

    def reset_for_test(self, test_set: str, index: int, seed: int) -> None:
        """Start test goal ``index`` of ``test_set`` (the evaluation's reset): :meth:`reset`,
        then, for a ``reward`` goal, both objects moved to the goal's own initial places, drawn
        from the test stream (``test_set_seed`` and the goal's index, whatever the run), so that
        goals of one value are different situations. Each object starts on its own start's side
        of the inner wall, pushable (a robot's diameter from every wall), on no spot, clear of
        the robot and of the other object. An ``object1-push`` goal puts object 1 at its own start
        place. With ``start_regime="random"`` the robot (and objects not placed so) start at
        random places from the test stream (:mod:`~saht.envs.playground.starts`)."""
        if self.start_regime == "random":
            self._rng = np.random.default_rng(seed)
            self._build_space()
        else:
            self.reset(seed=seed)
        objects = None
        if test_set == "reward":
            rng = np.random.default_rng(derive_seed(self.test_set_seed % 2**63, "reward start", index))
            placed: list[tuple[tuple[float, float], float]] = [(self.robot_start, ROBOT_RADIUS)]
            objects = []
            for body, start in zip(self._objects, (self.object1_start, self.object2_start), strict=True):
                point = self._start_place(rng, start, placed)
                body.position = point
                placed.append((point, OBJECT_RADIUS))
                objects.append(point)
        elif test_set == starts.PUSH_SET:
            objects = [starts.push_start(self, index), self.object2_start]
            self._objects[0].position = objects[0]
        elif self.start_regime != "random":
            return
        if self.start_regime == "random":
            starts.place_randomly(self, starts.start_rng(self, "random start", test_set, index), objects)
        self.begin_episode()

    def _start_place(
        self, rng: np.random.Generator, start: tuple[float, float], placed: list
    ) -> tuple[float, float]:
        """A random initial place for an object (see :meth:`reset_for_test`)."""
        side = 1.0 if start[0] >= 0 else -1.0
        while True:
            point = tuple(float(v) for v in rng.uniform(-ARENA_HALF_WIDTH, ARENA_HALF_WIDTH, 2))
            clear = all(math.dist(point, p) >= r + OBJECT_RADIUS for p, r in placed)
            off_spots = all(math.dist(point, s) > SPOT_RADIUS + OBJECT_RADIUS for s in self.spots)
            pushable = self.is_free(point, OBJECT_RADIUS, 2 * ROBOT_RADIUS)
            if point[0] * side > 0 and clear and off_spots and pushable:
                return point

    def begin_episode(self) -> None:
        """Mark the episode's start: object and reward outcomes are measured from here."""
        self._episode_objects = [self._position(body) for body in self._objects]
        self._episode_reward = self._reward()
        self._episode_distractors = {n: p.copy() for n, p in self._distractors.items()}

    def execute(self, primitive: np.ndarray) -> Outcomes:
        """Run one primitive (w_r, w_t) from the current state; outcomes since the episode began."""
        wheels = self.policy_space.check(primitive, "primitive")
        if self.noise:
            wheels = wheels + self.noise * self._rng.standard_normal(2)
        self._simulate(np.clip(wheels, -1.0, 1.0))
        if self.distractors:
            step = self.distractor_step * self._rng.standard_normal(2)
            moving = self._distractors["moving_distractor"]
            self._distractors["moving_distractor"] = np.clip(
                moving + step, -_DISTRACTOR_LIMIT, _DISTRACTOR_LIMIT
            )
        return self._outcomes()

    def _outcomes(self) -> Outcomes:
        outcomes: Outcomes = {"robot": self._position(self._robot)}
        for k, body in enumerate(self._objects):
            position = self._position(body)
            if math.dist(position, self._episode_objects[k]) > self.move_threshold:
                outcomes[f"object{k + 1}"] = position
        reward = self._reward()
        if reward != self._episode_reward or reward > 0.0:
            outcomes["reward"] = np.array([reward])
        for name, position in self._distractors.items():
            if math.dist(position, self._episode_distractors[name]) > self.move_threshold:
                outcomes[name] = position.copy()
        return self._sensed(outcomes)

    def observe(self) -> Outcomes:
        """Current value of every observable (CHIME's planning root), all subspaces present."""
        state: Outcomes = {"robot": self._position(self._robot)}
        for k, body in enumerate(self._objects):
            state[f"object{k + 1}"] = self._position(body)
        state["reward"] = np.array([self._reward()])
        state.update((name, position.copy()) for name, position in self._distractors.items())
        return self._sensed(state)

    def context(self) -> np.ndarray:
        """The state an episode starts from (:attr:`context_space`, 8 numbers): the robot's
        (x, y), its heading as (cos, sin) (no jump at ±π), both objects' (x, y); exact (no
        sensing noise: reading it draws nothing)."""
        robot, (first, second) = self._position(self._robot), (self._position(b) for b in self._objects)
        heading = self.robot_heading
        return np.array([*robot, math.cos(heading), math.sin(heading), *first, *second])

    def relative_outcome(self, subspace: str, outcome: np.ndarray, context: np.ndarray) -> np.ndarray:
        """A position of ``subspace`` (robot, object1 or object2) in the robot's start frame of
        ``context``: (ahead, left) of where the robot stood, along and across its heading (the
        frame moves with the robot, so a move learnt from one start serves every start the
        walls and the obstacle leave it). Broadcasts ``(..., 2)`` against ``(..., 8)``; the
        :attr:`relative_outcome_spaces` box [−2, 2]² spans a displacement across the arena
        (a diagonal one turned by the heading may lie outside: the box only normalises)."""
        if subspace not in self.relative_outcome_spaces:
            raise KeyError(f"the playground's {subspace!r} has no relative form")
        outcome, context = np.asarray(outcome, dtype=float), np.asarray(context, dtype=float)
        dx, dy = outcome[..., 0] - context[..., 0], outcome[..., 1] - context[..., 1]
        cos, sin = context[..., 2], context[..., 3]
        return np.stack([cos * dx + sin * dy, cos * dy - sin * dx], axis=-1)

    def _sensed(self, values: Outcomes) -> Outcomes:
        """``values`` as sensed: each (x, y) position with Gaussian ``sensing_noise``, clipped
        to the arena (no change without sensing noise)."""
        if self.sensing_noise:
            for name, value in values.items():
                if name != "reward":
                    noisy = value + self.sensing_noise * self._rng.standard_normal(2)
                    values[name] = np.clip(noisy, -1.0, 1.0)
        return values

    @staticmethod
    def _position(body: pymunk.Body) -> np.ndarray:
        position = _lib.cpBodyGetPosition(body._body)  # body.position, without building a Vec2d
        return np.array([position.x, position.y])

    def _reward(self) -> float:
        """v: the fraction of spots with an object's centre within SPOT_RADIUS of their centre."""
        centres = [(p.x, p.y) for p in (_lib.cpBodyGetPosition(b._body) for b in self._objects)]
        covered = sum(any(math.dist(c, s) <= SPOT_RADIUS for c in centres) for s in self.spots)
        return covered / len(self.spots)

    # ------------------------------------------------------------------ test sets
    def test_goals(self) -> dict[str, np.ndarray]:
        """The fixed test sets (independent of the run's seed), docs/algorithms.md §8.

        * ``robot``: robot positions uniform over the whole free arena (both sides of the wall);
        * ``robot-behind-obstacle``: robot positions on the far side of the inner wall whose
          straight path from the start is blocked (all > 0.3 away: no single primitive reaches
          them; going around the wall does);
        * ``object1``: object-1 positions uniform on its start side, at least a robot's diameter
          from every wall so the robot can get behind the object to push it there;
        * ``reward``: v = 0.5 (one spot covered) and v = 1.0 (all covered), alternately, each
          from its own initial configuration (:meth:`reset_for_test`).
        """
        rng = np.random.default_rng(self.test_set_seed)
        start = np.array(self.robot_start)
        side = 1.0 if self.object1_start[0] >= 0 else -1.0
        far = -1.0 if self.robot_start[0] >= 0 else 1.0
        reward = np.where(np.arange(self.n_reward_goals) % 2 == 0, 0.5, 1.0)[:, None]
        return {
            "robot": self._sample(rng, ROBOT_RADIUS, 0.02, lambda p: True),
            "robot-behind-obstacle": self._sample(
                rng,
                ROBOT_RADIUS,
                0.02,
                lambda p: (
                    p[0] * far > 0
                    and math.dist(p, start) > MAX_TRANSLATION
                    and self.segment_blocked(start, p)
                ),
            ),
            "object1": self._sample(rng, OBJECT_RADIUS, 2 * ROBOT_RADIUS, lambda p: p[0] * side > 0),
            "reward": reward,
            **({starts.PUSH_SET: starts.push_goals(self)} if self.push_goals else {}),
        }

    def _sample(self, rng: np.random.Generator, radius: float, margin: float, accept) -> np.ndarray:
        """``n_test_goals`` points uniform in the free arena (for ``radius`` + ``margin``)."""
        goals: list[np.ndarray] = []
        while len(goals) < self.n_test_goals:
            point = rng.uniform(-ARENA_HALF_WIDTH, ARENA_HALF_WIDTH, 2)
            if self.is_free(point, radius, margin) and accept(point):
                goals.append(point)
        return np.array(goals)

    def test_set_subspace(self, test_set: str) -> str:
        """``robot-behind-obstacle`` goals live in subspace ``robot``; other sets in their own."""
        return {"robot-behind-obstacle": "robot", starts.PUSH_SET: "object1"}.get(test_set, test_set)

    # ----------------------------------------------------------------- teachers (docs/algorithms.md §4)
    @property
    def solver(self) -> PlaygroundSolver:
        """The world's own solver (the teachers' knowledge), simulating in a private noise-free copy."""
        if self._solver is None:
            sandbox = Playground(
                **{**self.get_config(), "noise": 0.0, "sensing_noise": 0.0, "start_regime": "reset"}
            )
            self._solver = PlaygroundSolver(sandbox, self.max_policy_length, self.teacher_tolerance)
        return self._solver

    def solver_policy(self, subspace: str, goal: np.ndarray, budget: int) -> np.ndarray | None:
        """The oracle's policy from the current state (:func:`~saht.envs.playground.starts.solver_policy`)."""
        return starts.solver_policy(self, subspace, goal, budget)

    @property
    def teacher_subspaces(self) -> dict[str, tuple[str, ...]]:
        """Subspaces for which the solver can demonstrate within ``max_policy_length`` primitives.

        With the default n_max = 1: policy teacher ``robot``; procedural teachers ``robot`` and
        ``object1`` (get behind it, push it). Longer budgets add ``object1``, ``object2`` and
        ``reward`` policy teachers and ``object2``, ``reward`` procedural ones
        (``docs/environments/playground.md``).
        """
        return self.solver.teacher_subspaces()

    def policy_demonstrations(self, subspace: str, n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """A policy teacher's demonstrations: up to ``n`` pairs (policy ``(k, 2)``, reached outcome).

        Goals are drawn uniformly in the subspace from ``numpy.random.default_rng(seed)`` only
        (implausible ones rejected); the solver's policy for a goal, at most
        ``max_policy_length`` primitives, is kept when, run from the reset state, it reaches
        within ``teacher_tolerance`` of the goal. Building them never touches this world's state.

        Raises:
            ValueError: a subspace without a policy teacher.
        """
        self._check_teacher("policy", subspace)
        return self.solver.policy_solutions(subspace, n, np.random.default_rng(seed))

    def procedure_demonstrations(
        self, subspace: str, n: int, seed: int
    ) -> list[tuple[Procedure, np.ndarray]]:
        """A procedural teacher's demonstrations: up to ``n`` pairs (procedure, reached outcome).

        A procedure is two parts (subspace name, outcome), each reachable with at most
        ``max_policy_length`` primitives from where it starts: ``robot``: (``robot`` at a via
        point, ``robot`` at the goal); ``object1``/``object2``: (``robot`` behind the object,
        the object at the goal); ``reward``: (``robot`` behind an object, the object on a spot),
        or (``object1`` on its spot, ``object2`` on its spot). Goals and choices come from
        ``numpy.random.default_rng(seed)`` only; the outcome is what running the solver's
        policies for the two parts, one after the other from the reset state, reached.

        Raises:
            ValueError: a subspace without a procedural teacher.
        """
        self._check_teacher("procedure", subspace)
        return self.solver.procedure_solutions(subspace, n, np.random.default_rng(seed))

    def _check_teacher(self, kind: str, subspace: str) -> None:
        valid = self.teacher_subspaces[kind]
        if subspace not in valid:
            raise ValueError(
                f"no {kind} teacher for subspace {subspace!r} with max_policy_length="
                f"{self.max_policy_length}; valid: {', '.join(valid) or 'none'}"
            )

    # ------------------------------------------------------------ scripted helpers
    def policy_to(self, target: Sequence[float]) -> np.ndarray:
        """A complex policy driving the robot straight from where it is to ``target`` (no planning)."""
        return drive_policy(self._position(self._robot), self.robot_heading, target)[0]

    def push_policy(self, index: int, target: Sequence[float], gap: float = 0.02) -> np.ndarray:
        """A scripted complex policy pushing object ``index`` (1 or 2) straight to ``target``.

        The robot circles the object at a safe distance to get behind it (opposite ``target``),
        then drives through it to ``target``. Walls are ignored: meant for tests and teachers in
        open space.
        """
        centre = self._position(self._objects[index - 1])
        push = np.asarray(target, dtype=float) - centre
        push /= max(float(np.hypot(*push)), 1e-12)
        contact = ROBOT_RADIUS + OBJECT_RADIUS
        waypoints = circle_waypoints(self._position(self._robot), centre, -push, contact + 0.05)
        waypoints += [centre - push * (contact + gap), np.asarray(target) - push * contact]
        position, heading = self._position(self._robot), self.robot_heading
        policies = []
        for point in waypoints:
            policy, heading = drive_policy(position, heading, point)
            policies.append(policy)
            position = point
        return np.concatenate(policies)
