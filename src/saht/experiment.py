"""Runs: a typed run configuration, the run directory and what a run writes (STYLE 10-11).

A run directory holds ``config.json`` (everything needed to rerun), ``test_goals.npz``,
``evaluation.csv`` (``episode, subspace, mean_error, mean_raw_error``), ``episodes.csv`` (one row
per episode), ``chosen_lengths.csv`` (the length of the policy chosen for every test goal at the
end, the paper's Fig. 7 measure), ``summary.json`` and ``figures/``.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import saht
from saht.callbacks import Callback, EvaluationCallback, ProgressCallback
from saht.checkpoint import latest_checkpoint, load_checkpoint, save_checkpoint
from saht.envs.checker import check_environment
from saht.envs.registry import env_spec, make, resolve_config
from saht.errors import CheckpointError, ConfigError
from saht.evaluation import EvaluationResult, Evaluator, save_test_goals
from saht.learners.base import Learner
from saht.learners.registry import learner_spec, make_learner, resolve_params
from saht.plugins import import_user_modules, resolve_import

__all__ = [
    "RunConfig",
    "run_experiment",
    "resume_experiment",
    "CheckpointCallback",
    "write_json",
    "run_name",
]

EVALUATION_COLUMNS = ("episode", "subspace", "mean_error", "mean_raw_error")
CHOSEN_LENGTH_COLUMNS = ("episode", "test_set", "subspace", "goal_index", "length")
EPISODE_COLUMNS = (
    "episode",
    "goal_subspace",
    "strategy",
    "policy_length",
    "procedure",
    "competence",
    "mode",
    "failed",
)


@dataclass
class RunConfig:
    """One run: environment × learner × seed, with a budget and an evaluation period.

    Attributes:
        env: registered environment name.
        env_config: named configuration (preset) of the environment; its default if None.
        env_params: environment parameters overriding the preset.
        learner: registered learner name.
        learner_params: learner parameters overriding its defaults.
        episodes: number of episodes.
        seed: the run's seed.
        eval_every: evaluation period in episodes.
        out: run directory; ``runs/ENV__LEARNER__SEED`` if None.
        checkpoint_every: save the full state every this many episodes (0: never); a multiple
            of the environment's ``reset_every``.
        imports: modules or ``.py`` files imported before the run is built (they register user
            environments or learners; see :mod:`saht.plugins`); files by absolute path.
    """

    env: str = "simple-arm"
    env_config: str | None = None
    env_params: dict[str, Any] = field(default_factory=dict)
    learner: str = "sagg-riac"
    learner_params: dict[str, Any] = field(default_factory=dict)
    episodes: int = 2000
    seed: int = 0
    eval_every: int = 500
    out: str | None = None
    checkpoint_every: int = 0
    imports: list[str] = field(default_factory=list)

    def validate(self) -> RunConfig:
        """Check every value up front; raise ConfigError naming the bad key."""
        for key in ("episodes", "seed", "eval_every", "checkpoint_every"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(f"{key} must be an integer, got {value!r}")
        if self.episodes < 1:
            raise ConfigError(f"episodes must be >= 1, got {self.episodes}")
        if self.seed < 0:
            raise ConfigError(f"seed must be >= 0, got {self.seed}")
        if self.eval_every < 1:
            raise ConfigError(f"eval_every must be >= 1, got {self.eval_every}")
        if self.checkpoint_every < 0:
            raise ConfigError(f"checkpoint_every must be >= 0, got {self.checkpoint_every}")
        if self.out is not None and not isinstance(self.out, str):
            raise ConfigError(f"out must be a path string, got {self.out!r}")
        for key in ("env_params", "learner_params"):
            if not isinstance(getattr(self, key), dict):
                raise ConfigError(f"{key} must be a mapping of parameter names to values")
        if not isinstance(self.imports, list) or not all(isinstance(n, str) for n in self.imports):
            raise ConfigError(f"imports must be a list of module names or .py files, got {self.imports!r}")
        self.imports = [resolve_import(name) for name in self.imports]
        import_user_modules(self.imports)
        env_spec(self.env)
        if self.env_config is not None and not isinstance(self.env_config, str):
            raise ConfigError(f"env_config must be a string, got {self.env_config!r}")
        resolve_config(self.env, self.env_config, **self.env_params)
        learner_spec(self.learner)
        resolve_params(self.learner, self.learner_params)
        return self

    @property
    def run_dir(self) -> Path:
        """The run directory."""
        return Path(self.out) if self.out else Path("runs") / run_name(self)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the fields."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RunConfig:
        """Build from a dict, rejecting unknown keys with the list of valid ones."""
        if not isinstance(data, dict):
            raise ConfigError("a run configuration must be a JSON object")
        valid = [f.name for f in dataclasses.fields(cls)]
        unknown = [k for k in data if k not in valid]
        if unknown:
            raise ConfigError(f"unknown run configuration key {unknown[0]!r}; valid: {', '.join(valid)}")
        return cls(**data)


def run_name(config: RunConfig) -> str:
    """``env__learner__seed`` (STYLE 11)."""
    return f"{config.env}__{config.learner}__{config.seed}"


def write_json(path: Path, data: Any) -> None:
    """Write JSON atomically (temporary file, fsync, rename)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as fh:
        json.dump(data, fh, indent=2, sort_keys=False, default=_json_default)
        fh.write("\n")
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple):
        return list(value)
    raise TypeError(f"cannot write {type(value).__name__} to JSON")


def _fmt(value: float) -> str:
    return "" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.8g}"


def full_config(config: RunConfig, env, learner: Learner) -> dict[str, Any]:
    """config.json: the run config plus the resolved environment and learner parameters."""
    return {
        "saht_version": saht.__version__,
        "run": config.to_dict(),
        "resolved": {
            "env": {"name": config.env, "params": env.get_config()},
            "learner": {"name": config.learner, "params": dataclasses.asdict(learner.params)},
        },
        "python_seed_note": "all randomness derives from numpy SeedSequence(run.seed)",
    }


def write_evaluation(path: Path, results: list[EvaluationResult]) -> None:
    """evaluation.csv: one row per (evaluation episode, test set)."""
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(EVALUATION_COLUMNS)
        for r in results:
            writer.writerow([r.episode, r.test_set, _fmt(r.mean_error), _fmt(r.mean_raw_error)])


def write_chosen_lengths(path: Path, episode: int, lengths: dict[str, np.ndarray], env) -> None:
    """chosen_lengths.csv: per test goal, the number of primitives of the policy the learner
    chooses for it without exploration noise (0: none reaches the subspace), at ``episode``."""
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(CHOSEN_LENGTH_COLUMNS)
        for name, values in lengths.items():
            subspace = env.test_set_subspace(name)
            writer.writerows([episode, name, subspace, i, int(n)] for i, n in enumerate(values))


def write_episodes(path: Path, learner: Learner) -> None:
    """episodes.csv: one row per episode (goal subspace, strategy, policy length, procedure...)."""
    log = learner.log
    subspaces = log.subspaces
    strategies = log.strategies
    procedures = log.procedures
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(EPISODE_COLUMNS)
        columns = zip(
            log.goal_subspace.data.tolist(),
            log.strategy.data.tolist(),
            log.policy_length.data.tolist(),
            log.procedure.data.tolist(),
            log.competence.data.tolist(),
            log.mode.data.tolist(),
            log.failed.data.tolist(),
            strict=True,
        )
        for episode, (sub, strat, length, proc, comp, mode, failed) in enumerate(columns):
            writer.writerow(
                [
                    episode,
                    subspaces[sub] if sub >= 0 else "",
                    strategies[strat],
                    length,
                    procedures[proc] if proc >= 0 else "",
                    _fmt(comp),
                    mode,
                    int(failed),
                ]
            )


def summarise(
    config: RunConfig, learner: Learner, results: list[EvaluationResult], wall: float, cpu: float
) -> dict[str, Any]:
    """summary.json: final error per test set, mean final error, speed and failures."""
    last = max(r.episode for r in results)
    final = {r.test_set: r.mean_error for r in results if r.episode == last}
    final_raw = {r.test_set: r.mean_raw_error for r in results if r.episode == last}
    return {
        "final_error": final,
        "final_raw_error": final_raw,
        "mean_final_error": float(np.mean(list(final.values()))),
        "episodes": learner.episode,
        "wall_seconds": wall,
        "cpu_seconds": cpu,
        "episodes_per_second": learner.episode / wall if wall > 0 else float("inf"),
        "failed_episodes": learner.failed_episodes,
        "env": config.env,
        "learner": config.learner,
        "seed": config.seed,
        "saht_version": saht.__version__,
    }


class CheckpointCallback(Callback):
    """Saves the run's full state every ``every`` episodes (learner, evaluation so far, timing)."""

    def __init__(self, every: int, run_dir: Path, evaluation: EvaluationCallback, clock: _Clock) -> None:
        super().__init__(every)
        self.directory = Path(run_dir) / "checkpoints"
        self.evaluation = evaluation
        self.clock = clock

    def _on_episode(self, learner: Learner) -> None:
        state = {
            "learner": learner.state(),
            "evaluation": [dataclasses.asdict(r) for r in self.evaluation.results],
            "clock": self.clock.elapsed(),
        }
        save_checkpoint(self.directory, learner.episode, state)


class _Clock:
    """Wall and CPU time of a run, carried over across resumes."""

    def __init__(self, wall: float = 0.0, cpu: float = 0.0) -> None:
        self.base_wall, self.base_cpu = wall, cpu
        self.wall0, self.cpu0 = time.perf_counter(), time.process_time()

    def elapsed(self) -> tuple[float, float]:
        return (
            self.base_wall + time.perf_counter() - self.wall0,
            self.base_cpu + time.process_time() - self.cpu0,
        )


def run_experiment(
    config: RunConfig, progress: bool = True, extra_callbacks: list[Callback] | None = None
) -> dict[str, Any]:
    """Run one learning experiment and write its run directory; return the summary.

    Raises:
        ConfigError: the configuration is invalid (checked before anything runs).
    """
    config.validate()
    out = config.run_dir
    (out / "figures").mkdir(parents=True, exist_ok=True)
    env, eval_env, learner = _build(config)
    write_json(out / "config.json", full_config(config, env, learner))
    return _learn(config, env, eval_env, learner, None, progress, extra_callbacks)


def resume_experiment(
    run_dir: Path, progress: bool = True, extra_callbacks: list[Callback] | None = None
) -> dict[str, Any]:
    """Continue a run from its newest checkpoint (or from scratch if it has none).

    The outputs equal those of an uninterrupted run with the same configuration.

    Raises:
        ConfigError: ``run_dir`` holds no readable config.json.
        CheckpointError: the newest checkpoint is corrupt or of another format version.
    """
    run_dir = Path(run_dir)
    try:
        saved = json.loads((run_dir / "config.json").read_text())
        config = RunConfig.from_dict({**saved["run"], "out": str(run_dir)})
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise ConfigError(f"{run_dir} is not a resumable run directory: {err}") from None
    config.validate()
    env, eval_env, learner = _build(config)
    checkpoint = latest_checkpoint(run_dir / "checkpoints")
    state = None
    if checkpoint is not None:
        _, state = load_checkpoint(checkpoint)
        try:
            learner.load_state(state["learner"])
        except (KeyError, ValueError, TypeError, IndexError) as err:
            raise CheckpointError(f"checkpoint {checkpoint} does not fit this run: {err}") from None
    return _learn(config, env, eval_env, learner, state, progress, extra_callbacks)


def _build(config: RunConfig):
    env = make(config.env, config.env_config, **config.env_params)
    check_environment(env)
    if config.checkpoint_every and config.checkpoint_every % env.reset_every:
        raise ConfigError(
            f"checkpoint_every={config.checkpoint_every} must be a multiple of the environment's "
            f"reset_every={env.reset_every}"
        )
    eval_env = make(config.env, config.env_config, **config.env_params)
    learner = make_learner(config.learner, env, config.seed, config.learner_params)
    if config.checkpoint_every:
        try:
            learner.state()  # fail up front, not at the first checkpoint
        except CheckpointError as err:
            raise ConfigError(f"checkpoint_every={config.checkpoint_every}: {err}") from None
    return env, eval_env, learner


def _learn(
    config: RunConfig,
    env,
    eval_env,
    learner: Learner,
    state: dict | None,
    progress: bool,
    extra_callbacks: list[Callback] | None,
) -> dict[str, Any]:
    out = config.run_dir
    (out / "figures").mkdir(parents=True, exist_ok=True)
    test_goals = env.test_goals()
    save_test_goals(out / "test_goals.npz", test_goals)
    eval_seed = int(np.random.SeedSequence([config.seed, 1]).generate_state(1)[0] % 2**31)
    evaluation = EvaluationCallback(Evaluator(eval_env, test_goals, eval_seed), config.eval_every)
    clock = _Clock()
    if state is not None:
        evaluation.results = [EvaluationResult(**r) for r in state["evaluation"]]
        clock = _Clock(*state["clock"])
    callbacks: list[Callback] = [evaluation, *(extra_callbacks or [])]
    if config.checkpoint_every:
        callbacks.append(CheckpointCallback(config.checkpoint_every, out, evaluation, clock))
    if progress:
        callbacks.append(ProgressCallback(config.episodes, description=run_name(config)))
    learner.learn(config.episodes, callbacks)
    wall, cpu = clock.elapsed()
    write_evaluation(out / "evaluation.csv", evaluation.results)
    write_episodes(out / "episodes.csv", learner)
    lengths = evaluation.evaluator.chosen_lengths(learner)
    write_chosen_lengths(out / "chosen_lengths.csv", learner.episode, lengths, env)
    extra_outputs = getattr(learner, "write_outputs", None)
    if extra_outputs is not None:  # e.g. CHIME's models.json
        extra_outputs(out)
    summary = summarise(config, learner, evaluation.results, wall, cpu)
    from saht.plots import write_run_figures

    write_run_figures(out, learner, evaluation.results)
    write_json(out / "summary.json", summary)
    return summary
