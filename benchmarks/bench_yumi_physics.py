"""The two ``yumi-table`` backends on the same primitives: cost per primitive and what differs.

1. **Cost**: random episodes of 1..4 primitives (a reset and ``begin_episode`` before each, as a
   learner does) run on ``physics="kinematic"`` and on ``physics="mujoco"``, the same primitives
   in the same order; CPU time of this process per ``execute``, and their ratio.
2. **Comparison** on the same episodes: how far apart the two backends' tips end, which episodes
   move an object in one backend and not the other, how far the objects go; and the same for the
   solver's scripted policies (press and drag, the teachers' demonstrations), whose targets say
   how precisely each backend puts an object where it was aimed.
3. With ``--runs=N``: whole learning runs, ``saht run --learner sgim-pb --episodes N`` on each
   backend in a child process (CPU time of the child, demonstrations and evaluations included).

Usage: ``python benchmarks/bench_yumi_physics.py [n_episodes] [--repeat=R] [--runs=N]``
(default 300 episodes; ``--repeat`` times the cost part R times and keeps the fastest, which
steadies the figure on a busy machine).
"""

from __future__ import annotations

import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from saht.envs.yumi import YumiTable

OBJECTS = ("object1", "object2")


def episodes(n_episodes: int, seed: int = 0) -> list[np.ndarray]:
    """Random complex policies of 1..4 primitives (uniform in the policy space)."""
    env = YumiTable()
    rng = np.random.default_rng(seed)
    return [env.policy_space.sample(rng, int(k)) for k in rng.integers(1, 5, n_episodes)]


def timed(env: YumiTable, policies: list[np.ndarray]) -> tuple[float, list[dict]]:
    """CPU seconds per ``execute`` over ``policies`` and, per episode, its end: tip, objects, outcomes."""
    env.reset(seed=0)
    env.execute(policies[0][0])  # the reach map and the scene are built outside the timing
    records, n = [], 0
    start = time.process_time()
    for policy in policies:
        env.reset()
        env.begin_episode()
        for primitive in policy:
            outcomes = env.execute(primitive)
            n += 1
        records.append({"tip": env.tip, "objects": env.objects, "outcomes": outcomes})
    return (time.process_time() - start) / n, records


def compare(kin: list[dict], phy: list[dict], starts: np.ndarray) -> dict[str, float]:
    """Agreement of the two backends' episode ends."""
    out: dict[str, float] = {}
    tip_gap = np.array([np.linalg.norm(a["tip"] - b["tip"]) for a, b in zip(kin, phy, strict=True)])
    out["tip end gap median (mm)"] = 1e3 * float(np.median(tip_gap))
    out["tip end gap 90th pct (mm)"] = 1e3 * float(np.percentile(tip_gap, 90))
    touch_k = np.array(["touch" in r["outcomes"] for r in kin])
    touch_p = np.array(["touch" in r["outcomes"] for r in phy])
    out["episodes touching: kinematic"] = float(touch_k.mean())
    out["episodes touching: mujoco"] = float(touch_p.mean())
    for i, name in enumerate(OBJECTS):
        moved_k = np.array([name in r["outcomes"] for r in kin])
        moved_p = np.array([name in r["outcomes"] for r in phy])
        out[f"{name} moved: kinematic"] = float(moved_k.mean())
        out[f"{name} moved: mujoco"] = float(moved_p.mean())
        out[f"{name} moved: both"] = float((moved_k & moved_p).mean())
        dist_k = [np.linalg.norm(r["objects"][i] - starts[i]) for r, m in zip(kin, moved_k, strict=True) if m]
        dist_p = [np.linalg.norm(r["objects"][i] - starts[i]) for r, m in zip(phy, moved_p, strict=True) if m]
        if dist_k:
            out[f"{name} distance when moved: kinematic, median (cm)"] = 100 * float(np.median(dist_k))
        if dist_p:
            out[f"{name} distance when moved: mujoco, median (cm)"] = 100 * float(np.median(dist_p))
    return out


def tip_paths(kinematic: YumiTable, mujoco: YumiTable, n: int, seed: int = 1) -> dict[str, float]:
    """Single random primitives from the reset state: the physics tip against the kinematic one.

    The kinematic path's sample k is at t = (k + 1) / 50 s, the physics control step j ends at
    t = (j + 1) / 200 s: sample k is compared with step 4 k + 3; the end is after the settling.
    """
    rng = np.random.default_rng(seed)
    primitives = kinematic.policy_space.sample(rng, n)
    ratio = round(mujoco._physics.config.control_rate * mujoco.dmp.duration / kinematic.n_steps)
    worst, mean, end = [], [], []
    for primitive in primitives:
        k_tips = kinematic.step(kinematic.start_state(), primitive)
        p_tips = mujoco.step(mujoco.start_state(), primitive)
        gaps = np.linalg.norm(p_tips[ratio - 1 : ratio * len(k_tips) : ratio] - k_tips, axis=1)
        worst.append(gaps.max())
        mean.append(gaps.mean())
        end.append(np.linalg.norm(p_tips[-1] - k_tips[-1]))
    return {
        "largest gap along the path, median (mm)": 1e3 * float(np.median(worst)),
        "largest gap along the path, 90th pct (mm)": 1e3 * float(np.percentile(worst, 90)),
        "mean gap along the path, median (mm)": 1e3 * float(np.median(mean)),
        "gap at the end, median (mm)": 1e3 * float(np.median(end)),
        "gap at the end, 90th pct (mm)": 1e3 * float(np.percentile(end, 90)),
    }


def scripted(kinematic: YumiTable, mujoco: YumiTable, n: int, seed: int = 0) -> dict[str, float]:
    """The solver's object policies (press, drag) on both backends: where the object ends."""
    out: dict[str, float] = {}
    for name in ("object1", "object2", "sound1"):
        demos = kinematic.policy_demonstrations(name, n, seed)
        errors, reached = [], 0
        for policy, claimed in demos:
            _, history = mujoco.run(policy)
            got = history[-1].get(name)
            if got is not None:
                reached += 1
                errors.append(kinematic.outcome_spaces[name].distance(got, claimed))
        out[f"{name}: solver policies reaching it in mujoco"] = reached / max(len(demos), 1)
        if errors:
            out[f"{name}: normalised gap to the kinematic outcome, median"] = float(np.median(errors))
            out[f"{name}: normalised gap to the kinematic outcome, 90th pct"] = np.percentile(errors, 90)
    return out


def whole_runs(n_episodes: int) -> dict[str, float]:
    """CPU seconds of ``saht run --learner sgim-pb --episodes N --seed 0`` on each backend."""
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for physics in ("kinematic", "mujoco"):
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            cmd = [sys.executable, "-m", "saht.cli", "run", "--env", "yumi-table", "--learner", "sgim-pb"]
            cmd += ["--env-param", f"physics={physics}", "--episodes", str(n_episodes), "--seed", "0"]
            cmd += ["--out", str(Path(tmp) / physics), "--no-progress"]
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            out[physics] = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return out


def main() -> None:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    n_episodes = int(args[0]) if args else 300
    options = dict(a[2:].split("=", 1) for a in sys.argv[1:] if a.startswith("--") and "=" in a)
    repeats = int(options.get("repeat", 1))
    policies = episodes(n_episodes)
    n_primitives = sum(len(p) for p in policies)
    kinematic, mujoco = YumiTable(), YumiTable(physics="mujoco")
    results = {}
    for label, env in (("kinematic", kinematic), ("mujoco", mujoco)):
        runs = [timed(env, policies) for _ in range(repeats)]
        results[label] = min(runs, key=lambda r: r[0])
    k_cost, p_cost = results["kinematic"][0], results["mujoco"][0]
    print(f"{n_episodes} random episodes, {n_primitives} primitives (CPU time per execute)")
    print(f"  kinematic: {1e6 * k_cost:9.1f} µs")
    print(f"  mujoco:    {1e6 * p_cost:9.1f} µs  ({1 / p_cost:.0f} primitives/s)")
    print(f"  ratio mujoco / kinematic: {p_cost / k_cost:.0f}x")
    starts = np.array([kinematic.object1_start, kinematic.object2_start])
    print("the same episodes, compared:")
    for name, value in compare(results["kinematic"][1], results["mujoco"][1], starts).items():
        print(f"  {name}: {value:.3f}")
    print("tip paths of 200 random primitives from the reset state (mujoco against kinematic):")
    for name, value in tip_paths(kinematic, mujoco, 200).items():
        print(f"  {name}: {value:.1f}")
    print("the solver's policies (20 per subspace, kinematic demonstrations replayed in mujoco):")
    for name, value in scripted(kinematic, mujoco, 20).items():
        print(f"  {name}: {value:.3f}")
    if "runs" in options:
        n = int(options["runs"])
        cpu = whole_runs(n)
        print(f"saht run --learner sgim-pb --episodes {n} --seed 0 (CPU seconds of the whole run):")
        print(f"  kinematic {cpu['kinematic']:.1f} s, mujoco {cpu['mujoco']:.1f} s")
        print(f"  ratio mujoco / kinematic: {cpu['mujoco'] / cpu['kinematic']:.1f}x")


if __name__ == "__main__":
    main()
