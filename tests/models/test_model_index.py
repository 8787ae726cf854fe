"""Property tests: the models' k-d tree index answers as the memory's grid index and the brute-force
reference, bit for bit (distances and indices, ties by insertion index), and keeps the same state."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from saht.core.memory import NearestNeighbourIndex
from saht.core.memory_reference import nearest_batch
from saht.learners.models.fit_kernels import fit_neighbourhoods
from saht.learners.models.knn import ModelIndex

KINDS = ("random", "clustered", "duplicates")


def _points(rng: np.random.Generator, kind: str, n: int, dim: int) -> np.ndarray:
    if kind == "random":
        return rng.standard_normal((n, dim))
    if kind == "clustered":
        centres = rng.random((3, dim))
        return centres[rng.integers(3, size=n)] + rng.normal(0.0, 0.01, (n, dim))
    return np.round(rng.random((n, dim)) * 3) / 3  # few distinct values: many exact ties


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    dim=st.integers(1, 7),
    kind=st.sampled_from(KINDS),
    n=st.integers(1, 1500),
    seed=st.integers(0, 2**32 - 1),
    chunk=st.integers(1, 400),
    k=st.integers(1, 25),
)
def test_tree_answers_as_the_grid_and_the_reference_as_the_model_grows(dim, kind, n, seed, chunk, k):
    rng = np.random.default_rng(seed)
    points = _points(rng, kind, n, dim)
    tree = ModelIndex(dim, min_buffer=64, max_buffer=2048, rebuild_factor=2.0)
    grid = NearestNeighbourIndex(dim, min_buffer=64, max_buffer=2048, rebuild_factor=2.0)
    for start in range(0, n, chunk):
        tree.extend(points[start : start + chunk])
        grid.extend(points[start : start + chunk])
        stored = tree.points[rng.integers(len(tree), size=3)]
        queries = np.vstack([rng.standard_normal((3, dim)), stored])  # fresh points and ties at 0
        found = tree.query_batch(queries, k)
        for expected in (
            grid.query_batch(queries, k),
            nearest_batch(tree.points, queries, min(k, len(tree))),
        ):
            assert found[0].tobytes() == expected[0].tobytes()
            assert found[1].tolist() == expected[1].tolist()
        single = tree.query_batch(queries[0], k)
        assert single[1].tolist() == found[1][:1].tolist()
    assert str(tree.state()) == str(grid.state())


def test_tree_is_rebuilt_after_loading_a_state():
    rng = np.random.default_rng(3)
    tree = ModelIndex(4)
    tree.extend(rng.standard_normal((900, 4)))
    q = rng.standard_normal((5, 4))
    before = tree.query_batch(q, 7)
    loaded = ModelIndex(4)
    loaded.load_state(tree.state())
    after = loaded.query_batch(q, 7)
    assert before[0].tobytes() == after[0].tobytes() and before[1].tolist() == after[1].tolist()


def test_non_finite_points_fall_back_to_the_reference():
    tree = ModelIndex(3)
    points = np.arange(30.0).reshape(10, 3)
    points[4, 1] = np.inf
    tree.extend(points)
    found = tree.query_batch(np.zeros((1, 3)), 3)
    assert found[1].tolist() == nearest_batch(points, np.zeros((1, 3)), 3)[1].tolist()


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    dim=st.integers(3, 6),
    kind=st.sampled_from(KINDS),
    n=st.integers(1, 900),
    seed=st.integers(0, 2**32 - 1),
    k=st.integers(1, 14),
    exclude_self=st.booleans(),
    residual=st.booleans(),
)
def test_fused_query_and_fit_equal_the_two_calls(dim, kind, n, seed, k, exclude_self, residual):
    rng = np.random.default_rng(seed)
    tree = ModelIndex(dim, min_buffer=64, max_buffer=2048, rebuild_factor=2.0)
    tree.extend(_points(rng, kind, n, dim))
    outputs = rng.standard_normal((n, 2))
    z = np.vstack([rng.standard_normal((2, dim)), tree.points[rng.integers(n, size=3)]])
    far, b, a, r = tree.query_fit(z, k, exclude_self, outputs, 1e-3, residual)
    dist, idx = tree.query_batch(z, k)
    if exclude_self and idx.shape[1] > 1:
        dist, idx = dist[:, 1:], idx[:, 1:]
    expected = fit_neighbourhoods(tree.points, outputs, idx, z, 1e-3, residual)
    assert far.tobytes() == dist[:, -1].tobytes()
    for got, want in zip((b, a, r), expected, strict=True):
        assert got.tobytes() == want.tobytes()


def test_fused_query_declines_where_the_tree_does_not_answer():
    plane = ModelIndex(2)
    plane.extend(np.random.default_rng(0).random((50, 2)))
    assert plane.query_fit(np.zeros((1, 2)), 5, False, np.zeros((50, 1)), 1e-3, True) is None
    assert ModelIndex(3).query_fit(np.zeros((1, 3)), 5, False, np.zeros((0, 1)), 1e-3, True) is None
