"""The playground's distractors and noisy configurations, the YuMi table's noisy one (issue 23)."""

from __future__ import annotations

import numpy as np
import pytest

import saht
from saht.learners import make_learner

LEARNERS = ["random", "random-goal", "sagg-riac", "sgim-acts", "im-pb", "sgim-pb", "chime", "saht"]


def _run(env, seed: int, n: int = 4) -> list[dict]:
    env.reset(seed=seed)
    env.begin_episode()
    rng = np.random.default_rng(7)
    return [env.execute(env.policy_space.sample(rng)) | {"observed": env.observe()} for _ in range(n)]


def _same(a, b) -> bool:
    def flat(rows):
        out = []
        for row in rows:
            for key in sorted(row):
                value = row[key]
                out += (
                    [v for k in sorted(value) for v in value[k]] if isinstance(value, dict) else list(value)
                )
        return np.array(out)

    return np.array_equal(flat(a), flat(b))


@pytest.mark.parametrize(("name", "config"), [("playground", "noisy"), ("yumi-table", "noisy")])
def test_noise_same_seed_same_bits_other_seed_other_outcomes(name, config):
    env = saht.make(name, config)
    assert env.deterministic is False and saht.make(name).deterministic is True
    assert _same(_run(env, 3), _run(env, 3))
    assert not _same(_run(env, 3), _run(env, 4))
    exact = saht.make(name)
    assert _same(_run(exact, 3), _run(exact, 4))  # the default worlds stay noise-free


def test_yumi_noisy_senses_positions_on_its_tag_grid():
    env, exact = saht.make("yumi-table", "noisy"), saht.make("yumi-table")
    assert env.tag_pitch == 0.02
    env.reset(seed=0)
    lo = np.array(env.play_low)
    for name, value in env.observe().items():
        if name in ("touch", "object1", "object2"):
            cell = (value - lo) / env.tag_pitch - 0.5
            assert np.allclose(cell, np.round(cell))
    sensed, true = env.observe(), exact.observe()
    for name in ("object1", "object2"):
        assert np.all(np.abs(sensed[name] - true[name]) <= env.tag_pitch / 2 + 1e-12)
    assert np.allclose(sensed["sound1"], env.sounds.sound1(sensed["object1"]))


def test_playground_distractors_move_at_random_or_never_and_depend_on_nothing():
    env = saht.make("playground", "distractors")
    assert {"moving_distractor", "still_distractor"} <= set(env.outcome_spaces)
    assert env.dependencies["moving_distractor"] == () and env.dependencies["still_distractor"] == ()
    rows = _run(env, 1, n=6)
    moving = [r["observed"]["moving_distractor"] for r in rows]
    assert all(not np.array_equal(a, b) for a, b in zip(moving, moving[1:], strict=False))
    assert all("moving_distractor" in r for r in rows) and not any("still_distractor" in r for r in rows)
    assert len({tuple(r["observed"]["still_distractor"]) for r in rows}) == 1
    assert _same(_run(env, 1), _run(env, 1)) and not _same(_run(env, 1), _run(env, 2))
    # the robot's own outcomes are the default world's: the distractors cannot be influenced
    default = _run(saht.make("playground"), 1, n=6)
    assert all(np.array_equal(r["robot"], d["robot"]) for r, d in zip(rows, default, strict=True))


@pytest.mark.parametrize("learner", LEARNERS)
@pytest.mark.parametrize(
    ("name", "config"), [("playground", "noisy"), ("playground", "distractors"), ("yumi-table", "noisy")]
)
def test_every_learner_runs_on_the_noisy_and_distractor_worlds(learner, name, config):
    params = {"n_demonstrations": 5} if learner in ("sgim-acts", "sgim-pb", "saht") else {}
    runs = [
        make_learner(learner, saht.make(name, config), seed=s, params=params).learn(15) for s in (1, 1, 2)
    ]
    assert all(r.failed_episodes == 0 for r in runs)
    first = saht.make(name).subspace_names[0]
    a, b, c = (r.memory.outcomes(first) for r in runs)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


@pytest.mark.parametrize(
    ("name", "config"), [("playground", "noisy"), ("playground", "distractors"), ("yumi-table", "noisy")]
)
def test_the_noisy_and_distractor_worlds_pass_the_checks_every_run_makes(name, config):
    # a noisy replay of a teacher's demonstration need not reach what the teacher saw
    saht.check_environment(saht.make(name, config))
