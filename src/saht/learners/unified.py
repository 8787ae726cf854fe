"""``saht``: the unified SGIM-SAHT learner, SGIM-PB's procedures and CHIME's planning together.

The source paper names it as future work: "learning primitive policies and then planning
sequences of them, but also learning and optimizing directly these sequences thanks to the
procedure framework. The planning will bootstrap the learning while learning the sequence, and
not just the primitive, will result in more optimized policies and will reduce the planning
complexity." It is CHIME's episode loop (the dynamic hierarchy H of models M(Ω_i → O_j) created
from an empty set by correlation, with contexts and disabling; every primitive observed before
and after) with SGIM-PB's strategies and competence:

- goals and strategies come from interest maps: one over the outcome subspaces (the strategies
  that need no model) and one per model M of H (every strategy, planning through M), a map chosen
  with probability ∝ its mean interest (CHIME's model selection);
- strategies: random primitives, autonomous exploration of complex policies (recall and perturb
  the best stored prefix of any length, plans included), procedures that H suggests, planning
  through H, and the policy and procedural teachers where the environment has them;
- every executed plan is stored in episodic memory as the complex policy it ran, every prefix,
  so that recall and procedures can reuse and refine what planning found;
- competence is SGIM-PB's (the distance to the goal, weighed by γ^(n−1)), the same for every
  strategy, so that the maps compare them; interest is divided by the strategy's cost and by the
  mean policy length, where planning's length also counts the plans it built;
- an evaluation attempt recalls or plans, whichever the learner's own record says does better
  for goals of that subspace: the mean competence of its last planned episodes against that of
  its last autonomous (recall) ones.

Every choice the paper leaves open is a parameter, described in ``docs/saht.md``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from saht.core._numeric import norm as _norm
from saht.core.competence import competence as sgim_competence
from saht.core.files import write_atomic
from saht.envs.base import Environment, Outcomes
from saht.core.interest import InterestMap, Selection
from saht.learners.base import Learner, LearnerParams
from saht.learners.chime import ChimeLearner, ChimeParams, ModelGoals, ModelSelection
from saht.learners.configurations import INTEREST, POLICY_EXPLORATION
from saht.learners.registry import LearnerSpec, register_learner
from saht.learners.sgim import PROCEDURES, TEACHING
from saht.learners.models.restore import check_keys
from saht.learners.planning import Executor
from saht.learners.planning.macros import MacroLibrary
from saht.learners.planning.recall import predicted_distance, run_recalled
from saht.learners.progress import LearningProgress, goal_in_map
from saht.learners.unified_options import PLANNING_COLUMNS, PlanningWork, SahtParams, saht_params
from saht.learners.unified_social import absorb_demonstrations
from saht.core.procedures import ProcedureMemory
from saht.learners.strategies.base import FeatureSequence, Strategy
from saht.learners.strategies.hierarchical import HierarchyPlanning, SuggestedProcedureExploration
from saht.learners.strategies.planning import RandomPrimitiveExploration
from saht.learners.strategies.policy import AutonomousPolicyExploration
from saht.learners.strategies.teachers import PolicyTeacher, ProceduralTeacher

__all__ = ["SahtParams", "UnifiedGoals", "UnifiedLearner", "build_saht"]

#: The subspace map's index in selections (model maps have H's record index, ≥ 0).
SUBSPACE_MAP = -1


class UnifiedGoals(ModelGoals):
    """Goal source of ``saht``: the subspace map and one interest map per model M of H.

    The subspace map is SGIM-PB's map R over every outcome subspace with the strategies that need
    no model; the map of M(Ω_i → O_j) is over Ω_i with every strategy, planning through M. A map
    is chosen ∝ its mean interest plus ``model_floor`` (CHIME's model selection), then a goal and
    a strategy in it with the three selection modes.
    """

    def __init__(self, learner: UnifiedLearner) -> None:
        super().__init__(learner)
        names = [s.name for s in learner.goal_strategies() if not isinstance(s, HierarchyPlanning)]
        self.subspace_map = self._new_map(learner.env.outcome_spaces, names)

    def _new_map(self, spaces: dict, names: list[str]) -> InterestMap:
        learner = self.learner
        strategies = {s.name: s for s in learner.goal_strategies() if s.name in names}
        available = {sub: [n for n, s in strategies.items() if s.available_for(sub)] for sub in spaces}
        return InterestMap(
            spaces,
            names,
            costs={n: s.cost for n, s in strategies.items()},
            available=available,
            config=learner.params.interest_config(),
        )

    def map_for(self, index: int) -> InterestMap:
        """The interest map of model ``index`` (over its outcome space, every strategy)."""
        if index not in self.maps:
            learner = self.learner
            space = learner.observer.spaces[learner.hierarchy.records[index].spec.outcome]
            names = [s.name for s in learner.goal_strategies()]
            self.maps[index] = self._new_map({space.name: space}, names)
        return self.maps[index]

    def select(self, rng: np.random.Generator) -> Selection:
        """A map ∝ mean interest + floor (the subspace map first), then (goal, strategy) in it;
        with ``module_choice=progress``, a (module, strategy) by learning progress instead."""
        learner = self.learner
        if learner.unified.module_choice == "progress":
            return self._select_by_progress(rng)
        records = learner.hierarchy.records
        choices = [SUBSPACE_MAP] + [i for i, r in enumerate(records) if r.active]
        weights = np.array([self._map(i).mean_interest() for i in choices]) + learner.chime.model_floor
        pick = int(np.searchsorted(np.cumsum(weights), rng.random() * weights.sum(), side="right"))
        index = choices[min(pick, len(choices) - 1)]
        learner.current_model = None if index == SUBSPACE_MAP else records[index]
        chosen = self._map(index).select(rng)
        fields = {f.name: getattr(chosen, f.name) for f in dataclasses.fields(Selection)}
        return ModelSelection(**fields, model=index)

    def _map(self, index: int) -> InterestMap:
        return self.subspace_map if index == SUBSPACE_MAP else self.map_for(index)

    def modules(self) -> list[tuple[str, str]]:
        """Every (module, strategy) that may be chosen: (``space:Ω_i``, σ) for each outcome
        subspace and strategy that needs no model, (``model:i``, σ) for each active model of H
        and every strategy available on its outcome space."""
        learner = self.learner
        strategies = learner.goal_strategies()
        pairs = [
            (f"space:{sub}", s.name)
            for sub in learner.env.outcome_spaces
            for s in strategies
            if not isinstance(s, HierarchyPlanning) and s.available_for(sub)
        ]
        for i, record in enumerate(learner.hierarchy.records):
            if record.active:
                space = record.spec.outcome
                pairs += [(f"model:{i}", s.name) for s in strategies if s.available_for(space)]
        return pairs

    def _select_by_progress(self, rng: np.random.Generator) -> Selection:
        """A (module, strategy) ∝ |LP| ÷ cost or ε-random, then a goal in the module's map."""
        learner = self.learner
        costs = {s.name: s.cost for s in learner.goal_strategies()}
        module, strategy = learner.progress.choose(self.modules(), costs, rng)
        kind, name = module.split(":", 1)
        if kind == "space":
            index, subspace, learner.current_model = SUBSPACE_MAP, name, None
        else:
            index = int(name)
            learner.current_model = learner.hierarchy.records[index]
            subspace = learner.current_model.spec.outcome
        chosen = goal_in_map(self._map(index), subspace, strategy, rng)
        if learner.unified.goal_predictor and chosen.goal_normalized.size == 1:
            goal = learner.progress.goal_by_prediction(module, rng)
            if goal is not None:
                space = self._map(index).spaces[subspace]
                point = np.array([goal])
                chosen = Selection(subspace, strategy, space.denormalize(point), point, 1)
        fields = {f.name: getattr(chosen, f.name) for f in dataclasses.fields(Selection)}
        return ModelSelection(**fields, model=index)

    def update(self, selection: Selection, competence: float, policy_length: int) -> None:
        """Record the episode in its map (a planned episode's length includes its plans' cost)
        and, with ``module_choice=progress``, in its module's learning progress."""
        index = getattr(selection, "model", SUBSPACE_MAP)
        length = policy_length + self.learner.plan_effort_of_last_episode
        self._map(index).update(selection, competence, length)
        if self.learner.unified.module_choice == "progress":
            module = f"space:{selection.subspace}" if index == SUBSPACE_MAP else f"model:{index}"
            self.learner.progress.record(module, selection.strategy, competence, selection.goal_normalized)

    def interest_maps(self) -> dict[str, InterestMap]:
        """The subspace map (label ``"subspaces"``), then every model's map."""
        return {"subspaces": self.subspace_map, **super().interest_maps()}

    def state(self) -> dict:
        """The subspace map, every model's map (see :meth:`ModelGoals.state`) and the learning
        progress of every module."""
        progress = self.learner.progress.state()
        return {**super().state(), "subspaces": self.subspace_map.state(), "progress": progress}

    def load_state(self, state: object) -> None:
        """Restore :meth:`state` once H's records are restored."""
        state = check_keys(state, ("models", "maps", "subspaces", "progress"), "saht interest maps")
        super().load_state({"models": state["models"], "maps": state["maps"]})
        self.subspace_map.load_state(state["subspaces"])
        self.learner.progress.load_state(state["progress"])


class UnifiedLearner(ChimeLearner):
    """The unified SGIM-SAHT learner (see the module docstring).

    Args:
        env: the environment (it must implement ``observe``; teachers are used if it has them).
        params: the episode loop's parameters (``plan_budget``, ``planning_cost``,
            ``plan_effort``, ``eval_choice``, ``procedure_space`` are its own).
        seed: the run's seed.
        chime: CHIME's numbers (:class:`~saht.learners.chime.ChimeParams`; default: its defaults).
    """

    def __init__(
        self, env: Environment, params: LearnerParams | None = None, seed: int = 0, chime=None
    ) -> None:
        self.unified = saht_params(chime)
        window = 2 * (params or LearnerParams()).window
        self.progress = LearningProgress(window, self.unified.progress_epsilon)
        self.work = PlanningWork()
        self.absorbed: list[tuple[str, str]] = []
        self.procedures = ProcedureMemory(env.outcome_spaces)
        self.repair_tolerance = self.unified.repair_tolerance
        self.plan_effort_of_last_episode = 0
        self._competence_cache: dict[tuple[str, str], float] = {}
        self._competence_episode = -1
        strategies: list[Strategy] = [
            RandomPrimitiveExploration(),
            AutonomousPolicyExploration(),
            SuggestedProcedureExploration(),
            HierarchyPlanning(),
        ]
        teachers = getattr(env, "teacher_subspaces", None) or {}
        if teachers.get("policy"):
            strategies.append(PolicyTeacher())
        if teachers.get("procedure"):
            strategies.append(ProceduralTeacher())
        super().__init__(
            env, params, seed, self.unified, strategies=strategies, goals=UnifiedGoals, name="saht"
        )
        execution = self.chime.execution
        self.macros = (
            MacroLibrary(
                self.transitions,
                self.params.plan_budget,
                execution.context_tolerance,
                execution.goal_tolerance,
                self.chime.planner.max_iterations,
                primitive_only=self.unified.macro_actions == "primitive",
            )
            if self.unified.macro_actions != "off"
            else None
        )

    def goal_strategies(self) -> list[Strategy]:
        """Every strategy, in the order of the interest maps."""
        return list(self.strategies.values())

    def longest_policy(self) -> int:
        """A plan of ``plan_budget`` primitives or a procedure of two parts, whichever is longer."""
        return max(self.params.plan_budget, 2 * self.procedure_part_length())

    def procedure_part_length(self) -> int:
        """A procedure's part may recall a planned sequence of up to half the plan budget."""
        return max(self.params.max_policy_length, self.params.plan_budget // 2)

    def plan_budget(self) -> int:
        """Most primitives of one planned learning episode (``plan_budget``)."""
        return self.params.plan_budget

    # -- the episode ---------------------------------------------------------------------------
    def after_store(
        self, selection: Selection, sequence: FeatureSequence, prefix_outcomes: list[Outcomes]
    ) -> None:
        """The teachers' demonstrations for H (``teacher_transitions``), CHIME's model round,
        then the procedure memory and the planner's effort."""
        strategy = self.strategies[selection.strategy]
        if self.unified.teacher_transitions and getattr(strategy, "kind", None) in ("policy", "procedure"):
            key = (strategy.name, selection.subspace)
            if list(key) not in self.absorbed:
                self.absorbed.append(list(key))
                absorb_demonstrations(self, strategy, selection.subspace)
        super().after_store(selection, sequence, prefix_outcomes)
        if sequence.procedure is not None:
            self.procedures.add(sequence.procedure, prefix_outcomes[-1])
        plans = sequence.info.get("plans", ())
        self.plan_effort_of_last_episode = round(self.params.plan_effort * len(plans))

    def competence(self, selection: Selection, outcomes: Outcomes, length: int) -> float:
        """SGIM-PB's competence for every strategy: 1 − d·γ^(n−1), clipped at 0; with
        ``competence="chime"``, episodes of a model's map get CHIME's instead (the quality of
        that model around ω_g), those of the subspace map keep SGIM-PB's."""
        if self.params.competence == "chime" and getattr(selection, "model", SUBSPACE_MAP) >= 0:
            return ChimeLearner.competence(self, selection, outcomes, length)
        if self.unified.module_choice == "progress" and selection.subspace is not None:
            space = self.env.outcome_spaces.get(selection.subspace)
            if space is None:  # a model's goal in an observable that is not an outcome subspace
                return float("nan")
            return sgim_competence(space, selection.goal, outcomes.get(selection.subspace))  # γ-free
        return Learner.competence(self, selection, outcomes, length)

    def _run_closed_loop(self, strategy, sequence: FeatureSequence) -> None:
        """Reach the planned episode's goal (:meth:`reach_goal`) and record its planning work
        (with the macro-action searches that found no chain, which leave no plan)."""
        record = sequence.info["model"]
        executor = strategy.executor(
            self._act,
            self.observer.normalise(self._state),
            self.obstacles,
            self.rng,
            self.plan_budget(),
            self.params.exploration_noise,
        )
        searched = self.macros.unfound.copy() if self.macros is not None else np.zeros(2, dtype=np.int64)
        recalled, repaired = self.reach_goal(
            executor, record.spec.outcome, sequence.info["goal"], record, self.context_of(self.env)
        )
        sequence.info["plans"] = executor.plans
        unfound = self.macros.unfound - searched if self.macros is not None else searched
        self.work.add(self.episode, executor, recalled, repaired, unfound)

    # -- recall as the planner's first proposal ------------------------------------------------
    def recall_policy(
        self, subspace: str, goal: np.ndarray, budget: int, context: np.ndarray | None = None
    ) -> np.ndarray | None:
        """The best stored policy for ``goal`` of at most ``budget`` primitives (γ-weighted
        inverse look-up, conditioned on the start ``context`` when the memory keeps contexts),
        or None."""
        if subspace not in self.env.outcome_spaces or budget < 1:
            return None
        params = self.params
        return self.memory.best_policy(
            subspace, goal, params.gamma, params.candidates, max_length=budget, context=context
        )

    def reach_goal(
        self,
        executor: Executor,
        subspace: str,
        goal: np.ndarray,
        record=None,
        context: np.ndarray | None = None,
    ) -> tuple[int, bool]:
        """Reach ``goal`` (raw units of ``subspace``): recall first when ``recall`` says so (from
        the start ``context``, with contextual memory), closed loop with repair, else plan
        through H (with ``record``, or its best controller).

        Returns:
            (primitives run from the recalled policy, whether the planner took over after it).
        """
        unified = self.unified
        goal_n = self.observer.spaces[subspace].normalize(goal)
        policy = None
        if unified.recall != "off":
            policy = self.recall_policy(subspace, goal, executor.budget - executor.used, context)
        if policy is None or (
            unified.recall == "predicted"
            and not self._recall_wins(executor, subspace, goal_n, policy, record)
        ):
            executor.reach(subspace, goal_n, record)
            return 0, False
        outcome = run_recalled(executor, policy, unified.repair_tolerance, unified.repair)
        missed = _norm(executor.state[subspace] - goal_n) > executor.params.goal_tolerance
        can_plan = record is not None or bool(self.hierarchy.controllers(subspace))
        if unified.repair and missed and can_plan and not executor.exhausted:
            executor.reach(subspace, goal_n, record)
            return outcome.ran, True
        return outcome.ran, False

    def _recall_wins(
        self, executor: Executor, subspace: str, goal_n: np.ndarray, policy: np.ndarray, record
    ) -> bool:
        """Whether the recalled policy is predicted to do as well as a plan: H's forward models
        predict where it ends from the current state; the planner's own estimate of its plan is
        0 when the plan reaches the goal, else its last waypoint's distance, and at least what
        its recent planned episodes in Ω_i missed by (:meth:`_planned_miss`). Recall wins when
        its prediction is within ``repair_tolerance`` of the plan's estimate (repair covers the
        rest); it wins without a controller, and loses when H predicts nothing of Ω_i."""
        controllers = [record] if record is not None else self.hierarchy.controllers(subspace)
        if not controllers:
            return True
        primitives = self.env.policy_space.normalize(policy)
        recalled = predicted_distance(self.hierarchy, executor.state, primitives, subspace, goal_n)
        if not np.isfinite(recalled):
            return False
        plan = self.planner.plan(
            controllers[0].model,
            executor.state[subspace],
            goal_n,
            executor.rng,
            executor.obstacle_map(subspace),
        )
        executor.plans.append(plan)
        estimate = 0.0 if plan.success else _norm(plan.waypoints[-1] - goal_n)
        planned = max(estimate, self._planned_miss(subspace))
        return recalled <= planned + self.unified.repair_tolerance

    def _planned_miss(self, subspace: str) -> float:
        """How far the planner's recent episodes in Ω_i ended from their goals (normalised
        distance, from their mean γ-free competence 1 − d/√dim; 0 without such a record, or
        when competence carries γ): the planner's estimate calibrated by its own record, since
        a tree through H believes it reaches goals its execution often misses."""
        if self.unified.module_choice != "progress" or subspace not in self.env.outcome_spaces:
            return 0.0
        competence = self.strategy_competence(subspace, "planning")
        if np.isnan(competence):
            return 0.0
        return (1.0 - competence) * float(np.sqrt(self.env.outcome_spaces[subspace].dim))

    # -- evaluation ----------------------------------------------------------------------------
    def _reach_in_attempt(self, executor: Executor, subspace: str, goal: np.ndarray) -> None:
        """Recall or plan, whichever the learner's own record says does better in this subspace.

        ``eval_choice="competence"``: plan when the mean competence of the last planned episodes
        with goals in ``subspace`` exceeds that of the last autonomous ones (recall of the best
        stored policy, perturbed), else replay the best recalled policy; with no autonomous
        episode yet it plans, with no planned one it recalls. ``"plan"``: CHIME's attempt;
        ``"recall"``: SGIM-PB's. ``"predicted"``: per goal, recall when H predicts the recalled
        policy does as well as a plan from the current context, closed loop with repair, else
        plan (:meth:`reach_goal`). When nothing ran, the best known policy is replayed.
        """
        choice = self.params.eval_choice
        if choice == "predicted":
            self.reach_goal(executor, subspace, goal, context=self.attempt_context)
            return
        if choice == "competence":
            plan, recall = (self.strategy_competence(subspace, s) for s in ("planning", "autonomous"))
            choice = "plan" if np.isnan(recall) or plan > recall else "recall"
        if choice == "plan":
            self.planning.run(executor, subspace, goal)
            return
        params = self.params
        policy = self.memory.best_policy(
            subspace, goal, params.gamma, params.candidates, self.eval_budget, self.attempt_context
        )
        for primitive in (policy if policy is not None else [])[: executor.budget]:
            executor.run_primitive(primitive)

    def strategy_competence(self, subspace: str, strategy: str) -> float:
        """Mean competence of the last ``5·window`` episodes of ``strategy`` with goals in
        ``subspace`` (NaN if there is none); cached until the next episode."""
        if self._competence_episode != self.episode:
            self._competence_cache, self._competence_episode = {}, self.episode
        key = (subspace, strategy)
        if key not in self._competence_cache:
            log = self.log
            mask = log.goal_subspace.data == log.subspaces.index(subspace)
            mask &= log.strategy.data == log.strategies.index(strategy)
            recent = log.competence.data[mask][-5 * self.params.window :]
            self._competence_cache[key] = float(np.mean(recent)) if len(recent) else float("nan")
        return self._competence_cache[key]

    # -- checkpoints and outputs ---------------------------------------------------------------
    def state(self) -> dict:
        """CHIME's state plus the procedure memory, the planning work of every planned episode
        and the teachers whose demonstrations H has (with the model pairs they suggest)."""
        unified = {
            "work": self.work.state(),
            "absorbed": [list(k) for k in self.absorbed],
            "suggested": sorted([list(p) for p in self.hierarchy.suggested]),
        }
        return {**super().state(), "procedures": self.procedures.state(), "unified": unified}

    def load_state(self, state: dict) -> None:
        """Restore :meth:`state`."""
        super().load_state(state)
        for key in ("procedures", "unified"):
            if not isinstance(state, dict) or key not in state:
                raise KeyError(f"saht state: missing key {key!r}")
        self.procedures.load_state(state["procedures"])
        unified = check_keys(state["unified"], ("work", "absorbed", "suggested"), "saht state.unified")
        self.work.load_state(unified["work"])
        self.absorbed = [[str(a), str(b)] for a, b in unified["absorbed"]]
        self.hierarchy.suggested = {(str(a), str(b)) for a, b in unified["suggested"]}
        self.plan_effort_of_last_episode = 0

    def write_outputs(self, run_dir) -> None:
        """CHIME's ``models.json`` and ``planning.csv``: per planned learning episode, plans
        built, tree nodes expanded, model queries, primitives recalled, repaired (0/1), macro
        edges."""
        super().write_outputs(run_dir)
        lines = [",".join(PLANNING_COLUMNS)] + [",".join(map(str, row)) for row in self.work.rows()]
        text = "\n".join(lines) + "\n"
        write_atomic(Path(run_dir) / "planning.csv", lambda fh: fh.write(text))

    def summary_extra(self) -> dict:
        """What ``summary.json`` adds for ``saht``: the process milliseconds of planning per
        planned goal in each fifth of the episodes (a timing, like the run's wall time)."""
        fifths = self.work.seconds_by_fifth(self.episode)
        return {"planning_milliseconds_by_fifth": [round(1000 * s, 3) if s == s else None for s in fifths]}


def build_saht(
    env: Environment, params: LearnerParams, seed: int, chime: ChimeParams | None = None
) -> Learner:
    """``saht``: the unified SGIM-SAHT learner (``chime``: its models' and planner's numbers
    and its own switches, :class:`SahtParams`)."""
    return UnifiedLearner(env, params, seed, chime)


UNIFIED = (
    "plan_budget",
    "planning_cost",
    "plan_effort",
    "eval_choice",
    "procedure_space",
    "priors",
    "competence",
)

register_learner(
    LearnerSpec(
        "saht",
        build_saht,
        "unified SGIM-SAHT: CHIME's dynamic models and planning with SGIM-PB's procedures, recall of "
        "complex policies and teachers, chosen by interest",
        defaults={"gamma": 1.2, "divide_by_length": True, "eval_choice": "predicted"},
        parameters=tuple(dict.fromkeys(POLICY_EXPLORATION + INTEREST + PROCEDURES + TEACHING + UNIFIED)),
        requires=("observe",),
        options=SahtParams,
    )
)
