"""The episode step's fast paths (the arm's batched executor, the fused look-up, the callbacks
called only when due) give the bits of the plain reference path (``Learner.fast = False``)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import saht
from saht.core.memory import EpisodicMemory
from saht.core.spaces import Box
from saht.learners import make_learner
from saht.learners.base import Callback, Learner
from saht.runs.config import RunConfig
from saht.runs.experiment import run_experiment

#: The run outputs that hold timings (left out of the comparison).
_TIMING = ("seconds", "time", "clock", "per_second", "created", "saved_at", "content_sha256", "out")


def _strip(value):
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if not any(t in k for t in _TIMING)}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def _outputs(directory) -> dict[str, object]:
    files = {}
    for path in sorted(p for p in directory.rglob("*") if p.is_file() and p.name != ".lock"):
        data = path.read_bytes()
        files[str(path.relative_to(directory))] = _strip(json.loads(data)) if path.suffix == ".json" else data
    return files


def _run(tmp_path, name: str, fast: bool, monkeypatch, **values) -> dict[str, object]:
    monkeypatch.setattr(Learner, "fast", fast)
    out = tmp_path / f"{name}-{fast}"
    config = RunConfig(**{"eval_every": 50, "seed": 3, **values, "out": str(out)})
    run_experiment(config, progress=False)
    return _outputs(out)


_ARM50 = dict(env="simple-arm", env_config="high_dimensional")
CASES = [
    ("arm-sagg-riac", dict(**_ARM50, learner="sagg-riac", episodes=300)),
    ("arm-random-goal", dict(**_ARM50, learner="random-goal", episodes=300)),
    ("arm-random", dict(env="simple-arm", learner="random", episodes=200)),
    ("arm-sgim-acts", dict(env="simple-arm", learner="sgim-acts", episodes=80)),
    (
        "arm-long-policies",
        dict(env="simple-arm", learner="sagg-riac", episodes=200, learner_params={"max_policy_length": 3}),
    ),
    ("yumi-sgim-pb", dict(env="yumi-table", learner="sgim-pb", episodes=60)),
    ("playground-sagg-riac", dict(env="playground", learner="sagg-riac", episodes=100)),
    (
        "playground-context",
        dict(env="playground", learner="sagg-riac", episodes=100, learner_params={"context": "start"}),
    ),
]


#: Cases of more than a few seconds (their teachers solve their demonstrations first).
SLOW = {"yumi-sgim-pb", "arm-sgim-acts"}


@pytest.mark.parametrize(
    ("name", "values"),
    [pytest.param(*case, id=case[0], marks=[pytest.mark.slow] if case[0] in SLOW else []) for case in CASES],
)
def test_fast_and_reference_paths_write_the_same_run(tmp_path, monkeypatch, name, values):
    fast = _run(tmp_path, name, True, monkeypatch, **values)
    reference = _run(tmp_path, name, False, monkeypatch, **values)
    assert fast.keys() == reference.keys()
    different = [key for key in fast if fast[key] != reference[key]]
    assert not different


def test_the_batched_arm_fails_an_episode_as_one_by_one(monkeypatch):
    """A NaN posture: the batched executor's outcome is refused with the same message."""
    failures = {}
    for fast in (True, False):
        monkeypatch.setattr(Learner, "fast", fast)
        learner = make_learner("random", saht.make("simple-arm"), seed=0)
        learner.learn(5)
        with pytest.raises(saht.EnvironmentFailure) as err:
            learner.execute(np.full((1, 7), np.nan))
        failures[fast] = str(err.value)
    assert failures[True] == failures[False] and "NaN" in failures[True]


def test_a_subclass_that_overrides_execute_is_called_primitive_by_primitive():
    class Counting(saht.envs.SimpleArm):
        calls = 0

        def execute(self, primitive):
            Counting.calls += 1
            return super().execute(primitive)

    learner = make_learner("random", Counting(), seed=0)
    learner.learn(10)
    assert Counting.calls == learner.primitives


def test_nearest_with_mean_is_nearest_then_the_mean():
    space = Box("o", [-1.0, 0.0, 2.0], [1.0, 3.0, 5.0])
    memory = EpisodicMemory(Box("p", [0.0], [1.0]), {"o": space}, 1)
    rng = np.random.default_rng(0)
    for _ in range(1, 700):
        memory.add(rng.random((1, 1)), [{"o": space.sample(rng)}])
        goal = space.sample(rng) * 1.3
        for k, n_mean in ((1, 1), (5, 5), (10, 5), (40, 33), (150, 150)):
            dist, idx = memory.nearest("o", goal, k)
            got_dist, got_idx, mean = memory.nearest_with_mean("o", goal, k, n_mean)
            near = dist[:n_mean]
            assert got_dist.tobytes() == dist.tobytes() and np.array_equal(got_idx, idx)
            assert mean == float(np.add.reduce(near)) / len(near)


class _Counting(Callback):
    def __init__(self, every: int) -> None:
        super().__init__(every)
        self.seen: list[int] = []

    def _on_episode(self, learner) -> None:
        self.seen.append(learner.episode)


class _EveryEpisode(Callback):
    def __init__(self) -> None:
        super().__init__(7)
        self.calls = 0

    def on_episode(self, learner) -> None:
        self.calls += 1


def test_the_loop_calls_a_periodic_callback_at_its_episodes_only():
    learner = make_learner("random", saht.make("simple-arm"), seed=0)
    periodic, every = _Counting(7), _EveryEpisode()
    learner.learn(30, [periodic, every])
    learner.learn(45, [periodic, every])  # resumed mid-period: the same episodes
    assert periodic.seen == [7, 14, 21, 28, 35, 42]
    assert every.calls == 45


def test_the_compiled_cut_search_gives_the_reference_sides():
    from saht.core.regions import _sides_progress, _sides_progress_reference

    rng = np.random.default_rng(4)
    for trial in range(300):
        n, dim, window = int(rng.integers(1, 120)), int(rng.integers(1, 4)), int(rng.integers(2, 40))
        goals = np.round(rng.random((n, dim)), 1 if trial % 3 == 0 else 6)  # ties at the cuts
        comps = rng.random(n) * rng.choice([1.0, 1e-9, 1e9])
        if trial % 7 == 0:
            comps[rng.integers(n)] = np.nan
        candidates = [(int(rng.integers(dim)), v) for v in np.unique(np.quantile(goals, [0.1, 0.5, 0.9]))]
        got = _sides_progress(goals, comps, candidates, window)
        want = _sides_progress_reference(goals, comps, candidates, window)
        assert np.array(got).tobytes() == np.array(want).tobytes()
