"""Explauto 1.4's SAGG-RIAC-like ``tree`` learner on the 50-joint arm, for ``bench_explauto.py``.

Runs under an interpreter that has Explauto installed (not saht): goal babbling with Explauto's
``tree`` interest model and ``nearest_neighbor`` sensorimotor model (its defaults) in its own ``Agent`` loop
(``produce``/``perceive``) on its own
``simple_arm`` environment in the ``high_dimensional`` configuration, for ``--episodes`` episodes,
with an evaluation every ``--eval-every`` episodes on ``--test-goals`` reachable hand positions
(the same amount of work as ``saht run``'s default evaluation on that arm).

Explauto 1.4 predates Python 3.10: its bundled ``cma`` module names ``collections.MutableMapping``,
so the abstract classes are aliased from ``collections.abc`` before it is imported (nothing else
of Explauto is changed).

    python explauto_arm.py --episodes 40000 --eval-every 500 --test-goals 100 --seed 0
"""

import argparse
import collections
import collections.abc
import json

for _name in ("MutableMapping", "Mapping", "Sequence", "Iterable", "Callable"):
    setattr(collections, _name, getattr(collections.abc, _name))

import numpy as np  # noqa: E402
from explauto import Agent, Environment, InterestModel, SensorimotorModel  # noqa: E402


def reachable_goals(env, n, rng):
    """Hand positions of ``n`` random joint configurations: the test goals."""
    motors = rng.uniform(env.conf.m_mins, env.conf.m_maxs, size=(n, env.conf.m_ndims))
    return np.array([env.compute_sensori_effect(m) for m in motors])


def mean_error(env, sm_model, goals):
    """Mean distance between each test goal and the hand position its inverse prediction reaches
    (the model in Explauto's ``exploit`` mode, as its own evaluation does)."""
    sm_model.mode = "exploit"
    reached = [env.compute_sensori_effect(sm_model.inverse_prediction(g)) for g in goals]
    sm_model.mode = "explore"
    return float(np.mean(np.linalg.norm(np.array(reached) - goals, axis=1)))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--episodes", type=int, default=40000)
    parser.add_argument("--eval-every", type=int, default=500)
    parser.add_argument("--test-goals", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    np.random.seed(args.seed)
    env = Environment.from_configuration("simple_arm", "high_dimensional")
    sm_model = SensorimotorModel.from_configuration(env.conf, "nearest_neighbor", "default")
    im_model = InterestModel.from_configuration(env.conf, env.conf.s_dims, "tree")
    goals = reachable_goals(env, args.test_goals, np.random.default_rng(args.seed))
    agent = Agent(env.conf, sm_model, im_model)
    errors = []
    for episode in range(1, args.episodes + 1):
        agent.perceive(env.update(agent.produce(), reset=False))
        if episode % args.eval_every == 0:
            errors.append(mean_error(env, sm_model, goals))
    print(json.dumps({"episodes": args.episodes, "final_error": errors[-1] if errors else None}))


if __name__ == "__main__":
    main()
