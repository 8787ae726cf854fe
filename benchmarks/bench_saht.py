"""CPU time of the unified learner ``saht`` against ``chime``, on one core, per setup.

Learning only (evaluation is a callback whose cost depends on how often it runs). For each
learner and environment, prints the CPU seconds of every block of episodes, the total against
the 300-s budget for 25,000 episodes, and the CPU time per episode in the last fifth of the run
(where learned sequences should have replaced planning).

    python benchmarks/bench_saht.py [--envs playground,yumi-table,simple-arm]
                                    [--learners saht,chime] [--episodes 25000] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import time

for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")  # one core: no BLAS threads

import saht  # noqa: E402 - after the thread settings
from saht.learners import make_learner  # noqa: E402


def measure(learner_name: str, env_name: str, episodes: int, seed: int, blocks: int = 5) -> list[float]:
    """CPU seconds of each fifth (``blocks``) of a run of ``episodes`` episodes."""
    learner = make_learner(learner_name, saht.make(env_name), seed=seed)
    times = []
    for k in range(1, blocks + 1):
        start = time.process_time()
        learner.learn(episodes * k // blocks)
        times.append(time.process_time() - start)
        print(
            f"  {learner_name} on {env_name}: {episodes * k // blocks:,} episodes, "
            f"block {times[-1]:.1f} CPU s",
            flush=True,
        )
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", default="playground,yumi-table,simple-arm")
    parser.add_argument("--learners", default="saht,chime")
    parser.add_argument("--episodes", type=int, default=25000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rows = []
    for env_name in args.envs.split(","):
        for learner_name in args.learners.split(","):
            times = measure(learner_name, env_name, args.episodes, args.seed)
            last_fifth = times[-1] / (args.episodes / len(times)) * 1000
            rows.append((env_name, learner_name, sum(times), last_fifth))
    print("| env | learner | CPU s | within 300 s | CPU ms per episode, last fifth |")
    print("|---|---|---:|---|---:|")
    for env_name, learner_name, total, last in rows:
        print(
            f"| {env_name} | {learner_name} | {total:.1f} | {'yes' if total <= 300 else 'no'} | {last:.2f} |"
        )


if __name__ == "__main__":
    main()
