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


def test_equal_analytic_references_are_one_reference_of_the_batch():
    """Equal analytic references (frozen, compared by value) are one row of the batch's reference
    array, not one copy per run object; a user's callables stay apart by identity. The runs' results
    are those of one shared object, bit for bit."""
    from hydroservo.simulation.groups import distinct_references

    class R:
        def __init__(self, ref):
            self.reference = ref

    refs = [hs.Sine(0.1, 2.0, rate=0.5) for _ in range(3)] + [hs.Sine(0.2, 2.0, rate=0.5)]
    assert len({id(r) for r in refs}) == 4
    objs, index = distinct_references([R(r) for r in refs])
    assert len(objs) == 2 and index.tolist() == [0, 0, 0, 1]

    def f(t):
        return np.zeros((np.size(t), 4))

    def g(t):
        return np.zeros((np.size(t), 4))

    objs, index = distinct_references([R(f), R(g), R(f)])
    assert objs == [f, g] and index.tolist() == [0, 1, 0]

    plants = [hs.PlantParams(m=m) for m in (30.0, 40.0, 50.0)]
    apart = hs.simulate_batch(plants, hs.FOFA(), [hs.Sine(0.1, 2.0, rate=0.5) for _ in plants], 2.0,
                              keep="metrics")
    shared = hs.simulate_batch(plants, hs.FOFA(), hs.Sine(0.1, 2.0, rate=0.5), 2.0, keep="metrics")
    np.testing.assert_array_equal(np.asarray(apart.summaries), np.asarray(shared.summaries))
