"""Declared hypotheses and the tests a reviewer can trust: Holm inside a family (a true effect
survives a family of 5, not one of 500), exact small-sample tests that can reject at n = 5,
Student-t intervals that keep 95 % at n = 5, constants reported as constant, and
non-inferiority that says "untested" when it cannot say anything."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from saht.core.errors import ConfigError
from saht.studies.report.hypotheses import confirm_hypotheses, mark_families, parse_hypotheses, verdict_lines
from saht.studies.report.statistics import (
    benjamini_hochberg,
    comparisons,
    hedges_g,
    mann_whitney,
    mean_interval,
    noninferiority_test,
    permutation_test,
)


def _per_seed(samples: dict[tuple[str, str], np.ndarray], measure: str = "final_error") -> pd.DataFrame:
    """A per-seed table: ``samples[(group, test set)]`` the values of its seeds."""
    rows = [
        {
            "env": "toy",
            "learner": group,
            "group": group,
            "seed": seed,
            "measure": measure,
            "episode": 100,
            "subspace": test_set,
            "value": float(v),
        }
        for (group, test_set), values in samples.items()
        for seed, v in enumerate(values)
    ]
    return pd.DataFrame(rows)


def _effect_of_g(g: float, n: int, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Two normal samples of n, standardised so that Hedges' g of b against a is exactly g."""
    rng = np.random.default_rng(seed)
    a, b = (rng.normal(size=n) for _ in range(2))
    a, b = ((x - x.mean()) / x.std(ddof=1) for x in (a, b))
    correction = 1 - 3 / (4 * 2 * n - 9)
    return 0.5 + 0.01 * a, 0.5 + 0.01 * (b - g / correction)


def _family(true_effect: tuple[np.ndarray, np.ndarray], size: int) -> pd.DataFrame:
    """A family of ``size`` test sets: the first with the true effect, the others null data."""
    rng = np.random.default_rng(11)
    samples = {("learner", "t0"): true_effect[1], ("reference", "t0"): true_effect[0]}
    for k in range(1, size):
        samples[("learner", f"t{k}")] = 0.5 + 0.01 * rng.normal(size=len(true_effect[0]))
        samples[("reference", f"t{k}")] = 0.5 + 0.01 * rng.normal(size=len(true_effect[0]))
    return _per_seed(samples)


DECLARED = [{"family": "claim", "learner": "learner", "reference": "reference", "measure": "final_error"}]


def test_a_true_effect_of_g_2_at_n_10_holds_in_a_family_of_5_not_of_500():
    a, b = _effect_of_g(2.0, 10)
    assert hedges_g(b, a) == pytest.approx(-2.0)
    hypotheses = parse_hypotheses([{**DECLARED[0], "direction": "different"}])  # two-sided Welch
    small = confirm_hypotheses(_family((a, b), 5), hypotheses)
    large = confirm_hypotheses(_family((a, b), 500), hypotheses)
    first = [t[t["subspace"] == "t0"].iloc[0] for t in (small, large)]
    assert first[0].p == first[1].p < 0.001  # the same data, the same raw p
    assert first[0].family_size == 5 and first[1].family_size == 500
    assert first[0].verdict == "supported" and first[0].p_holm < 0.05
    assert first[1].verdict == "not supported" and first[1].p_holm >= 0.05
    lines = verdict_lines(small, hypotheses)
    assert len(lines) == 1 and lines[0].startswith("H1 [family claim, 5 tests]")


def test_exact_small_sample_tests_can_reject_at_n_5_in_a_family_of_5():
    a, b = np.arange(5) * 0.01 + 0.2, np.arange(5) * 0.01 + 0.5  # a entirely below b
    assert permutation_test(a, b)[1] == pytest.approx(2 / 252)
    assert mann_whitney(a, b)[1] == pytest.approx(2 / 252)
    tied_a, tied_b = np.array([0.2, 0.2, 0.3, 0.3, 0.3]), np.array([0.5, 0.5, 0.6, 0.6, 0.7])
    assert mann_whitney(tied_a, tied_b)[1] == pytest.approx(2 / 252)  # exact with ties too
    assert stats.mannwhitneyu(tied_a, tied_b, method="asymptotic").pvalue > 2 / 252
    for test in ("permutation", "mannwhitney"):
        declared = [{**DECLARED[0], "test": test}]
        samples = {("learner", f"t{k}"): a for k in range(5)} | {("reference", f"t{k}"): b for k in range(5)}
        table = confirm_hypotheses(_per_seed(samples), parse_hypotheses(declared))
        assert (table["family_size"] == 5).all() and (table["verdict"] == "supported").all()
        assert table["p_holm"].max() == pytest.approx(5 / 252)  # one-sided: 1/252 × 5


def test_student_t_intervals_keep_95_percent_at_n_5():
    rng = np.random.default_rng(0)
    samples = rng.normal(0.3, 0.05, size=(2000, 5))
    covered = [low <= 0.3 <= high for low, high, _ in map(mean_interval, samples)]
    assert np.mean(covered) >= 0.93
    assert mean_interval(np.full(5, 0.25)) == (0.25, 0.25, "constant")
    assert mean_interval([0.4])[2] == "single seed"


def test_noninferiority_on_identical_constants_is_untested():
    result = noninferiority_test(np.ones(10), np.ones(10), 0.1)
    assert result.status == "untested" and math.isnan(result.pvalue)
    assert noninferiority_test(np.full(5, 0.2), np.full(5, 0.2 + 1e-12), 1e-12).status == "untested"
    tested = noninferiority_test(np.linspace(0.2, 0.21, 5), np.linspace(0.2, 0.21, 5), 0.02)
    assert tested.status == "tested" and tested.pvalue < 0.05
    table = comparisons(_per_seed({("x", "t"): np.ones(5), ("y", "t"): np.ones(5)}))
    assert table["noninferiority"].tolist() == ["untested"]


def test_noninferiority_reference_comes_from_the_hypothesis():
    worse, better = np.linspace(0.30, 0.31, 6), np.linspace(0.20, 0.21, 6)
    samples = {("learner", "t"): worse, ("reference", "t"): better}
    declared = [{**DECLARED[0], "margin": 0.1}]
    table = confirm_hypotheses(_per_seed(samples), parse_hypotheses(declared))
    assert table["reference"].tolist() == ["reference"] and table["verdict"].tolist() == ["not supported"]
    swapped = [{**declared[0], "learner": "reference", "reference": "learner"}]
    table = confirm_hypotheses(_per_seed(samples), parse_hypotheses(swapped))
    assert table["verdict"].tolist() == ["supported"]  # the better one is non-inferior


def test_log10_hypotheses_test_ratios():
    a, b = np.array([1e-3, 2e-3, 1.5e-3, 1.2e-3]), np.array([1e-2, 2e-2, 1.5e-2, 1.3e-2])
    samples = {("learner", "t"): a, ("reference", "t"): b}
    table = confirm_hypotheses(_per_seed(samples), parse_hypotheses([{**DECLARED[0], "log10": True}]))
    expected = stats.ttest_ind(np.log10(a), np.log10(b), equal_var=False, alternative="less").pvalue
    assert table["p"].iloc[0] == pytest.approx(expected)
    assert table["mean_learner"].iloc[0] == pytest.approx(np.log10(a).mean())


def test_comparisons_outside_the_families_are_exploratory_with_bh():
    np.testing.assert_allclose(benjamini_hochberg([0.01, 0.04, 0.03, 0.005]), [0.02, 0.04, 0.04, 0.02])
    a, b = _effect_of_g(2.0, 10)
    per_seed = _family((a, b), 3)
    pairs = mark_families(comparisons(per_seed), parse_hypotheses([{**DECLARED[0], "test_sets": ["t0"]}]))
    assert pairs["family"].tolist() == ["claim", "exploratory", "exploratory"]
    assert math.isnan(pairs["welch_p_bh"].iloc[0])
    np.testing.assert_allclose(pairs["welch_p_bh"].iloc[1:], benjamini_hochberg(pairs["welch_p"].iloc[1:]))


@pytest.mark.parametrize(
    ("declared", "message"),
    [
        ([{"learner": "a", "reference": "b", "measure": "final_error"}], "needs 'family'"),
        ([{**DECLARED[0], "direction": "worse"}], "direction must be one of"),
        ([{**DECLARED[0], "margin": -1}], "margin must be a positive number"),
        ([{**DECLARED[0], "measure": "error_at"}], "needs an episode"),
        ([{**DECLARED[0], "colour": "red"}], "unknown key 'colour'"),
        ({"hypotheses": 3}, "must be a list"),
        ({"hypotheses": DECLARED, "note": "x"}, r"unknown key\(s\) \['note'\]"),
        ({"hypothesis": DECLARED}, "no key 'hypotheses'"),
    ],
)
def test_malformed_hypotheses_are_refused_in_one_line(declared, message):
    with pytest.raises(ConfigError, match=message):
        parse_hypotheses(declared)


def test_a_hypothesis_naming_an_unknown_group_is_refused():
    per_seed = _per_seed({("learner", "t"): np.ones(3), ("other", "t"): np.ones(3)})
    with pytest.raises(ConfigError, match="no group 'reference'"):
        confirm_hypotheses(per_seed, parse_hypotheses(DECLARED))


def test_a_sweep_spec_declares_hypotheses_that_the_report_reads(tmp_path):
    import json

    from saht.studies.report.hypotheses import read_hypotheses
    from saht.studies.sweep import SweepSpec

    base = {"env": "simple-arm", "learners": ["random", "sagg-riac"], "seeds": "0-1", "episodes": 10}
    assert "hypotheses" not in SweepSpec.from_dict(base).to_dict()  # none: sweep.json as before
    declared = [{**DECLARED[0], "learner": "sagg-riac", "reference": "random", "test": "permutation"}]
    spec = SweepSpec.from_dict({**base, "hypotheses": declared})
    assert spec.to_dict()["hypotheses"] == declared
    (tmp_path / "sweep.json").write_text(json.dumps({"spec": spec.to_dict()}))
    (hypothesis,) = read_hypotheses(tmp_path)
    assert (hypothesis.name, hypothesis.learner, hypothesis.test) == ("H1", "sagg-riac", "permutation")
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"hypotheses": [{**DECLARED[0], "family": "other"}]}))
    assert [h.family for h in read_hypotheses(tmp_path, other)] == ["other"]  # the file replaces
    with pytest.raises(ConfigError, match="hypothesis 1: direction"):
        SweepSpec.from_dict({**base, "hypotheses": [{**declared[0], "direction": "up"}]})
