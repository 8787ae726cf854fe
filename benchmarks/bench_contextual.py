"""The contextual memory's inverse look-up against the plain memory's, at each stored-episode count.

Two episodic memories hold the same ``n`` one-primitive episodes (random policies and outcomes;
the contextual one also their random start contexts): the plain memory (no context space) and
the contextual one (a context space, weight 1). For each, CPU µs of one inverse look-up
``best_point(subspace, goal[, context])`` (what an episode's goal-directed step asks), averaged
over ``--queries`` random goals, and the ratio contextual / plain beside issue 38's target
(≤ 1.5 at 10^5 stored episodes). Where the time goes is printed too: the contextual look-up's
mapping of (goal, context) to the joint space (``ContextualOutcomeIndex.joint``) and its
index query alone, against the plain look-up's normalisation and query.

    python benchmarks/bench_contextual.py [--sizes 1000,100000] [--outcome-dim 2]
                                          [--context-dim 2] [--queries 20000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from saht.core.memory import EpisodicMemory
from saht.core.spaces import Box

TARGET = 1.5


def memories(n: int, outcome_dim: int, context_dim: int, seed: int) -> tuple[EpisodicMemory, EpisodicMemory]:
    """A plain and a contextual memory of the same ``n`` episodes (outcomes in subspace ``y``)."""
    rng = np.random.default_rng(seed)
    policy, outcome = _unit("policy", 3), _unit("y", outcome_dim)
    plain = EpisodicMemory(policy, {"y": outcome}, 1)
    contextual = EpisodicMemory(policy, {"y": outcome}, 1, context_space=_unit("context", context_dim))
    policies, outcomes = rng.random((n, 1, 3)), rng.random((n, outcome_dim))
    contexts = rng.random((n, context_dim))
    for p, y, c in zip(policies, outcomes, contexts, strict=True):
        plain.add(p, [{"y": y}])
        contextual.add(p, [{"y": y}], c, [c])
    return plain, contextual


def _unit(name: str, dim: int) -> Box:
    return Box(name, np.zeros(dim), np.ones(dim))


def _per_call(call, args: list[tuple]) -> float:
    """CPU µs of ``call(*a)``, averaged over ``args``."""
    call(*args[0])  # bring any lazily built structure up to date
    start = time.process_time()
    for a in args:
        call(*a)
    return 1e6 * (time.process_time() - start) / len(args)


def measure(n: int, outcome_dim: int, context_dim: int, queries: int, seed: int) -> dict[str, float]:
    """µs per look-up of each memory, and of the parts of each look-up."""
    plain, contextual = memories(n, outcome_dim, context_dim, seed)
    rng = np.random.default_rng(seed + 1)
    goals, contexts = rng.random((queries, outcome_dim)), rng.random((queries, context_dim))
    joint, sub = contextual._joint["y"], plain._subspaces["y"]
    joint_points = [(joint.joint(g, c), 1) for g, c in zip(goals, contexts, strict=True)]
    plain_points = [(sub.normalize(g), 1) for g in goals]
    return {
        "plain": _per_call(lambda g: plain.best_point("y", g), [(g,) for g in goals]),
        "contextual": _per_call(
            lambda g, c: contextual.best_point("y", g, context=c), list(zip(goals, contexts, strict=True))
        ),
        "plain_normalise": _per_call(sub.normalize, [(g,) for g in goals]),
        "plain_query": _per_call(sub.index.query, plain_points),
        "joint_map": _per_call(joint.joint, list(zip(goals, contexts, strict=True))),
        "joint_query": _per_call(joint.index.query, joint_points),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1000,100000", help="stored episodes, comma-separated")
    parser.add_argument("--outcome-dim", type=int, default=2)
    parser.add_argument("--context-dim", type=int, default=2)
    parser.add_argument("--queries", type=int, default=20000, help="look-ups timed per memory")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    try:  # numba's one-time loading is no measurement's cost
        from saht.core.memory_grid import load_compiled
    except ImportError:
        pass
    else:
        load_compiled()
    print(
        "| stored episodes | plain µs | contextual µs | contextual / plain | target | "
        "plain: normalise + query µs | contextual: joint map + query µs |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for n in (int(s) for s in args.sizes.split(",")):
        m = measure(n, args.outcome_dim, args.context_dim, args.queries, args.seed)
        print(
            f"| {n:,} | {m['plain']:.2f} | {m['contextual']:.2f} | {m['contextual'] / m['plain']:.2f} | "
            f"≤ {TARGET} | {m['plain_normalise']:.2f} + {m['plain_query']:.2f} | "
            f"{m['joint_map']:.2f} + {m['joint_query']:.2f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
