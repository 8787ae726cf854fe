"""One table of a study's variants against its reference, from a ``saht report`` directory.

An ablation study (``saht``'s open choices, CHIME's priors switched off one at a time) is a
reference setup and variants that each change one thing. ``saht report`` compares every pair;
this script keeps the pairs that contain the reference and prints, per variant and test set,
both means, the effect sizes and the Holm-corrected p-values exactly as the report computed them
(Holm over every comparison of that report, so the correction is as strict as the report's).
A variant is named by the parameters it changes (the words of its group name that the
reference's lacks); the non-inferiority column names the group tested, the one with the higher
mean::

    saht report sweeps/saht-ablations
    python docs/make_ablation_table.py sweeps/saht-ablations/report --reference saht

The reference is a group name of the report (``saht``, ``chime priors=all``, ...); the measure
is ``final_error`` unless told otherwise (``--measure run_mean_error`` for the mean over the
run). ``--hierarchy`` prints the report's hierarchy table instead, one row per variant: precision,
recall and, per true edge, "k/n @ E": k of n seeds found it, at median first episode E.
``--planning`` prints the report's planning-work table (``planning.csv``: nodes, model queries
and milliseconds per planned goal in the first and last fifths of training, the seeds whose
nodes fell, the shares of planned goals recalled and repaired), one row per variant.
``--exploratory`` adds the report's Benjamini-Hochberg-adjusted Welch p (``welch_p_bh``) and the
lower group where it is below 0.05, the reading of a study with no declared hypothesis.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

COLUMNS = (
    "variant",
    "test set",
    "n (ref, variant)",
    "reference",
    "variant mean",
    "Hedges' g",
    "Cliff's δ",
    "Welch p, Holm",
    "difference (Welch, Holm)",
    "non-inferiority (Holm p)",
)


def _number(value: float) -> str:
    return "–" if pd.isna(value) else f"{value:.3g}"


def short_name(group: str, reference: str) -> str:
    """A group named by what it changes: its ``key=value`` words that the reference's name does
    not hold (``saht planning_cost=10.0 ...`` → ``planning_cost=10.0``); "reference" for the
    reference itself; the whole name when nothing is left."""
    if group == reference:
        return "reference"
    words = set(reference.split())
    changed = [word for word in group.split() if word not in words]
    return " ".join(changed) or group


def _difference(said: str, reference: str) -> str:
    """The report's ``difference`` with the lower group named by :func:`short_name`."""
    lower = said.removesuffix(" lower")
    return f"{short_name(lower, reference)} lower" if lower != said else said


def _oriented(row: pd.Series, reference: str) -> dict:
    """The pair's numbers with the variant as *a* (effect sizes positive when it errs more)."""
    flip = row["learner_a"] == reference
    sign = -1 if flip else 1
    return {
        "variant": row["learner_b"] if flip else row["learner_a"],
        "ref_mean": row["mean_a"] if flip else row["mean_b"],
        "mean": row["mean_b"] if flip else row["mean_a"],
        "n": (row["n_a"], row["n_b"]) if flip else (row["n_b"], row["n_a"]),
        "g": sign * row["hedges_g"],
        "delta": sign * row["cliffs_delta"],
    }


EXPLORATORY_COLUMNS = ("Welch p, BH", "lower (BH p < 0.05)")


def _exploratory_cells(row: pd.Series, side: dict, reference: str) -> list[str]:
    """The BH-adjusted Welch p and, where it is below 0.05, the group with the lower mean."""
    p = row["welch_p_bh"]
    if pd.isna(p) or p >= 0.05:
        return [_number(p), "–"]
    lower = short_name(side["variant"], reference) if side["mean"] < side["ref_mean"] else "reference"
    return [_number(p), lower]


def ablation_rows(report: Path, reference: str, measure: str, exploratory: bool = False) -> list[list[str]]:
    """The table's rows: every comparison of ``measure`` that has ``reference`` on one side
    (with ``exploratory``, the Benjamini-Hochberg columns after them)."""
    table = pd.read_csv(report / "comparisons.csv")
    table = table[(table["measure"] == measure) & (table["episode"] == table["episode"].max())]
    pairs = table[(table["learner_a"] == reference) | (table["learner_b"] == reference)]
    if pairs.empty:
        groups = sorted(set(table["learner_a"]) | set(table["learner_b"]))
        sys.exit(f"no comparison of {measure} with {reference!r} in {report}; groups: {groups}")
    rows = []
    for _, row in pairs.iterrows():
        side = _oriented(row, reference)
        verdict = row["noninferiority"]
        rows.append(
            [
                short_name(side["variant"], reference),
                row["subspace"],
                f"{side['n'][0]}, {side['n'][1]}",
                _number(side["ref_mean"]),
                _number(side["mean"]),
                _number(side["g"]),
                _number(side["delta"]),
                _number(row["welch_p_holm"]),
                _difference(row["difference"], reference),
                f"{short_name(row['tested'], reference)}: {verdict} "
                f"({_number(row['noninferiority_p_holm'])})",
                *(_exploratory_cells(row, side, reference) if exploratory else []),
            ]
        )
    return sorted(rows, key=lambda r: (r[0], r[1]))


def hierarchy_rows(report: Path, reference: str) -> tuple[list[str], list[list[str]]]:
    """The report's hierarchy table (``hierarchy.csv``) one row per group, reference first:
    precision and recall (mean ± sd, and over how many seeds when some have none: precision is
    undefined while H is empty), then per true edge "k/n" seeds that found it and the median
    first episode ("k/n @ E")."""
    table = pd.read_csv(report / "hierarchy.csv", dtype=str)
    if table.empty:
        sys.exit(f"{report}/hierarchy.csv is empty: no run of this report scores its hierarchy")
    quantities = list(dict.fromkeys(table["quantity"]))
    header = ["variant", *(q.removeprefix("found ") for q in quantities)]
    groups = sorted(dict.fromkeys(table["group"]), key=lambda g: (g != reference, short_name(g, reference)))
    rows = []
    for group in groups:
        cells = table[table["group"] == group].set_index("quantity")
        row = [short_name(group, reference)]
        for quantity in quantities:
            value, seeds = cells.loc[quantity, "value"], cells.loc[quantity, "seeds"]
            if quantity.startswith("found "):
                episode = value.removeprefix("episode ").split(",")[0] if value != "never" else ""
                row.append(f"{seeds} @ {episode}" if episode else f"{seeds}")
            else:
                k, n = seeds.split("/")
                row.append(value if k == n else f"{value} ({seeds} seeds)")
        rows.append(row)
    return header, rows


def planning_rows(report: Path, reference: str) -> tuple[list[str], list[list[str]]]:
    """The report's planning-work table (``planning.csv``) one row per group, reference first,
    one column per quantity in the report's order (medians over seeds, as the report gives them)."""
    table = pd.read_csv(report / "planning.csv", dtype=str)
    if table.empty:
        sys.exit(f"{report}/planning.csv is empty: no run of this report planned")
    quantities = list(dict.fromkeys(table["quantity"]))
    groups = sorted(dict.fromkeys(table["group"]), key=lambda g: (g != reference, short_name(g, reference)))
    rows = []
    for group in groups:
        cells = table[table["group"] == group].set_index("quantity")["value"]
        rows.append([short_name(group, reference), *(cells.get(q, "–") for q in quantities)])
    return ["variant", *quantities], rows


def _print(header: list[str], rows: list[list[str]]) -> None:
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for row in rows:
        print("| " + " | ".join(row) + " |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("report", type=Path, help="a saht report directory (with comparisons.csv)")
    parser.add_argument("--reference", required=True, help="the reference group, e.g. saht")
    parser.add_argument("--measure", default="final_error", help="final_error (default), mean_error, ...")
    parser.add_argument(
        "--hierarchy", action="store_true", help="the hierarchy table instead, one row per variant"
    )
    parser.add_argument(
        "--planning", action="store_true", help="the planning-work table instead, one row per variant"
    )
    parser.add_argument(
        "--exploratory", action="store_true", help="add the Benjamini-Hochberg-adjusted Welch p"
    )
    args = parser.parse_args()
    if not (args.report / "comparisons.csv").is_file():
        sys.exit(f"{args.report} has no comparisons.csv: pass the report directory of saht report")
    if args.hierarchy:
        _print(*hierarchy_rows(args.report, args.reference))
    elif args.planning:
        _print(*planning_rows(args.report, args.reference))
    else:
        header = [*COLUMNS, *(EXPLORATORY_COLUMNS if args.exploratory else ())]
        _print(header, ablation_rows(args.report, args.reference, args.measure, args.exploratory))


if __name__ == "__main__":
    main()
