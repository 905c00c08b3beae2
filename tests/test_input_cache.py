"""simulation.inputs: the analytic inputs remembered across calls (least recently used first
out, within a byte budget), shared read-only, and the same values as a fresh evaluation."""

from __future__ import annotations

import numpy as np
import pytest

import hydroservo as hs
from hydroservo.simulation import inputs


@pytest.fixture
def empty_caches(monkeypatch):
    monkeypatch.setattr(inputs, "_reference_cache", {})
    monkeypatch.setattr(inputs, "_table_cache", {})
    return inputs


def test_a_recently_used_entry_survives_and_the_budget_holds(empty_caches, monkeypatch):
    made = []

    def make(n):
        def f():
            made.append(n)
            return np.zeros(n)
        return f

    cache = {}
    monkeypatch.setattr(inputs, "_CACHE_BUDGET_BYTES", 3 * 800)
    for key in ("a", "b", "c"):
        inputs._cached(cache, key, make(100))  # 800 bytes each: the budget full
    inputs._cached(cache, "a", make(100))  # a hit: "a" is now the most recently used
    inputs._cached(cache, "d", make(100))  # evicts the least recently used, "b"
    assert list(cache) == ["c", "a", "d"] and made == [100, 100, 100, 100]
    inputs._cached(cache, "b", make(100))
    assert made[-1] == 100 and len(made) == 5 and "c" not in cache
    assert sum(a.nbytes for a in cache.values()) <= inputs._CACHE_BUDGET_BYTES
    assert not cache["a"].flags.writeable


def test_distinct_sampling_periods_are_each_evaluated_once(empty_caches):
    """The fairness study's pattern: many sampling periods, each visited once per controller."""
    ref = hs.reference("sine2")
    dts = [5e-4 * (1 + 0.01 * i) for i in range(20)]
    first = [inputs.evaluate_reference(ref, n=1000, dt=dt) for dt in dts]
    again = [inputs.evaluate_reference(ref, n=1000, dt=dt) for dt in dts]
    assert all(a is b for a, b in zip(first, again))  # hits, all 20 (8 entries used to be kept)
    fresh = inputs._evaluate_reference(ref, np.arange(1000) * dts[7])
    np.testing.assert_array_equal(again[7], fresh)
