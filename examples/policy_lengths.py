"""Sizes of the policies SGIM-PB chooses for the test goals of each YuMi-table subspace (Fig. 7).

Learns for ``--episodes`` episodes, then asks the inverse model (cost-weighted look-up
‖ω − ω_g‖·γ^n, no noise) for the best policy for every test goal and prints, per subspace,
the median length and a histogram of lengths. Run::

    python examples/policy_lengths.py --seeds 0-4 --gamma 1.2
"""

from __future__ import annotations

import argparse

import numpy as np

import saht
from saht.sweep import parse_seeds
from saht.learners import make_learner


def chosen_lengths(learner, env) -> dict[str, np.ndarray]:
    """Length of the best known policy for every test goal, per test set (0: no policy yet
    reaches the subspace)."""
    lengths = {}
    for name, goals in env.test_goals().items():
        subspace = env.test_set_subspace(name)
        policies = [learner.best_policy(subspace, goal) for goal in goals]
        lengths[name] = np.array([0 if p is None else len(p) for p in policies])
    return lengths


def main() -> None:
    """Learn with SGIM-PB for each seed and print the chosen policy lengths per subspace."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0", help="seeds, e.g. 0-4")
    parser.add_argument("--episodes", type=int, default=25_000)
    parser.add_argument("--gamma", type=float, default=1.2, help="length cost γ of SGIM-PB")
    args = parser.parse_args()
    pooled: dict[str, list[np.ndarray]] = {}
    for seed in parse_seeds(args.seeds):
        env = saht.make("yumi-table")
        learner = make_learner("sgim-pb", env, seed, {"gamma": args.gamma})
        for _ in range(args.episodes):
            learner.step()
        for name, lengths in chosen_lengths(learner, env).items():
            pooled.setdefault(name, []).append(lengths)
            print(f"seed {seed} {name:8s} median {np.median(lengths):.1f}  counts {_counts(lengths)}")
    for name, parts in pooled.items():
        lengths = np.concatenate(parts)
        print(f"all      {name:8s} median {np.median(lengths):.1f}  counts {_counts(lengths)}")


def _counts(lengths: np.ndarray) -> str:
    counts = np.bincount(lengths, minlength=7)
    return " ".join(f"{n or 'none'}:{c}" for n, c in enumerate(counts) if c)


if __name__ == "__main__":
    main()
