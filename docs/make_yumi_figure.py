"""Draw ``docs/images/yumi-table.png``: the yumi-table setup from above and its sounds (algorithms.md §7).

Panels: (a) the table, the play area, where the tip can touch it (sampled through the reach map),
the arm's whole reach at table height (sampled uniformly in joint space), the objects' start
positions and the start tip; (b, c) sound1's pitch and intensity over object-1 positions;
(d) sound2's pitch and rhythm as functions of the vector from object 1 to object 2.

Usage: ``python docs/make_yumi_figure.py``
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle, Rectangle

from saht.envs.yumi import YumiTable

OUT = Path(__file__).parent / "images" / "yumi-table.png"
COLOURS = {"object1": "tab:blue", "object2": "tab:green"}


def table_grid(env: YumiTable, step: float = 0.005) -> tuple[np.ndarray, np.ndarray]:
    """Grid ``(X, Y)`` over the workspace's (x, y) box."""
    xs = np.arange(env.workspace_xy_low[0], env.workspace_xy_high[0] + 1e-9, step)
    ys = np.arange(env.workspace_xy_low[1], env.workspace_xy_high[1] + 1e-9, step)
    return np.meshgrid(xs, ys, indexing="xy")


def touchable(env: YumiTable, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Where the tip, sent just below the contact height, gets there (reach map)."""
    points = np.column_stack([x.ravel(), y.ravel(), np.full(x.size, env.solver.press_height)])
    reached = env.reach_map.project(points)
    return (np.linalg.norm(reached - points, axis=1) < 1e-3).reshape(x.shape)


def whole_reach(env: YumiTable, n: int = 1_000_000, seed: int = 0) -> np.ndarray:
    """Tip (x, y) of uniformly random joint configurations whose tip is at table height."""
    rng = np.random.default_rng(seed)
    tips = env.forward_kinematics(rng.uniform(env.arm.lower, env.arm.upper, (n, 7)))
    near = (tips[:, 2] >= env.table_height) & (tips[:, 2] <= env.table_height + 0.02)
    return tips[near, :2]


def draw_play_area(ax: plt.Axes, env: YumiTable) -> None:
    lo, hi = env.play_low, env.play_high
    ax.add_patch(Rectangle(lo, hi[0] - lo[0], hi[1] - lo[1], fill=False, lw=1.5, color="k"))


def draw_objects(ax: plt.Axes, env: YumiTable) -> None:
    for name, start in [("object1", env.object1_start), ("object2", env.object2_start)]:
        ax.add_patch(Circle(start, env.object_radius, color=COLOURS[name], alpha=0.8, label=name))


def panel_table(ax: plt.Axes, env: YumiTable) -> None:
    x, y = table_grid(env)
    ax.contourf(x, y, touchable(env, x, y), levels=[0.5, 1.5], colors=["#f3d9a4"])
    reach = whole_reach(env)
    ax.plot(reach[:, 0], reach[:, 1], ".", ms=1.5, color="tab:gray", alpha=0.5)
    draw_play_area(ax, env)
    draw_objects(ax, env)
    ax.plot(*env.tip[:2], "k+", ms=12, mew=2, label="start tip (z = 0.20)")
    shoulder = env.arm.origins[0][:2, 3]
    ax.plot(*shoulder, "ks", label="shoulder (joint 1)")
    ax.plot(0, 0, "ko", mfc="none", label="robot base")
    ax.plot([], [], "s", color="#f3d9a4", label="tip can touch (reach map)")
    ax.plot([], [], ".", color="tab:gray", label="random joint angles, tip at table height")
    ax.set_title("(a) table seen from above: play area, reach, start")
    ax.legend(loc="lower left", fontsize=7)


def panel_sound1(ax: plt.Axes, env: YumiTable, which: int, fig: plt.Figure) -> None:
    lo, hi = env.play_low, env.play_high
    xs, ys = np.linspace(lo[0], hi[0], 181), np.linspace(lo[1], hi[1], 321)
    x, y = np.meshgrid(xs, ys, indexing="xy")
    sound = env.sounds.sound1(np.stack([x, y], axis=-1))[..., which]
    filled = ax.contourf(x, y, sound, levels=np.linspace(0, 1, 11), cmap="viridis")
    ax.contour(x, y, touchable(env, x, y), levels=[0.5], colors="white", linewidths=1.5)
    ax.plot(*env.sound1_centre, "k*", ms=10, label="centre of the polar map")
    draw_play_area(ax, env)
    draw_objects(ax, env)
    fig.colorbar(filled, ax=ax, fraction=0.046)
    name = ("pitch (angle about the centre)", "intensity (falls with distance)")[which]
    ax.set_title(f"({'bc'[which]}) sound1 {name}")
    ax.set_xlim(min(env.sound1_centre[0], lo[0]) - 0.02, hi[0] + 0.02)
    ax.legend(loc="lower left", fontsize=7)


def panel_sound2(ax: plt.Axes, env: YumiTable, fig: plt.Figure) -> None:
    v = np.linspace(-0.9, 0.9, 361)
    vx, vy = np.meshgrid(v, v, indexing="xy")
    sound = env.sounds.sound2(np.zeros(2), np.stack([vx, vy], axis=-1))
    filled = ax.contourf(vx, vy, sound[..., 0], levels=np.linspace(0, 1, 11), cmap="magma")
    lines = ax.contour(vx, vy, sound[..., 1], levels=[0.1, 0.3, 0.5, 0.7, 0.9], colors="cyan")
    ax.clabel(lines, fontsize=7, fmt="rhythm %.1f")
    ax.add_patch(Circle((0, 0), 2 * env.object_radius, color="white", label="overlap (excluded)"))
    ax.plot(0, 0, "o", color=COLOURS["object1"], label="object 1")
    fig.colorbar(filled, ax=ax, fraction=0.046, label="pitch (distance)")
    ax.set_xlabel("object2 x − object1 x (m)")
    ax.set_ylabel("object2 y − object1 y (m)")
    ax.set_title("(d) sound2: pitch = distance, rhythm = sin² of the line's angle")
    ax.legend(loc="lower left", fontsize=7)


def main() -> None:
    env = YumiTable()
    fig, axes = plt.subplots(2, 2, figsize=(13, 13))
    panel_table(axes[0, 0], env)
    panel_sound1(axes[0, 1], env, 0, fig)
    panel_sound1(axes[1, 0], env, 1, fig)
    panel_sound2(axes[1, 1], env, fig)
    for ax in axes.flat:
        ax.set_aspect("equal")
        if ax is not axes[1, 1]:
            ax.set_xlabel("x (m, forward)")
            ax.set_ylabel("y (m, left)")
    fig.suptitle("yumi-table: YuMi right arm over the interactive table (URDF world frame)")
    fig.tight_layout()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT, dpi=80)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
