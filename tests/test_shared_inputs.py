"""The compiled loop reads the remembered reference and input tables in place (read-only views),
not a writeable copy per call, and compiles one loop for read-only and writeable inputs alike; a
result's inputs at the samples are taken at the samples alone, with the same values as on the
whole grid."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hydroservo as hs
from hydroservo.simulation.groups import strided_gradient
from hydroservo.simulation.inputs import STREAM_SAMPLES, evaluate_reference, readonly
from hydroservo.simulation.kernel import run_many


@settings(max_examples=60, deadline=None)
@given(samples=st.integers(2, 400), half_steps=st.integers(1, 6), scale=st.floats(-1e3, 1e3, allow_nan=False),
       h=st.floats(1e-7, 1e-2), seed=st.integers(0, 2**31))
def test_the_strided_gradient_is_numpys_at_the_samples_bit_for_bit(samples, half_steps, scale, h, seed):
    stride = 2 * half_steps
    tab = np.random.default_rng(seed).normal(size=(samples - 1) * stride + 1) * 1e3
    expected = np.gradient(scale * tab, h)[::stride]
    got = strided_gradient(tab, scale, stride, h)
    assert got.shape == expected.shape and np.array_equal(got, expected)


def test_a_named_reference_is_read_in_place_and_the_result_shares_it():
    p = hs.PlantParams()
    r = hs.simulate(p, hs.PID(), "sine2", 1.0)
    cached = evaluate_reference(r.reference, n=r.t.size, dt=r.dt)
    assert not cached.flags.writeable and np.shares_memory(r.x_ref, cached)  # no copy
    assert not r.x_ref.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        r.x_ref[0, 0] = 1.0


def test_a_callable_references_result_is_read_only_as_well():
    r = hs.simulate(hs.PlantParams(), hs.PID(), lambda t: (0.01 * np.sin(t), 0.01 * np.cos(t),
                                                           -0.01 * np.sin(t), -0.01 * np.cos(t)), 0.2)
    assert not r.x_ref.flags.writeable and r.x_ref[10, 0] == pytest.approx(0.01 * np.sin(r.t[10]))


def test_readonly_views_leave_the_array_writeable():
    a = np.zeros(3)
    v = readonly(a)
    assert not v.flags.writeable and a.flags.writeable and np.shares_memory(a, v)
    assert readonly(v) is v


def test_one_compiled_loop_for_cached_fresh_and_streamed_inputs():
    """A named reference (a cached, read-only evaluation), a callable (a fresh array), a batch of
    two references (stacked) and a streamed run (segments evaluated afresh) run one compiled loop."""
    p = hs.PlantParams()
    hs.simulate(p, hs.PID(), "sine2", 0.05)
    before = set(run_many.signatures)
    hs.simulate(p, hs.PID(), lambda t: (0.01 * np.sin(t), 0.01 * np.cos(t), -0.01 * np.sin(t), -0.01 * np.cos(t)),
                0.05)
    hs.simulate_batch(p, [hs.PID(), hs.PID(kp=2.0)], ["sine2", "p2p"], duration=0.05)
    slow = hs.Sine(amplitude=0.01, omega=0.2, rate=1.0)
    streamed = hs.simulate_batch(p, [hs.PID()], slow, duration=(STREAM_SAMPLES + 10) * 5e-4, keep="metrics")
    assert streamed.ok.all()  # every segment ran
    assert set(run_many.signatures) == before
