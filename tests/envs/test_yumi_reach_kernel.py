"""The compiled trilinear reach-map projection against its plain numpy reference."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from saht.envs.yumi import YumiTable
from saht.envs.yumi.reach import rollout_tips, rollout_tips_reference, trilinear, trilinear_reference


@pytest.fixture(scope="module")
def reach_map():
    return YumiTable().reach_map


def _arguments(rm, points):
    return (
        points,
        rm.low,
        rm.high,
        rm.low,
        rm.spacing,
        rm._last_cell,
        rm._strides_flat,
        rm._cell_tips,
    )


@settings(max_examples=200, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    arrays(np.float64, st.tuples(st.integers(1, 40), st.just(3)), elements=st.floats(-2.0, 2.0)),
)
def test_compiled_projection_equals_the_reference_bit_for_bit(reach_map, points):
    """Inside, outside and on the faces of the box: the same numbers."""
    args = _arguments(reach_map, points)
    assert np.array_equal(trilinear(*args), trilinear_reference(*args))


def test_projection_on_the_far_faces_equals_the_reference(reach_map):
    rng = np.random.default_rng(3)
    points = rng.uniform(reach_map.low, reach_map.high, (300, 3))
    points[::3] = np.where(rng.random((100, 3)) < 0.5, reach_map.high, points[::3])
    args = _arguments(reach_map, points)
    assert np.array_equal(trilinear(*args), trilinear_reference(*args))
    assert np.array_equal(reach_map.project(points), trilinear_reference(*args))


@pytest.fixture(scope="module")
def env():
    return YumiTable()


@settings(max_examples=100, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.integers(0, 2**32 - 1), st.floats(-0.5, 0.5))
def test_compiled_rollout_equals_the_reference_bit_for_bit(env, seed, floor_shift):
    """A primitive's DMP path through the map and above the table: the same numbers."""
    rng = np.random.default_rng(seed)
    primitive = env.policy_space.sample(rng, 1)[0] * rng.uniform(0.5, 3.0)  # also outside the box
    start = rng.uniform(env.reach_map.low, env.reach_map.high)
    dmp, rm = env.dmp, env.reach_map
    args = (dmp.response, dmp._packed_order, start, primitive, env.table_height + floor_shift)
    box = (*env._map_box, rm.low, rm.spacing, rm._last_cell, rm._strides_flat, rm._cell_tips)
    expected = rollout_tips_reference(*args, *box)
    assert np.array_equal(rollout_tips(*args, *box), expected)
    if floor_shift == 0.0:
        assert np.array_equal(rm._rollout_in(dmp, start, primitive, env.table_height, env._map_box), expected)
