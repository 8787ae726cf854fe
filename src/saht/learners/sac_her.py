"""``sac-her``: goal-conditioned reinforcement learning, Stable-Baselines3's soft actor-critic
(SAC) with hindsight experience replay (HER), as a baseline beside the goal-exploration learners
(docs/sac-her.md). Needs the optional extra ``saht[rl]`` (PyTorch and Stable-Baselines3).

- One action is one primitive: the policy space is the world's primitive space, scaled to
  [-1, 1] per dimension.
- A goal is an outcome subspace and a target in it: the desired goal is the subspace's one-hot
  code followed by the normalised target (padded to the largest subspace's dimension); the
  achieved goal is the same code followed by the normalised outcome reached in that subspace
  (−1 where it has none).
- The observation is the world's observed state (``observe``, every subspace normalised and
  concatenated) where it has one, else the last outcome (−1 before the first primitive and for
  the subspaces it lacks).
- An episode runs up to ``max_policy_length`` primitives (the world's n_max unless set), and
  ends early when the goal is reached. Reward 0 when the normalised distance to the target
  (‖·‖/√dim, the evaluation's error) is at most ``success_tolerance``, −1 otherwise.
- HER relabels with the ``future`` strategy (``n_sampled_goal`` virtual goals per transition).
  Episode goals: a uniformly chosen subspace, a uniform target in it.
- Evaluation: a closed-loop attempt, the deterministic policy acting on the test goal, stopping
  when the goal is reached, within K primitives.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from saht.core.errors import CheckpointError, ConfigError, EnvironmentFailure
from saht.core.ranges import Range, check_ranges
from saht.envs.base import Environment, Outcomes
from saht.envs.checker import validate_outcomes
from saht.learners.base import Learner, LearnerParams, UniformGoals
from saht.learners.registry import LearnerSpec, capability_problem, register_learner
from saht.learners.strategies.base import FeatureSequence, Strategy

__all__ = ["SacHerParams", "GoalLayout", "SacHerLearner", "require_rl"]

INSTALL_HINT = 'pip install "saht[rl]"'
ABSENT = -1.0  # the value of a subspace with no outcome, in observations and achieved goals


@dataclass(frozen=True)
class SacHerParams:
    """``sac-her``'s hyper-parameters (Stable-Baselines3's SAC and HerReplayBuffer).

    Attributes:
        learning_rate: Adam's step size of the actor, the critics and the entropy coefficient.
        buffer_size: transitions the replay buffer holds (older episodes are overwritten).
        batch_size: transitions per gradient step.
        discount: γ, the discount of future rewards (SB3's ``gamma``; named apart from the
            loop's cost-of-length γ).
        tau: the soft update rate of the target critics.
        learning_starts: primitives of uniformly random actions before the policy acts and
            training starts.
        train_freq: primitives between two training phases.
        gradient_steps: gradient steps of each training phase.
        n_sampled_goal: HER's virtual goals per real transition (``future`` strategy).
        net_arch: hidden layer widths of the actor and of each critic, comma-separated.
        success_tolerance: normalised distance (‖·‖/√dim, as the evaluation's error) within
            which a goal counts as reached (reward 0, else −1; the episode ends).
    """

    learning_rate: float = 1e-3
    buffer_size: int = 100_000
    batch_size: int = 256
    discount: float = 0.95
    tau: float = 0.05
    learning_starts: int = 100
    train_freq: int = 1
    gradient_steps: int = 1
    n_sampled_goal: int = 4
    net_arch: str = "256,256"
    success_tolerance: float = 0.05

    RANGES: ClassVar[dict[str, Range]] = {
        "learning_rate": Range(0, 1, low_open=True),
        "buffer_size": Range(1, 10_000_000),
        "batch_size": Range(1, 100_000),
        "discount": Range(0, 1),
        "tau": Range(0, 1),
        "learning_starts": Range(1, 10_000_000),
        "train_freq": Range(1, 1_000_000),
        "gradient_steps": Range(1, 1000),
        "n_sampled_goal": Range(1, 100),
        "success_tolerance": Range(0, 1),
    }

    def __post_init__(self) -> None:
        check_ranges(self)
        self.layers()

    def layers(self) -> list[int]:
        """:attr:`net_arch` as a list of widths."""
        try:
            widths = [int(w) for w in str(self.net_arch).split(",")]
        except ValueError:
            widths = []
        if not widths or any(w < 1 or w > 4096 for w in widths):
            raise ValueError(f"net_arch must be comma-separated widths in 1..4096, got {self.net_arch!r}")
        return widths


def require_rl() -> tuple[Any, Any, Any]:
    """``(torch, stable_baselines3, gymnasium)``, or a ConfigError naming the extra to install."""
    try:
        import gymnasium
        import stable_baselines3
        import torch
    except ImportError as err:
        raise ConfigError(
            f"learner 'sac-her' needs PyTorch and Stable-Baselines3 ({err.name} is missing): {INSTALL_HINT}"
        ) from None
    return torch, stable_baselines3, gymnasium


class GoalLayout:
    """How goals and observations of ``env`` are laid out as vectors (see the module docstring)."""

    def __init__(self, env: Environment, observed: bool) -> None:
        self.spaces = dict(env.outcome_spaces)
        self.names = list(self.spaces)
        self.dims = [self.spaces[n].dim for n in self.names]
        self.width = max(self.dims)
        self.goal_size = len(self.names) + self.width
        self.observation_size = sum(self.dims)
        self.observed = observed
        mask = np.zeros((len(self.names), self.width))
        for i, dim in enumerate(self.dims):
            mask[i, :dim] = 1.0
        self.mask = mask

    def goal(self, subspace: str, point: np.ndarray | None) -> np.ndarray:
        """The one-hot code of ``subspace`` and the normalised ``point`` (None: absent)."""
        vector = np.full(self.goal_size, 0.0, dtype=np.float32)
        i = self.names.index(subspace)
        vector[i] = 1.0
        dim, start = self.dims[i], len(self.names)
        values = ABSENT if point is None else self.spaces[subspace].normalize(point)
        vector[start : start + dim] = values
        return vector

    def observation(self, outcomes: Outcomes) -> np.ndarray:
        """Every subspace's normalised value in ``outcomes`` (−1 where absent), concatenated."""
        parts = [
            self.spaces[n].normalize(outcomes[n]) if n in outcomes else np.full(self.spaces[n].dim, ABSENT)
            for n in self.names
        ]
        return np.concatenate(parts).astype(np.float32)

    def rewards(self, achieved: np.ndarray, desired: np.ndarray, tolerance: float) -> np.ndarray:
        """0 where ``achieved`` is within ``tolerance`` of ``desired`` in the same subspace, −1
        elsewhere (rows of goal vectors, or one)."""
        achieved, desired = np.atleast_2d(achieved), np.atleast_2d(desired)
        k = len(self.names)
        same = np.all(achieved[:, :k] == desired[:, :k], axis=1)
        mask = desired[:, :k] @ self.mask
        dims = np.maximum(mask.sum(axis=1), 1.0)
        diff = (achieved[:, k:] - desired[:, k:]) * mask
        distance = np.sqrt((diff * diff).sum(axis=1) / dims)
        return np.where(same & (distance <= tolerance), 0.0, -1.0).astype(np.float32)


def _goal_env(layout: GoalLayout, action_dim: int, tolerance: float, gymnasium):
    """A gymnasium goal environment of the layout's spaces: SB3 reads its spaces and HER calls
    its ``compute_reward``; saht's loop drives the world itself, never its ``step``."""
    spaces = gymnasium.spaces

    class GoalSpaces(gymnasium.Env):
        observation_space = spaces.Dict(
            {
                "observation": spaces.Box(-1.0, 2.0, (layout.observation_size,), np.float32),
                "achieved_goal": spaces.Box(-1.0, 2.0, (layout.goal_size,), np.float32),
                "desired_goal": spaces.Box(-1.0, 2.0, (layout.goal_size,), np.float32),
            }
        )
        action_space = spaces.Box(-1.0, 1.0, (action_dim,), np.float32)

        def reset(self, *, seed=None, options=None):
            raise NotImplementedError("sac-her's loop drives the world (saht.learners.sac_her)")

        def step(self, action):
            raise NotImplementedError("sac-her's loop drives the world (saht.learners.sac_her)")

        def compute_reward(self, achieved_goal, desired_goal, info):
            return layout.rewards(achieved_goal, desired_goal, tolerance)

    return GoalSpaces()


class GoalConditionedPolicy(Strategy):
    """The policy's episode toward the goal: built empty, run closed loop by the learner."""

    name = "sac"

    def build(self, subspace: str | None, goal: np.ndarray | None) -> FeatureSequence:
        """An empty sequence carrying the goal (the primitives are chosen while acting)."""
        dim = self.learner.env.policy_space.dim
        return FeatureSequence(np.zeros((0, dim)), info={"subspace": subspace, "goal": goal})


class SacHerLearner(Learner):
    """SAC with HER on a saht world (module docstring; docs/sac-her.md)."""

    def __init__(self, env: Environment, params: LearnerParams, seed: int, options: SacHerParams) -> None:
        torch, _, gymnasium = require_rl()
        super().__init__(
            env,
            [GoalConditionedPolicy()],
            lambda learner: UniformGoals(env.outcome_spaces, "sac"),
            params,
            seed,
            name="sac-her",
        )
        self.options = options
        self.layout = GoalLayout(env, capability_problem(env, "observe") is None)
        torch.set_num_threads(1)
        torch.manual_seed(self.seed)
        from stable_baselines3 import SAC, HerReplayBuffer
        from stable_baselines3.common.logger import Logger

        self.model = SAC(
            "MultiInputPolicy",
            _goal_env(self.layout, env.policy_space.dim, options.success_tolerance, gymnasium),
            learning_rate=options.learning_rate,
            buffer_size=options.buffer_size,
            learning_starts=0,
            batch_size=options.batch_size,
            tau=options.tau,
            gamma=options.discount,
            replay_buffer_class=HerReplayBuffer,
            replay_buffer_kwargs={
                "n_sampled_goal": options.n_sampled_goal,
                "goal_selection_strategy": "future",
            },
            policy_kwargs={"net_arch": options.layers()},
            seed=self.seed,
            device="cpu",
            verbose=0,
        )
        # SB3's configure() makes a directory /tmp/SB3-<time> even with no output: a logger of no
        # output and no folder keeps SB3's training values in memory only (the run writes its own).
        self.model.set_logger(Logger(folder=None, output_formats=[]))
        self.steps = 0
        self.complete_episodes = 0

    # -- vectors -------------------------------------------------------------------------------
    def _observation(self, env, outcomes: Outcomes, subspace: str, desired: np.ndarray) -> dict:
        layout = self.layout
        if layout.observed:
            try:
                state = env.observe()
            except Exception as err:
                raise EnvironmentFailure(f"observe() raised {type(err).__name__}: {err}") from err
        else:
            state = outcomes
        return {
            "observation": layout.observation(state),
            "achieved_goal": layout.goal(subspace, outcomes.get(subspace)),
            "desired_goal": desired,
        }

    def _primitive(self, action: np.ndarray) -> np.ndarray:
        space = self.env.policy_space
        return space.denormalize((np.clip(np.asarray(action, dtype=float), -1.0, 1.0) + 1.0) / 2.0)

    def _reached(self, observation: dict) -> bool:
        reward = self.layout.rewards(
            observation["achieved_goal"], observation["desired_goal"], self.options.success_tolerance
        )
        return bool(reward[0] == 0.0)

    # -- learning --------------------------------------------------------------------------------
    def execute_sequence(self, sequence: FeatureSequence) -> list[Outcomes]:
        """One episode toward the goal, primitive after primitive, each transition stored in the
        HER buffer and the networks trained every ``train_freq`` primitives."""
        self.execute(sequence.policy[:0])  # periodic reset + begin_episode
        subspace, goal = sequence.info["subspace"], sequence.info["goal"]
        desired = self.layout.goal(subspace, goal)
        executed: list[np.ndarray] = []
        prefix: list[Outcomes] = []
        try:
            observation = self._observation(self.env, {}, subspace, desired)
            for t in range(self.params.max_policy_length):
                action = self._action(observation)
                primitive = self._primitive(action)
                executed.append(primitive)
                outcomes = self._act(primitive)
                prefix.append(outcomes)
                after = self._observation(self.env, outcomes, subspace, desired)
                reached = self._reached(after)
                last = reached or t == self.params.max_policy_length - 1
                self._store(observation, after, action, reached, last)
                observation = after
                if reached:
                    break
        except EnvironmentFailure:
            if not self._episode_closed:  # the failed episode's transitions end here
                with warnings.catch_warnings():  # SB3 warns that it truncates: what is meant
                    warnings.simplefilter("ignore")
                    self.model.replay_buffer.truncate_last_trajectory()
                self._episode_closed = True
                self.complete_episodes += 1
            raise
        finally:
            sequence.policy = np.array(executed).reshape(len(executed), self.env.policy_space.dim)
        return prefix

    def _act(self, primitive: np.ndarray) -> Outcomes:
        try:
            return validate_outcomes(self.env, self.env.execute(primitive))
        except EnvironmentFailure:
            raise
        except Exception as err:
            raise EnvironmentFailure(f"the environment raised {type(err).__name__}: {err}") from err

    def _action(self, observation: dict) -> np.ndarray:
        """Uniform in [-1, 1] for the first ``learning_starts`` primitives, then SAC's
        stochastic policy."""
        if self.steps < self.options.learning_starts:
            return self.rng.uniform(-1.0, 1.0, self.env.policy_space.dim).astype(np.float32)
        action, _ = self.model.predict(observation, deterministic=False)
        return np.asarray(action, dtype=np.float32)

    def _store(self, before: dict, after: dict, action: np.ndarray, reached: bool, last: bool) -> None:
        """Add one transition (an episode cut by the horizon is marked truncated), then train
        when due (once a whole episode is stored: HER samples complete episodes)."""
        batch = {key: value[None] for key, value in before.items()}
        next_batch = {key: value[None] for key, value in after.items()}
        reward = np.array([0.0 if reached else -1.0], dtype=np.float32)
        infos = [{"TimeLimit.truncated": last and not reached}]
        self.model.replay_buffer.add(batch, next_batch, action[None], reward, np.array([last]), infos)
        self._episode_closed = last
        self.steps += 1
        self.model.num_timesteps = self.steps
        if last:
            self.complete_episodes += 1
        options = self.options
        if (
            self.complete_episodes
            and self.steps >= options.learning_starts
            and self.steps % options.train_freq == 0
        ):
            self.model.train(gradient_steps=options.gradient_steps, batch_size=options.batch_size)

    _episode_closed = True

    # -- evaluation ------------------------------------------------------------------------------
    def attempt(self, env, subspace: str, goal: np.ndarray) -> Outcomes:
        """The deterministic policy acting toward ``goal`` on the reset ``env`` until it is
        reached or K primitives are spent; the outcomes of the last primitive."""
        desired = self.layout.goal(subspace, np.asarray(goal, dtype=float))
        outcomes: Outcomes = {}
        observation = self._observation(env, outcomes, subspace, desired)
        for _ in range(self.evaluation_budget()):
            action, _ = self.model.predict(observation, deterministic=True)
            outcomes = env.execute(self._primitive(action))
            observation = self._observation(env, outcomes, subspace, desired)
            if self._reached(observation):
                break
        return outcomes

    def policy_for(self, subspace: str, goal) -> np.ndarray | None:
        """The primitives :meth:`attempt` runs from ``reset(seed=0)`` of a private copy of the
        world (built from its ``get_config``)."""
        point = self._goal(subspace, goal)
        env = type(self.env)(**self.env.get_config())
        ran: list[np.ndarray] = []

        class Recording:
            def execute(self, primitive):
                ran.append(np.asarray(primitive, dtype=float))
                return env.execute(primitive)

            def __getattr__(self, name):
                return getattr(env, name)

        env.reset(seed=0)
        env.begin_episode()
        self.attempt(Recording(), subspace, point)
        return np.array(ran)

    # -- checkpoints -----------------------------------------------------------------------------
    def state(self) -> dict:
        """Refused: SB3's networks, optimisers and HER buffer are not in saht's checkpoint format."""
        raise CheckpointError(
            "learner 'sac-her' cannot checkpoint: its Stable-Baselines3 networks, optimisers and HER "
            "replay buffer are not saved in saht's checkpoint format"
        )


def build_sac_her(env: Environment, params: LearnerParams, seed: int, options: SacHerParams) -> Learner:
    """``sac-her`` on ``env`` (ConfigError naming the extra when SB3 is absent)."""
    require_rl()
    return SacHerLearner(env, params, seed, options)


register_learner(
    LearnerSpec(
        "sac-her",
        build_sac_her,
        f"goal-conditioned RL: Stable-Baselines3 SAC with HER, a primitive per action (needs {INSTALL_HINT})",
        parameters=("max_policy_length",),
        options=SacHerParams,
    )
)
