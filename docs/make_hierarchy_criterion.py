"""Per seed, whether CHIME's (or ``saht``'s) hierarchy H holds the links a claim names.

Claim 4 ("CHIME efficiently discovers the environment hierarchy") is read per seed: on the
playground, H at the end of the run must hold robot → wheels, an object → robot model and a
reward → object model, in at least 9 of 10 seeds. Each ``--require OUTCOMES<-INPUTS`` is one
link: it is met when H holds a model whose outcome space is one of OUTCOMES and whose input
space is one of INPUTS (comma-separated names). A run's ``models.json`` lists every model H ever
held, with the episode it was created and, if it was, disabled; by default only the models still
active at the end count, with ``--ever`` every model ever created::

    python docs/make_hierarchy_criterion.py sweeps/playground-distractors-fair/runs/*chime* \\
        --require "robot<-wheels" --require "object1,object2<-robot" --require "reward<-object1,object2"
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

ARROW = "<-"


def _names(side: str) -> frozenset[str]:
    return frozenset(name.strip() for name in side.split(",") if name.strip())


def parse_link(text: str) -> tuple[frozenset[str], frozenset[str]]:
    """A link ``OUTCOMES<-INPUTS`` as two sets of space names."""
    if text.count(ARROW) != 1:
        raise SystemExit(
            f"--require {text!r}: write OUTCOMES{ARROW}INPUTS, e.g. 'reward{ARROW}object1,object2'"
        )
    outcomes, inputs = (
        frozenset(n.strip() for n in side.split(",") if n.strip()) for side in text.split(ARROW)
    )
    if not outcomes or not inputs:
        raise SystemExit(f"--require {text!r}: both sides need at least one space name")
    return outcomes, inputs


def held_links(run: Path, ever: bool) -> set[tuple[str, str]]:
    """The (outcome space, input space) pairs of the models H holds at the end (or ever held)."""
    path = run / "models.json"
    if not path.is_file():
        raise SystemExit(f"{run}: no models.json (not a finished CHIME or saht run)")
    models = json.loads(path.read_text())["models"]
    return {
        (m["outcome_space"], m["input_space"]) for m in models if ever or m.get("disabled_episode") is None
    }


def criterion_table(runs: list[Path], requirements: list[str], ever: bool = False) -> str:
    """One Markdown row per run (learner, seed, each link yes/no), then the runs meeting all."""
    links = [parse_link(text) for text in requirements]
    rows = []
    for run in runs:
        config = json.loads((run / "config.json").read_text())["run"]
        held = held_links(run, ever)
        met = [any(o in outcomes and i in inputs for o, i in held) for outcomes, inputs in links]
        rows.append((config["learner"], config["seed"], met))
    rows.sort(key=lambda r: (r[0], r[1]))
    lines = [
        f"| learner | seed | {' | '.join(requirements)} |",
        f"|---|---:|{'---|' * len(requirements)}",
    ]
    lines += [
        f"| {learner} | {seed} | {' | '.join('yes' if m else 'no' for m in met)} |"
        for learner, seed, met in rows
    ]
    when = "ever held" if ever else "held at the end"
    for learner in sorted({r[0] for r in rows}):
        mine = [met for name, _, met in rows if name == learner]
        lines.append(f"\n{learner}: every link {when} in {sum(all(m) for m in mine)} of {len(mine)} runs.")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run directories (RUN/models.json)")
    parser.add_argument("--require", action="append", required=True, help=f"a link OUTCOMES{ARROW}INPUTS")
    parser.add_argument(
        "--ever", action="store_true", help="count models ever created, not only those active at the end"
    )
    args = parser.parse_args(argv)
    print(criterion_table(args.runs, args.require, args.ever))


if __name__ == "__main__":
    main()
