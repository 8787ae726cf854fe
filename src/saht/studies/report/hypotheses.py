"""Confirmatory hypotheses declared before the runs, and their tests.

A sweep spec may declare them under ``hypotheses`` (or a JSON file given to ``saht report
--hypotheses FILE``): each names the learner tested and its reference, the measure (a per-seed
measure of the report, :data:`saht.studies.report.tables.MEASURES`), the test sets (default:
all), the direction (``lower``, ``higher`` or ``different``) or a non-inferiority ``margin``,
whether to test log10 of the values (ratios), the test (``welch``, ``permutation`` or
``mannwhitney``) and a ``family``. Each family is tested with Holm's correction inside it (one
test per hypothesis × environment × test set); every other comparison of the report is
exploratory (Benjamini-Hochberg, :func:`saht.studies.report.statistics.comparisons`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from saht.core.errors import ConfigError
from saht.runs.rundir import read_json
from saht.studies.report.statistics import (
    ALPHA,
    HIGHER_IS_BETTER,
    LOG_MEASURES,
    _quiet,
    hedges_g,
    holm,
    mann_whitney,
    mean_interval,
    noninferiority_test,
    permutation_test,
)

__all__ = [
    "HYPOTHESIS_COLUMNS",
    "HYPOTHESIS_KEYS",
    "Hypothesis",
    "mark_families",
    "parse_hypotheses",
    "read_hypotheses",
    "confirm_hypotheses",
    "verdict_lines",
]

DIRECTIONS = {"lower": "less", "higher": "greater", "different": "two-sided"}
TESTS = ("welch", "permutation", "mannwhitney")
HYPOTHESIS_KEYS = (
    "name",
    "family",
    "learner",
    "reference",
    "measure",
    "env",
    "test_sets",
    "episode",
    "direction",
    "margin",
    "log10",
    "test",
)
HYPOTHESIS_COLUMNS = [
    "hypothesis",
    "family",
    "env",
    "measure",
    "episode",
    "subspace",
    "learner",
    "reference",
    "claim",
    "test",
    "log10",
    "n_learner",
    "n_reference",
    "mean_learner",
    "mean_reference",
    "ci_low",
    "ci_high",
    "hedges_g",
    "statistic",
    "p",
    "family_size",
    "p_holm",
    "verdict",
]


@dataclass(frozen=True)
class Hypothesis:
    """One declared comparison: ``learner`` against ``reference`` on ``measure``.

    Attributes:
        name: its label in the report (default ``H1``, ``H2``, ... in declaration order).
        family: the family within which Holm's correction runs.
        learner: the group tested (a report group: the learner's name, with its parameters when
            it has several setups).
        reference: the group it is compared with; a non-inferiority margin is relative to its
            mean (never chosen from the data).
        measure: a per-seed measure of the report (``final_error``, ``error_at``, ...).
        envs: the environments (empty: every one where both groups ran).
        test_sets: the test sets (empty: all).
        episode: the evaluation episode, for ``error_at``.
        direction: ``lower`` (the learner's values below the reference's), ``higher`` or
            ``different`` (two-sided); ignored with a margin.
        margin: non-inferiority: H0 "the learner is worse by at least margin × the reference's
            mean" (log10 values: by log10(1 + margin)); None: a test of ``direction``.
        log10: test log10 of the values (errors floored at 1e-12): ratios, not differences.
        test: ``welch`` (Welch's t-test), ``permutation`` (exact permutation test of the mean
            difference) or ``mannwhitney`` (exact Mann-Whitney U); a margin is tested with
            Welch's, or a shifted permutation test with ``permutation``.
    """

    name: str
    family: str
    learner: str
    reference: str
    measure: str
    envs: tuple[str, ...] = ()
    test_sets: tuple[str, ...] = ()
    episode: int | None = None
    direction: str = "lower"
    margin: float | None = None
    log10: bool = False
    test: str = "welch"

    @property
    def claim(self) -> str:
        """What the hypothesis claims, in words."""
        scale = "log10 " if self.log10 else ""
        if self.margin is not None:
            margin = f"at margin {self.margin:g}"
            return f"{self.learner} non-inferior to {self.reference} {margin} ({scale}{self.measure})"
        return f"{self.learner} {self.direction} than {self.reference} ({scale}{self.measure})"


def _names(value: Any, key: str, where: str) -> tuple[str, ...]:
    if value is None:
        return ()
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        raise ConfigError(f"{where}: {key} must be a name or a list of names, not {value!r}")
    return tuple(value)


def _one(data: Any, index: int) -> Hypothesis:
    where = f"hypothesis {index + 1}"
    if not isinstance(data, dict):
        raise ConfigError(f"{where} must be an object with learner, reference, measure and family")
    unknown = [k for k in data if k not in HYPOTHESIS_KEYS]
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; valid: {', '.join(HYPOTHESIS_KEYS)}")
    for key in ("learner", "reference", "measure", "family"):
        if not isinstance(data.get(key), str) or not data[key]:
            raise ConfigError(f"{where} needs {key!r} (a name)")
    direction, test = data.get("direction", "lower"), data.get("test", "welch")
    if direction not in DIRECTIONS:
        raise ConfigError(f"{where}: direction must be one of {', '.join(DIRECTIONS)}, not {direction!r}")
    if test not in TESTS:
        raise ConfigError(f"{where}: test must be one of {', '.join(TESTS)}, not {test!r}")
    margin = data.get("margin")
    ok = margin is None or (
        isinstance(margin, (int, float)) and not isinstance(margin, bool) and 0 < margin < math.inf
    )
    if not ok:
        raise ConfigError(f"{where}: margin must be a positive number, not {margin!r}")
    if margin is not None and test == "mannwhitney":
        raise ConfigError(f"{where}: a non-inferiority margin is tested with welch or permutation")
    episode = data.get("episode")
    if episode is not None and (not isinstance(episode, int) or isinstance(episode, bool) or episode < 0):
        raise ConfigError(f"{where}: episode must be a non-negative integer, not {episode!r}")
    if (data["measure"] == "error_at") != (episode is not None):
        raise ConfigError(f"{where}: the measure error_at, and only it, needs an episode")
    if not isinstance(data.get("log10", False), bool):
        raise ConfigError(f"{where}: log10 must be true or false")
    if data["learner"] == data["reference"]:
        raise ConfigError(f"{where}: the learner and its reference are the same group")
    return Hypothesis(
        name=str(data.get("name") or f"H{index + 1}"),
        family=data["family"],
        learner=data["learner"],
        reference=data["reference"],
        measure=data["measure"],
        envs=_names(data.get("env"), "env", where),
        test_sets=_names(data.get("test_sets"), "test_sets", where),
        episode=episode,
        direction=direction,
        margin=None if margin is None else float(margin),
        log10=data.get("log10", False),
        test=test,
    )


def parse_hypotheses(data: Any) -> list[Hypothesis]:
    """The hypotheses of a JSON list (or an object with a ``hypotheses`` list), each checked.

    Raises:
        ConfigError: naming the first malformed hypothesis and what is wrong.
    """
    if isinstance(data, dict):
        extra = sorted(set(data) - {"hypotheses"})
        if extra or "hypotheses" not in data:
            said = "; ".join(
                (["no key 'hypotheses'"] if "hypotheses" not in data else [])
                + ([f"unknown key(s) {extra}"] if extra else [])
            )
            raise ConfigError(f'hypotheses: an object must hold only the list "hypotheses" ({said})')
        data = data["hypotheses"]
    if not isinstance(data, list):
        raise ConfigError("hypotheses must be a list of objects")
    hypotheses = [_one(item, i) for i, item in enumerate(data)]
    names = [h.name for h in hypotheses]
    twice = next((n for n in names if names.count(n) > 1), None)
    if twice is not None:
        raise ConfigError(f"two hypotheses are named {twice!r}")
    return hypotheses


def read_hypotheses(sweep_dir: str | Path, path: str | Path | None = None) -> list[Hypothesis]:
    """The hypotheses of ``path`` (a JSON file) when given, else those declared in the sweep's
    spec (``SWEEP_DIR/sweep.json``'s ``spec.hypotheses``; none for a sweep without)."""
    if path is not None:
        return parse_hypotheses(read_json(Path(path), "hypotheses file"))
    record = Path(sweep_dir) / "sweep.json"
    if not record.is_file():
        return []
    try:
        spec = json.loads(record.read_text()).get("spec", {})
    except (OSError, ValueError, AttributeError):
        return []
    return parse_hypotheses(spec.get("hypotheses", [])) if isinstance(spec, dict) else []


def _values(per_seed: pd.DataFrame, h: Hypothesis) -> pd.DataFrame:
    rows = per_seed[per_seed["measure"] == h.measure]
    if h.episode is not None:
        rows = rows[rows["episode"] == h.episode]
    if h.envs:
        rows = rows[rows["env"].isin(h.envs)]
    if h.test_sets:
        rows = rows[rows["subspace"].isin(h.test_sets)]
    return rows


def _check_names(per_seed: pd.DataFrame, hypotheses: list[Hypothesis]) -> None:
    groups, measures = set(per_seed["group"]), set(per_seed["measure"])
    for h in hypotheses:
        for group in (h.learner, h.reference):
            if group not in groups:
                raise ConfigError(
                    f"hypothesis {h.name}: no group {group!r}; groups: {', '.join(sorted(groups))}"
                )
        if h.measure not in measures:
            raise ConfigError(
                f"hypothesis {h.name}: no measure {h.measure!r} in this report; measures: "
                f"{', '.join(sorted(measures))}"
            )
        known = set(per_seed["subspace"])
        missing = [t for t in h.test_sets if t not in known]
        if missing:
            raise ConfigError(
                f"hypothesis {h.name}: no test set {missing[0]!r}; test sets: {', '.join(sorted(known))}"
            )


def _transform(values: np.ndarray, h: Hypothesis) -> np.ndarray:
    """The values tested: log10 when declared, negated where higher is better (so that the
    tests below read "lower is better")."""
    if h.log10:
        values = np.log10(np.maximum(values, 1e-12))
    return -values if h.measure in HIGHER_IS_BETTER else values


def _test(a: np.ndarray, b: np.ndarray, h: Hypothesis) -> tuple[float, float]:
    """(statistic, p) of one hypothesis on one test set (values as :func:`_transform` gives)."""
    if h.margin is not None:
        log = h.log10 or h.measure in LOG_MEASURES
        delta = math.log10(1 + h.margin) if log else h.margin * abs(float(b.mean()))
        if h.test == "permutation":
            if noninferiority_test(a, b, delta).status == "untested":
                return math.nan, math.nan
            return permutation_test(a - delta, b, "less")
        return tuple(noninferiority_test(a, b, delta)[:2])
    flip = {"less": "greater", "greater": "less"}
    alternative = DIRECTIONS[h.direction]
    if h.measure in HIGHER_IS_BETTER and alternative in flip:  # values negated
        alternative = flip[alternative]
    if h.test == "welch":
        if min(len(a), len(b)) < 2 or (np.ptp(a) == 0 and np.ptp(b) == 0):
            return math.nan, math.nan
        result = _quiet(stats.ttest_ind, a, b, equal_var=False, alternative=alternative)
        return float(result.statistic), float(result.pvalue)
    if h.test == "permutation":
        return permutation_test(a, b, alternative)
    return mann_whitney(a, b, alternative)


def _rows(per_seed: pd.DataFrame, h: Hypothesis) -> list[dict]:
    rows = []
    for (env, episode, subspace), part in _values(per_seed, h).groupby(
        ["env", "episode", "subspace"], sort=False
    ):
        raw = {
            g: part.loc[part["group"] == g, "value"].to_numpy(dtype=float) for g in (h.learner, h.reference)
        }
        if not (len(raw[h.learner]) and len(raw[h.reference])):
            continue
        a, b = (_transform(raw[g], h) for g in (h.learner, h.reference))
        statistic, p = _test(a, b, h)
        shown = np.log10(np.maximum(raw[h.learner], 1e-12)) if h.log10 else raw[h.learner]
        low, high, _ = mean_interval(shown)
        reference = np.log10(np.maximum(raw[h.reference], 1e-12)) if h.log10 else raw[h.reference]
        rows.append(
            {
                "hypothesis": h.name,
                "family": h.family,
                "env": env,
                "measure": h.measure,
                "episode": int(episode),
                "subspace": subspace,
                "learner": h.learner,
                "reference": h.reference,
                "claim": h.claim,
                "test": h.test,
                "log10": h.log10,
                "n_learner": len(a),
                "n_reference": len(b),
                "mean_learner": float(shown.mean()),
                "mean_reference": float(reference.mean()),
                "ci_low": low,
                "ci_high": high,
                "hedges_g": hedges_g(shown, reference),
                "statistic": statistic,
                "p": p,
            }
        )
    return rows


def confirm_hypotheses(
    per_seed: pd.DataFrame, hypotheses: list[Hypothesis], alpha: float = ALPHA
) -> pd.DataFrame:
    """Every declared hypothesis tested on every environment × test set it covers, with Holm's
    correction inside its family (``family_size`` tests: the defined ones of all its
    hypotheses) and a verdict: ``"supported"`` where the family's Holm p < ``alpha``, ``"not
    supported"`` otherwise (absence of evidence, not evidence against), ``"untested"`` where the
    test is undefined (too few seeds, constant groups, a margin below the resolution).

    Raises:
        ConfigError: a hypothesis names a group, measure or test set the report does not have.
    """
    _check_names(per_seed, hypotheses)
    table = pd.DataFrame([r for h in hypotheses for r in _rows(per_seed, h)], columns=HYPOTHESIS_COLUMNS[:-3])
    table["family_size"] = 0
    table["p_holm"] = math.nan
    for _, part in table.groupby("family", sort=False):
        table.loc[part.index, "p_holm"] = holm(part["p"])
        table.loc[part.index, "family_size"] = int(part["p"].notna().sum())
    verdict = pd.Series("not supported", index=table.index).where(~(table["p_holm"] < alpha), "supported")
    table["verdict"] = verdict.where(table["p"].notna(), "untested")
    return table[HYPOTHESIS_COLUMNS]


def verdict_lines(table: pd.DataFrame, hypotheses: list[Hypothesis]) -> list[str]:
    """One line per hypothesis: its family and its verdict on each environment × test set."""
    lines = []
    for h in hypotheses:
        rows = table[table["hypothesis"] == h.name]
        size = int(rows["family_size"].max()) if len(rows) else 0
        parts = [
            f"{r.subspace}{'' if len(set(rows['env'])) == 1 else f' ({r.env})'}: {r.verdict}"
            + ("" if math.isnan(r.p_holm) else f" (Holm p {r.p_holm:.3g})")
            for r in rows.itertuples()
        ]
        found = "; ".join(parts) if parts else "untested (no values)"
        lines.append(f"{h.name} [family {h.family}, {size} tests]: {h.claim}: {found}")
    return lines


def mark_families(pairs: pd.DataFrame, hypotheses: list[Hypothesis]) -> pd.DataFrame:
    """``comparisons.csv``'s rows covered by a declared hypothesis get its family in ``family``;
    the others stay ``exploratory`` and their Benjamini-Hochberg p-values are computed over the
    exploratory rows alone."""
    from saht.studies.report.statistics import benjamini_hochberg

    pairs = pairs.copy()
    for h in hypotheses:
        same = (pairs["measure"] == h.measure) & (
            ((pairs["learner_a"] == h.learner) & (pairs["learner_b"] == h.reference))
            | ((pairs["learner_a"] == h.reference) & (pairs["learner_b"] == h.learner))
        )
        if h.episode is not None:
            same &= pairs["episode"] == h.episode
        if h.envs:
            same &= pairs["env"].isin(h.envs)
        if h.test_sets:
            same &= pairs["subspace"].isin(h.test_sets)
        pairs.loc[same, "family"] = h.family
    exploratory = pairs["family"] == "exploratory"
    for test in ("welch", "mannwhitney"):
        pairs[f"{test}_p_bh"] = math.nan
        pairs.loc[exploratory, f"{test}_p_bh"] = benjamini_hochberg(pairs.loc[exploratory, f"{test}_p"])
    bh = pairs["welch_p_bh"]
    lower = pairs["learner_a"].where(pairs["mean_a"] < pairs["mean_b"], pairs["learner_b"]) + " lower"
    verdict = lower.where(bh < ALPHA, "no discovery").where(bh.notna(), "untested")
    pairs["exploratory"] = verdict.where(exploratory, "confirmatory: see hypotheses.csv")
    return pairs
