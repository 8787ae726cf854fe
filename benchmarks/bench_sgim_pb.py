"""CPU time of 25,000 episodes of a learner on the YuMi table (issue 3: sgim-pb ≤ 60 s).

Learning only (teachers' demonstrations included, evaluation excluded), one process, one core.

    python benchmarks/bench_sgim_pb.py [--learner sgim-pb] [--episodes 25000] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import saht
from saht.learners import make_learner


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--learner", default="sgim-pb")
    parser.add_argument("--episodes", type=int, default=25000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    env = saht.make("yumi-table")
    env.test_goals()  # the reach map is built once per process; keep it out of the timing
    learner = make_learner(args.learner, env, seed=args.seed)
    cpu0, wall0 = time.process_time(), time.perf_counter()
    learner.learn(args.episodes)
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    lengths = learner.log.policy_length.data
    print(
        f"{args.learner}: {args.episodes} episodes in {cpu:.1f} CPU-s ({wall:.1f} s wall), "
        f"{args.episodes / cpu:.0f} episodes/CPU-s, mean policy length {np.mean(lengths):.2f}, "
        f"{learner.memory.n_points} data points"
    )


if __name__ == "__main__":
    main()
