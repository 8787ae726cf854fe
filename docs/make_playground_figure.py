"""Draw ``docs/images/playground.png``: CHIME's playground and its test sets (docs/algorithms.md §7, §8).

Usage: ``python docs/make_playground_figure.py``
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.patches import Circle, FancyArrow, Rectangle

from saht.envs.playground import (
    ARENA_HALF_WIDTH,
    INNER_WALL,
    MAX_TRANSLATION,
    OBJECT_RADIUS,
    ROBOT_RADIUS,
    SPOT_RADIUS,
    WALL_THICKNESS,
    Playground,
)

OUT = Path(__file__).parent / "images" / "playground.png"
MARKERS = {
    "robot": ("o", "tab:gray"),
    "robot-behind-obstacle": ("x", "tab:red"),
    "object1": ("^", "tab:blue"),
}


def draw_walls(ax: plt.Axes) -> None:
    """The outer walls (inner faces at ±1) and the inner wall capsule."""
    edge, t = ARENA_HALF_WIDTH, WALL_THICKNESS
    for xy, w, h in [
        ((-edge - t, -edge - t), 2 * (edge + t), t),
        ((-edge - t, edge), 2 * (edge + t), t),
        ((-edge - t, -edge), t, 2 * edge),
        ((edge, -edge), t, 2 * edge),
    ]:
        ax.add_patch(Rectangle(xy, w, h, color="black"))
    (x0, y0), (_, y1) = INNER_WALL
    ax.add_patch(Rectangle((x0 - t / 2, y0), t, y1 - y0, color="black"))
    for y in (y0, y1):
        ax.add_patch(Circle((x0, y), t / 2, color="black"))


def draw_world(ax: plt.Axes, env: Playground) -> None:
    """Spots, objects, the robot with its heading and one primitive's reach."""
    for k, spot in enumerate(env.spots, start=1):
        ax.add_patch(
            Circle(
                spot,
                SPOT_RADIUS,
                fill=False,
                ls="--",
                lw=1.5,
                color="goldenrod",
                label="spots" if k == 1 else None,
            )
        )
        ax.annotate(
            f"spot {k}",
            spot,
            xytext=(0, -16),
            textcoords="offset points",
            ha="center",
            fontsize=8,
            color="goldenrod",
        )
    for k, (start, colour) in enumerate(
        [(env.object1_start, "tab:blue"), (env.object2_start, "tab:green")], start=1
    ):
        ax.add_patch(Circle(start, OBJECT_RADIUS, color=colour, label=f"object {k}"))
    x, y = env.robot_start
    ax.add_patch(Circle((x, y), ROBOT_RADIUS, color="tab:orange", label="robot", zorder=3))
    ax.add_patch(FancyArrow(x, y, 0.1, 0.0, width=0.01, color="black", zorder=4))
    ax.add_patch(
        Circle(
            (x, y),
            MAX_TRANSLATION,
            fill=False,
            ls=":",
            color="tab:orange",
            label="one primitive's reach",
        )
    )


def draw_goals(ax: plt.Axes, env: Playground) -> None:
    """The position test sets, one marker each (the reward set is scalar: see the title)."""
    for name, goals in env.test_goals().items():
        if name in MARKERS:
            marker, colour = MARKERS[name]
            ax.scatter(
                goals[:, 0],
                goals[:, 1],
                marker=marker,
                s=18,
                color=colour,
                label=f"test set {name}",
                zorder=2,
            )


def main() -> None:
    """Make the figure."""
    env = Playground()
    fig, ax = plt.subplots(figsize=(7.5, 6.2))
    draw_walls(ax)
    draw_world(ax, env)
    draw_goals(ax, env)
    lim = ARENA_HALF_WIDTH + WALL_THICKNESS
    ax.set(
        xlim=(-lim, lim),
        ylim=(-lim, lim),
        aspect="equal",
        xlabel="x",
        ylabel="y",
        title="playground: arena, start state and test sets\n"
        "(test set reward: v = 0.5 and v = 1.0 = fraction of spots covered)",
    )
    ax.legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=8)
    fig.tight_layout()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT, dpi=120, bbox_inches="tight")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
