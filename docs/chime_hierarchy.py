"""Which links of the YuMi table's hierarchy touch → object → sound a CHIME (or ``saht``) run
discovered, from its ``models.json`` (every model H ever held):

- touch → object: a model M(object_i → touch), an object's position reached through a touch;
- object → sound: a model M(sound_j → object_i), a sound made through an object.

    python docs/chime_hierarchy.py sweeps/cross-yumi/runs/*chime*

One line per run: each such model with the episode it was created (and disabled, if it was), and
how many of each kind H holds at the end of the run.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def links(models: list[dict]) -> dict[str, list[dict]]:
    """The models of each link of the hierarchy."""
    return {
        "touch→object": [
            m for m in models if m["input_space"] == "touch" and m["outcome_space"].startswith("object")
        ],
        "object→sound": [
            m
            for m in models
            if m["input_space"].startswith("object") and m["outcome_space"].startswith("sound")
        ],
    }


def describe(run_dir: Path) -> str:
    """One line: the run, then per link its models (outcome ← input @ created[-disabled])."""
    path = run_dir / "models.json"
    if not path.is_file():
        return f"{run_dir.name} | no models.json (not a finished CHIME or saht run)"
    models = json.loads(path.read_text())["models"]
    parts = [run_dir.name]
    for link, found in links(models).items():
        items = [
            f"{m['outcome_space']}←{m['input_space']}@{m['created_episode']}"
            + (f"-{m['disabled_episode']}" if m["disabled_episode"] is not None else "")
            for m in found
        ]
        active = sum(m["disabled_episode"] is None for m in found)
        parts.append(f"{link}: {', '.join(items) or 'none'} (active at the end: {active})")
    return " | ".join(parts)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    for run in sorted(parser.parse_args().runs):
        print(describe(run))


if __name__ == "__main__":
    main()
