"""Desired trajectories of Section 4 (x1d ∈ C³, Assumption 4) and user references."""

from __future__ import annotations

import math

import numpy as np
import pytest

import hydroservo as hs
from hydroservo.errors import ParameterError

NAMED = ("sine1", "sine2", "p2p")


def central_difference(ref, t, h):
    """(f_j(t+h) − f_j(t−h)) / 2h for j = 0, 1, 2: estimates of f_{j+1}."""
    return (ref.evaluate(t + h)[:, :3] - ref.evaluate(t - h)[:, :3]) / (2 * h)


@pytest.mark.parametrize("name", NAMED)
def test_analytic_derivatives_match_central_differences(name):
    ref = hs.reference(name)
    t = np.linspace(0.01, ref.default_duration - 0.01, 4001)
    h = 1e-4
    fd = central_difference(ref, t, h)
    exact = ref.evaluate(t)[:, 1:]
    # truncation h²/6·|f_(j+3)|, roundoff ~ 1e-16·|f_j|/h: both far below 1e-6 of each column's scale
    scale = np.max(np.abs(exact), axis=0)
    assert np.all(scale > 0)
    assert np.all(np.max(np.abs(fd - exact), axis=0) < 1e-6 * scale)


@pytest.mark.parametrize("name, omega", [("sine1", math.pi), ("sine2", 0.5 * math.pi)])
def test_sine_cases_are_the_printed_curves(name, omega):
    """0.5·sin(ωt)·(1 − e^(−0.05t)), ω = π and 0.5π (Section 4.1)."""
    ref = hs.reference(name)
    t = np.linspace(0.0, 20.0, 2001)
    np.testing.assert_allclose(ref.evaluate(t)[:, 0], 0.5 * np.sin(omega * t) * (1 - np.exp(-0.05 * t)),
                               rtol=1e-13, atol=1e-15)
    np.testing.assert_array_equal(ref.evaluate([0.0])[0, [0, 1]], [0.0, 0.0])  # starts at rest


def test_sine_kwargs_override():
    t = np.linspace(0, 5, 101)
    ref = hs.reference("sine1", amplitude=0.2, omega=3.0, rate=0.0)  # envelope 1 − e⁰ = 0
    assert np.all(ref.evaluate(t) == 0.0)
    ref = hs.Sine(amplitude=0.2, omega=3.0, rate=1e9)  # envelope ≈ 1 immediately
    np.testing.assert_allclose(ref.evaluate(t[1:])[:, 0], 0.2 * np.sin(3.0 * t[1:]), rtol=1e-12, atol=1e-15)


def test_p2p_reaches_its_targets_and_rests_between_moves():
    ref = hs.reference("p2p")
    (t1, a), (t2, b) = ref.waypoints
    T = ref.move_time
    before = ref.evaluate(np.linspace(0.0, t1, 50))
    np.testing.assert_array_equal(before, np.zeros_like(before) + [ref.start, 0, 0, 0])
    dwell = ref.evaluate(np.linspace(t1 + T, t2, 50))
    np.testing.assert_allclose(dwell, np.tile([a, 0, 0, 0], (50, 1)), rtol=0, atol=1e-12)
    after = ref.evaluate(np.linspace(t2 + T, 15.0, 50))
    np.testing.assert_allclose(after, np.tile([b, 0, 0, 0], (50, 1)), rtol=0, atol=1e-12)


def test_p2p_is_c3_with_zero_jerk_at_move_ends():
    ref = hs.reference("p2p")
    T = ref.move_time
    ends = [t for t0, _ in ref.waypoints for t in (t0, t0 + T)]
    for te in ends:
        left, right = ref.evaluate([te - 1e-9])[0], ref.evaluate([te + 1e-9])[0]
        # value, velocity, acceleration and jerk continuous and (for the derivatives) zero
        np.testing.assert_allclose(left, right, rtol=0, atol=1e-6)
        np.testing.assert_allclose(left[1:], 0.0, atol=1e-6)
    # jerk is continuous across the whole move (no jump anywhere on a fine grid)
    t = np.linspace(0, 15, 150001)
    jerk = ref.evaluate(t)[:, 3]
    step = np.max(np.abs(np.diff(jerk)))
    assert step < 1e-3 * np.max(np.abs(jerk))
    # the fourth derivative, by contrast, does jump at the move ends (C³, not C⁴)
    snap = np.diff(jerk) / np.diff(t)
    i = np.searchsorted(t, ends[0])
    assert abs(snap[i + 1] - snap[i - 2]) > 0.1 * np.max(np.abs(snap))


def test_p2p_move_has_the_7th_order_blend_shape():
    """Monotone, symmetric about its midpoint, peak velocity 35/16·h/T."""
    ref = hs.PointToPoint(waypoints=((0.5, 0.3),), move_time=1.5, start=-0.1)
    h = 0.4
    t = np.linspace(0.5, 2.0, 3001)
    x = ref.evaluate(t)
    assert np.all(np.diff(x[:, 0]) >= 0)
    np.testing.assert_allclose(x[:, 0] + x[::-1, 0], 2 * (-0.1) + h, atol=1e-12)
    assert np.max(x[:, 1]) == pytest.approx(35 / 16 * h / 1.5, rel=1e-9)
    assert x[1500, 1] == pytest.approx(35 / 16 * h / 1.5, rel=1e-12)  # at the midpoint


def test_p2p_several_moves_chain():
    ref = hs.PointToPoint(waypoints=((0.0, 1.0), (3.0, -1.0), (6.0, 0.25)), move_time=2.0)
    assert ref.evaluate([2.0, 5.0, 8.0, 9.0])[:, 0] == pytest.approx([1.0, -1.0, 0.25, 0.25], abs=1e-12)
    t = np.linspace(0.01, 9.0, 3001)
    fd = central_difference(ref, t, 1e-4)
    exact = ref.evaluate(t)[:, 1:]
    assert np.all(np.max(np.abs(fd - exact), axis=0) < 1e-6 * np.max(np.abs(exact), axis=0))


def test_unknown_reference_lists_the_names():
    with pytest.raises(ParameterError, match=r"reference = 'nope' .*one of sine1, sine2, p2p") as info:
        hs.reference("nope")
    assert isinstance(info.value, ValueError)


def test_reference_names_are_the_cases():
    from hydroservo.references import REFERENCE_NAMES

    assert REFERENCE_NAMES == NAMED
    for n in NAMED:
        assert hs.reference(n).name == n


# --------------------------------------------------------------------------- user references


def true_sine(t):
    return np.column_stack([0.3 * np.sin(2 * t), 0.6 * np.cos(2 * t), -1.2 * np.sin(2 * t), -2.4 * np.cos(2 * t)])


def test_callable_reference_vectorised_and_scalar():
    vec = hs.CallableReference(lambda t: tuple(true_sine(np.atleast_1d(t)).T))
    scalar = hs.CallableReference(
        lambda t: (0.3 * math.sin(2 * t), 0.6 * math.cos(2 * t), -1.2 * math.sin(2 * t), -2.4 * math.cos(2 * t)))
    t = np.linspace(0, 3, 301)
    np.testing.assert_allclose(vec.evaluate(t), true_sine(t), rtol=1e-15)
    np.testing.assert_allclose(scalar.evaluate(t), true_sine(t), rtol=1e-14, atol=1e-15)


def test_callable_reference_broadcasts_constant_components():
    ref = hs.CallableReference(lambda t: (np.sin(t), np.cos(t), 0.0, 0.0))
    out = ref.evaluate(np.linspace(0, 1, 11))
    assert out.shape == (11, 4) and np.all(out[:, 2:] == 0.0)


def test_simulate_accepts_a_plain_callable(plant):
    f = lambda t: (0.1 * np.sin(t), 0.1 * np.cos(t), -0.1 * np.sin(t), -0.1 * np.cos(t))  # noqa: E731
    res = hs.simulate(plant, hs.PID(), f, duration=0.5)
    np.testing.assert_allclose(res.x_ref, np.column_stack(f(res.t)))


def write_csv(path, t, x, header=True, comment=False):
    lines = []
    if comment:
        lines.append("# a comment line")
    if header:
        lines.append("time,position")
    lines += [f"{a:.12g},{b:.12g}" for a, b in zip(t, x)]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("header, comment", [(True, False), (False, False), (True, True)])
def test_sampled_reference_from_csv_noise_free(tmp_path, header, comment):
    t = np.arange(0, 10.0 + 1e-12, 1e-3)
    path = write_csv(tmp_path / "ref.csv", t + 5.0, true_sine(t)[:, 0], header, comment)  # time offset
    ref = hs.SampledReference.from_csv(path)
    np.testing.assert_allclose(ref.t, t, atol=1e-9)  # shifted to start at 0
    assert ref.default_duration == pytest.approx(10.0)
    inner = (t > 0.5) & (t < 9.5)
    err = np.abs(ref.evaluate(t) - true_sine(t))[inner].max(axis=0) / np.abs(true_sine(t)).max(axis=0)
    assert np.all(err < [1e-6, 1e-5, 1e-4, 1e-3])


def test_sampled_reference_from_csv_with_noise(tmp_path):
    t = np.arange(0, 10.0 + 1e-12, 1e-3)
    sigma = 1e-5
    x = true_sine(t)[:, 0] + sigma * np.random.default_rng(0).standard_normal(t.size)
    ref = hs.SampledReference.from_csv(write_csv(tmp_path / "noisy.csv", t, x))
    # the smoothing estimated from third differences is n·σ² to ~10 %
    assert ref.smoothing_used == pytest.approx(t.size * sigma**2, rel=0.1)
    inner = (t > 0.5) & (t < 9.5)
    err = np.abs(ref.evaluate(t) - true_sine(t))[inner].max(axis=0) / np.abs(true_sine(t)).max(axis=0)
    assert np.all(err < [1e-4, 1e-3, 5e-3, 3e-2])
    # much better than differentiating the noisy samples directly
    fd1 = np.gradient(x, t)
    assert err[1] < 0.05 * np.max(np.abs(fd1 - true_sine(t)[:, 1])[inner]) / 0.6


def test_sampled_reference_drives_a_simulation(plant, tmp_path):
    t = np.arange(0, 2.0 + 1e-12, 1e-3)
    ref = hs.SampledReference.from_csv(write_csv(tmp_path / "r.csv", t, true_sine(t)[:, 0]))
    res = hs.simulate(plant, hs.FOFA(), ref)
    assert res.duration == pytest.approx(2.0) and res.status == "ok"
    inner = (res.t > 0.5) & (res.t < 1.5)
    np.testing.assert_allclose(res.x_ref[inner, 1], true_sine(res.t)[inner, 1], atol=1e-5)


def test_csv_with_a_bad_row_is_refused(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("t,x\n0,0\n0.1,0.2\n0.2,oops\n")
    with pytest.raises(ParameterError, match=r"bad\.csv: line 4 = \['0\.2', 'oops'\]"):
        hs.SampledReference.from_csv(path)
    empty = tmp_path / "empty.csv"
    empty.write_text("t,x\n")
    with pytest.raises(ParameterError, match=r"empty\.csv = 'no data rows'"):
        hs.SampledReference.from_csv(empty)
