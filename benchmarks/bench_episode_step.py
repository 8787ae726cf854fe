"""CPU per episode of the learning loop: the episode step's fast paths against the plain
reference path (``Learner.fast = False``), which gives the same bits.

Two learners of the same seed, one per path, learn in alternating blocks of episodes in this
process (so a busy machine slows both alike); the table gives each path's median µs per episode
over the blocks and their ratio. The loop only: no evaluation, no run directory, no callbacks.

    python benchmarks/bench_episode_step.py [--episodes 20000] [--block 1000]
        [--cases sagg-riac,random-goal,random,sgim-pb]
"""

from __future__ import annotations

import argparse
import statistics
import time

import saht
from saht.learners import make_learner
from saht.learners.base import Learner

#: case -> (learner, world, world configuration)
CASES = {
    "sagg-riac": ("sagg-riac", "simple-arm", "high_dimensional"),
    "random-goal": ("random-goal", "simple-arm", "high_dimensional"),
    "random": ("random", "simple-arm", "high_dimensional"),
    "sgim-pb": ("sgim-pb", "yumi-table", None),
}


def _learner(case: str, seed: int) -> Learner:
    name, world, config = CASES[case]
    env = saht.make(world, config) if config else saht.make(world)
    return make_learner(name, env, seed=seed)


def _block(learner: Learner, fast: bool, episodes: int) -> float:
    """CPU seconds of ``episodes`` more episodes on the path ``fast``."""
    Learner.fast = fast
    start = time.process_time()
    learner.learn(learner.episode + episodes)
    return time.process_time() - start


def measure(case: str, episodes: int, block: int, seed: int = 0) -> tuple[float, float]:
    """Median µs per episode of the fast and of the reference path, over alternating blocks
    (the first block of each, which loads the compiled kernels, left out)."""
    learners = {True: _learner(case, seed), False: _learner(case, seed)}
    for fast, learner in learners.items():
        _block(learner, fast, min(block, 200))
    times: dict[bool, list[float]] = {True: [], False: []}
    for _ in range(max(1, episodes // block)):
        for fast in (True, False):
            times[fast].append(_block(learners[fast], fast, block) / block * 1e6)
    Learner.fast = True
    return statistics.median(times[True]), statistics.median(times[False])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20_000, help="episodes per path (default 20000)")
    parser.add_argument("--block", type=int, default=1000, help="episodes per timed block (default 1000)")
    parser.add_argument("--cases", default=",".join(CASES), help=f"of {', '.join(CASES)}")
    args = parser.parse_args()
    print(f"{'case':<12} {'fast µs/ep':>11} {'reference µs/ep':>16} {'ratio':>6}")
    for case in args.cases.split(","):
        if case not in CASES:
            raise SystemExit(f"unknown case {case!r}; valid: {', '.join(CASES)}")
        fast, reference = measure(case, args.episodes, args.block)
        print(f"{case:<12} {fast:>11.1f} {reference:>16.1f} {fast / reference:>6.2f}")


if __name__ == "__main__":
    main()
