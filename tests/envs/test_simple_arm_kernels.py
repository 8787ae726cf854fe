"""The simple arm's compiled forward kinematics and hand noise equal their plain-Python
references bit for bit (fixed summation order, counter-based noise)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from saht.envs import simple_arm
from saht.envs.simple_arm import SimpleArm, hand_reference, noise_key, observed_hand_reference

angles_and_lengths = st.integers(1, 60).flatmap(
    lambda n: st.tuples(
        st.lists(st.floats(-np.pi, np.pi), min_size=n, max_size=n),
        st.lists(st.floats(0.0, 1.0), min_size=n, max_size=n),
    )
)


@settings(max_examples=200, deadline=None)
@given(angles_and_lengths)
def test_hand_equals_reference(pair):
    angles, lengths = (np.array(v, dtype=float) for v in pair)
    assert simple_arm._hand(angles, lengths) == hand_reference(angles, lengths)
    rows = np.vstack([angles, angles[::-1]])
    expected = np.array([hand_reference(row, lengths) for row in rows])
    assert np.array_equal(simple_arm._hands(rows, lengths), expected)


@settings(max_examples=200, deadline=None)
@given(
    angles_and_lengths,
    st.floats(0.0, 1.0),
    st.integers(0, 2**63 - 1),
    st.integers(0, 10**6).map(lambda k: 2 * k),
)
def test_observed_hand_equals_reference(pair, noise, seed, draw):
    angles, lengths = (np.array(v, dtype=float) for v in pair)
    key = noise_key(seed)
    fast = simple_arm._observed_hand(angles, lengths, noise, key, draw)
    assert np.array_equal(fast, observed_hand_reference(angles, lengths, noise, key, draw))


def test_execute_draws_fresh_noise_and_reset_restarts_it():
    env = SimpleArm(n_joints=3, noise=0.1)
    env.reset(seed=7)
    first, second = (env.execute(np.zeros(3))["hand"] for _ in range(2))
    assert not np.array_equal(first, second)
    env.reset(seed=7)
    assert np.array_equal(env.execute(np.zeros(3))["hand"], first)
    expected = observed_hand_reference(np.zeros(3), env.lengths, 0.1, noise_key(7), 2)
    assert np.array_equal(env.execute(np.zeros(3))["hand"], expected)


def test_noise_is_standard_normal_in_distribution():
    draws = np.array(
        [observed_hand_reference(np.zeros(1), np.zeros(1), 1.0, noise_key(3), 2 * k) for k in range(4000)]
    )
    assert abs(draws.mean()) < 0.05 and abs(draws.std() - 1.0) < 0.05
