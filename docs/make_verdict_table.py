"""The declared hypotheses' verdicts of a report, one compact table per page section.

    saht report SWEEP_DIR --hypotheses docs/hypotheses/NAME.json --fractions 0.1,0.25,0.5
    python docs/make_verdict_table.py SWEEP_DIR/report [--family TEXT ...]
    python docs/make_verdict_table.py SWEEP_DIR/report --intersection "saht non-inferior to"

One row per test of ``hypotheses.csv`` (the families whose name contains one of the ``--family``
texts, all by default): the family and its size, the test set, the learner and its reference
with their means (for a log10 measure the geometric mean of the errors, 10 to the mean log10,
so that the cells read as errors), Hedges' g, the Holm p inside the family and the verdict.

``--intersection TEXT`` reads the families whose name starts with TEXT as one
intersection-union test per test set (docs/hypotheses.md: non-inferior to the best other learner
= non-inferior to every one): per test set, the references against which the test is supported,
those against which it is not (with the Holm p), and the verdict: ``shown`` when it is supported
against all, ``untested`` when no test was defined, ``not shown`` otherwise.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd


def _mean(value: float, log10: bool) -> str:
    if value != value:
        return "–"
    return f"{10**value:.3g}" if log10 else f"{value:.3g}"


def _p(value: float) -> str:
    return "–" if value != value else (f"{value:.2g}" if value >= 1e-4 else f"{value:.1e}")


def verdict_table(report_dir: Path, families: list[str] | None = None) -> str:
    """The Markdown table of the report's declared tests."""
    path = report_dir / "hypotheses.csv"
    if not path.is_file():
        raise SystemExit(f"{report_dir}: no hypotheses.csv (run saht report with --hypotheses)")
    tests = pd.read_csv(path)
    if families:
        tests = tests[tests["family"].map(lambda f: any(text in f for text in families))]
        if not len(tests):
            raise SystemExit(f"{report_dir}: no family matches {families}")
    lines = [
        "| family (tests) | test set | learner | mean | reference | mean | Hedges' g | Holm p | verdict |",
        "|---|---|---|---:|---|---:|---:|---:|---|",
    ]
    for t in tests.itertuples():
        log10 = bool(t.log10)
        g = "–" if t.hedges_g != t.hedges_g else f"{t.hedges_g:.2f}"
        lines.append(
            f"| {t.family} ({t.family_size}) | {t.subspace} | {t.learner} | {_mean(t.mean_learner, log10)} "
            f"| {t.reference} | {_mean(t.mean_reference, log10)} | {g} | {_p(t.p_holm)} | {t.verdict} |"
        )
    return "\n".join(lines)


def intersection_table(report_dir: Path, prefix: str) -> str:
    """Per test set: the intersection-union verdict over the families starting with ``prefix``."""
    tests = pd.read_csv(report_dir / "hypotheses.csv")
    tests = tests[tests["family"].str.startswith(prefix)]
    if not len(tests):
        raise SystemExit(f"{report_dir}: no family starts with {prefix!r}")
    lines = [
        "| test set | supported against | not supported against (Holm p) | against every reference |",
        "|---|---|---|---|",
    ]
    for subspace, part in tests.groupby("subspace", sort=False):
        held = part[part["verdict"] == "supported"]
        missed = part[part["verdict"] != "supported"]
        others = ", ".join(f"{r.reference} ({r.verdict}, {_p(r.p_holm)})" for r in missed.itertuples())
        if not len(missed):
            verdict = "shown"
        elif (part["verdict"] == "untested").all():
            verdict = "untested"
        else:
            verdict = "not shown"
        lines.append(f"| {subspace} | {', '.join(held['reference']) or '–'} | {others or '–'} | {verdict} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("report_dir", type=Path)
    parser.add_argument("--family", action="append", help="keep the families whose name contains this")
    parser.add_argument(
        "--intersection", metavar="PREFIX", help="one verdict per test set over these families"
    )
    args = parser.parse_args(argv)
    if args.intersection:
        print(intersection_table(args.report_dir, args.intersection))
    else:
        print(verdict_table(args.report_dir, args.family))


if __name__ == "__main__":
    main()
