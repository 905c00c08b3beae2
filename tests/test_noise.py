"""The loop's noise generator (:mod:`hydroservo.simulation.noise`) against NumPy's legacy
``RandomState`` stream and numba's ``np.random``, bit for bit, and what that gives a run."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

import hydroservo as hs
from hydroservo.simulation import noise
from hydroservo.simulation.noise import kernel_seed


# not cached: numba's cache of a test function does not notice a change in the package code it
# inlines, and a stale copy's symbols would then serve the package's loop in the same process
@njit
def draws(seed, n):
    state, spare = noise.seeded(seed)
    out = np.empty(n)
    for i in range(n):
        out[i] = noise.standard_normal(state, spare)
    return out


@njit(cache=True)
def numba_draws(seed, n):
    np.random.seed(seed)
    out = np.empty(n)
    for i in range(n):
        out[i] = np.random.standard_normal()
    return out


# 0 and 2³²−1: the ends of the seed range; 5,000 draws cross several twists of the 624 words
@pytest.mark.parametrize("seed", [0, 1, 12345, 2**31 + 7, 2**32 - 1])
def test_the_stream_is_numpys_legacy_stream(seed):
    ours = draws(seed, 5001)  # odd: the last draw is the first of a pair
    assert np.array_equal(ours, np.random.RandomState(seed).standard_normal(5001))
    assert np.array_equal(ours, numba_draws(seed, 5001))


def test_seeding_again_restarts_the_stream_and_the_kept_normal_is_dropped():
    a = draws(7, 3)
    assert np.array_equal(draws(7, 3), a)
    assert not np.array_equal(draws(8, 3), a)


def test_the_moments_are_a_standard_normals():
    z = draws(3, 200_000)
    assert abs(z.mean()) < 5 * (1 / np.sqrt(z.size))  # 5 σ of the mean
    assert abs(z.std() - 1.0) < 5 * np.sqrt(0.5 / z.size)


def test_a_runs_noise_is_its_seeds_whatever_thread_runs_it():
    """y_meas − y is noise_std times the stream of the run's kernel seed, in a batch on two
    threads as in a single run."""
    kw = dict(duration=0.5, noise_std=1e-6)
    batch = hs.simulate_batch(hs.PlantParams(), hs.PID(), "sine2", seeds=range(6), threads=2, keep="series", **kw)
    for i in range(6):
        run = batch[i]
        one = hs.simulate(hs.PlantParams(), hs.PID(), "sine2", seed=i, **kw)
        assert np.array_equal(run.y_meas, one.y_meas)
        expected = one.x[:, 0] + 1e-6 * draws(kernel_seed(i), one.y_meas.size)
        assert np.array_equal(one.y_meas, expected)
