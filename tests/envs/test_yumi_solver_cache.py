"""The YuMi solver's caches of reset-state runs change no demonstration."""

import numpy as np
import pytest

import saht


def _same(a, b) -> bool:
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.shape == b.shape and a.tobytes() == b.tobytes()
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


@pytest.mark.parametrize(
    ("kind", "subspace"), [("policy", "sound2"), ("procedure", "object1"), ("procedure", "sound2")]
)
def test_cached_solver_gives_the_uncached_demonstrations(monkeypatch, kind, subspace):
    cached, uncached = saht.make("yumi-table"), saht.make("yumi-table")
    cold = uncached.solver
    monkeypatch.setattr(cold, "_is_start", lambda state: False)
    original = cold._placement_base

    def fresh(points, o1, o2):
        cold._placement_terms.clear()
        return original(points, o1, o2)

    monkeypatch.setattr(cold, "_placement_base", fresh)
    ask = f"{kind}_demonstrations"
    warm = getattr(cached, ask)(subspace, 3, 11)
    assert cached.solver._start_press or cached.solver._start_touch or cached.solver._placement_terms
    assert _same(warm, getattr(uncached, ask)(subspace, 3, 11))
    assert not cold._start_press


def test_one_point_can_touch_equals_the_vectorised_test():
    solver = saht.make("yumi-table").solver
    rng = np.random.default_rng(2)
    low, high = np.array(solver.env.play_low), np.array(solver.env.play_high)
    points = np.concatenate(
        [rng.uniform(low - 0.03, high + 0.03, (3000, 2)), low + np.round(rng.random((500, 2)) * 90) * 0.005]
    )
    assert solver.can_touch(points).tolist() == [bool(solver.can_touch(p)[0]) for p in points]
