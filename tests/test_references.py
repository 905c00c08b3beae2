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
    ref = hs.reference("sine1", amplitude=0.2, omega=3.0, rate=0.5)
    np.testing.assert_allclose(ref.evaluate(t)[:, 0], 0.2 * np.sin(3.0 * t) * (1 - np.exp(-0.5 * t)), rtol=1e-13,
                               atol=1e-15)
    with pytest.raises(hs.ParameterError, match="math.inf for a sine from rest"):  # 1 − e⁰ = 0: x_d ≡ 0
        hs.reference("sine1", rate=0.0)
    ref = hs.Sine(amplitude=0.2, omega=3.0, rate=1e9)  # envelope ≈ 1 immediately
    np.testing.assert_allclose(ref.evaluate(t[1:])[:, 0], 0.2 * np.sin(3.0 * t[1:]), rtol=1e-12, atol=1e-15)


def test_sine_from_rest_is_the_plain_sine_and_its_derivatives():
    t = np.linspace(0, 5, 101)
    x = hs.Sine(amplitude=0.2, omega=3.0, rate=math.inf).evaluate(t)
    want = np.column_stack([0.2 * np.sin(3 * t), 0.6 * np.cos(3 * t), -1.8 * np.sin(3 * t), -5.4 * np.cos(3 * t)])
    np.testing.assert_allclose(x, want, rtol=1e-13, atol=1e-15)
    assert x[0, 1] == pytest.approx(0.6)  # moving at t = 0 while the plant is at rest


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
    from hydroservo.signals.references import REFERENCE_NAMES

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


def write_csv(path, t, x, header="time,position", comment=False):
    lines = []
    if comment:
        lines += ["# a comment line", ""]
    if header is not None:
        lines.append(header)
    lines += [f"{a:.12g},{b:.12g}" for a, b in zip(t, x)]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("header, comment", [("time,position", False), ("t,x", True), (" T , X ", False),
                                             ("Time,Position", True)])
def test_sampled_reference_from_csv_noise_free(tmp_path, header, comment):
    t = np.arange(0, 10.0 + 1e-12, 1e-3)
    path = write_csv(tmp_path / "ref.csv", t + 5.0, true_sine(t)[:, 0], header, comment)  # time offset
    ref = hs.SampledReference.from_csv(path)
    np.testing.assert_allclose(ref.t, t, atol=1e-9)  # shifted to start at 0, as documented
    assert ref.t_offset == pytest.approx(5.0)
    assert ref.default_duration == pytest.approx(10.0)
    inner = (t > 0.5) & (t < 9.5)
    err = np.abs(ref.evaluate(t) - true_sine(t))[inner].max(axis=0) / np.abs(true_sine(t)).max(axis=0)
    assert np.all(err < [1e-6, 1e-5, 1e-4, 1e-3])


def test_time_unit_ms_reads_the_same_reference(tmp_path):
    t = np.arange(0, 2.0 + 1e-12, 5e-4)
    x = true_sine(t)[:, 0]
    in_s = hs.SampledReference.from_csv(write_csv(tmp_path / "s.csv", t, x))
    in_ms = hs.SampledReference.from_csv(write_csv(tmp_path / "ms.csv", 1e3 * t, x), time_unit="ms")
    np.testing.assert_allclose(in_ms.t, in_s.t, atol=1e-12)
    np.testing.assert_allclose(in_ms.evaluate(t[::50]), in_s.evaluate(t[::50]), rtol=1e-9, atol=1e-9)


def test_max_duration_raises_the_limit(tmp_path):
    t = np.arange(0.0, 700.0 + 1e-9, 0.5)
    path = write_csv(tmp_path / "long.csv", t, 0.1 * np.sin(0.01 * t))
    with pytest.raises(ParameterError, match=r"long\.csv: duration = '700 s' .*at most max_duration = 600 s"):
        hs.SampledReference.from_csv(path)
    assert hs.SampledReference.from_csv(path, max_duration=800.0).default_duration == pytest.approx(700.0)


def rows(times, header="t,x", extra=""):
    """CSV text: a header and one row (t, 0.1·t[, extra]) per time."""
    return header + "\n" + "".join(f"{a:.12g},{0.1 * a:.12g}{extra}\n" for a in times)


STEPS = np.arange(50) * 1e-3  # 50 samples 1 ms apart


@pytest.mark.parametrize(
    "text, kwargs, match",
    [
        # issue 8: the header x,t ran with the columns swapped
        pytest.param(rows(STEPS, "x,t"), {}, r"line 1 \(header\), column 1 = 'x' .*swapped", id="swapped"),
        # issue 8: a third column was ignored
        pytest.param(rows(STEPS, "t,x,force", ",1"), {}, r"column 3 = 'force' .*no other column", id="third column"),
        pytest.param(rows(STEPS, "t,x,velocity", ",0.1"), {}, r"column 3 = 'velocity' .*derivative columns are not read",
                     id="derivative column"),
        pytest.param(rows(STEPS, "t,t"), {}, r"column 2 = 't' .*one time column only", id="two time columns"),
        pytest.param("t\n" + "".join(f"{a}\n" for a in STEPS), {},
                     r"= 't' .*the position column \(x or position\) is missing", id="no position column"),
        pytest.param("x\n" + "".join(f"{a}\n" for a in STEPS), {},
                     r"= 'x' .*the time column \(t or time\) is missing", id="no time column"),
        pytest.param(rows(STEPS, "time,y"), {}, r"column 2 = 'y' ", id="unknown column"),
        pytest.param(rows(STEPS, "t [s],x [m]"), {}, r"column 1 = 't \[s\]' ", id="units in the header"),
        pytest.param("".join(f"{a},{0.1 * a}\n" for a in STEPS), {},
                     r"line 1 \(header\) = '0\.0,0\.0' .*header is required", id="no header"),
        # issue 8: fewer than six rows got 'reference samples = ((5,), (5,))'
        pytest.param(rows(STEPS[:5]), {}, r"data rows = 5 .*needs at least 6 data rows.*got 5", id="5 rows"),
        pytest.param("t,x\n", {}, r"data rows = 0 .*got 0", id="header only"),
        pytest.param("# nothing\n\n", {}, r"= 'an empty file' ", id="empty"),
        pytest.param("t,x\n0,0\n0.1,0.2\n0.2,oops\n", {}, r"line 4, column x = 'oops' is not allowed: a number",
                     id="not a number"),
        pytest.param("t,x\n0,0\n0.1,nan\n", {}, r"line 3, column x = 'nan' .*finite", id="nan"),
        pytest.param("t,x\n0,0\n0.1,0.2,3\n", {}, r"line 3 = '0\.1,0\.2,3' .*2 fields.*got 3",
                     id="extra field"),
        pytest.param(rows([0, 0.1, 0.2, 0.2, 0.3, 0.4, 0.5]), {},
                     r"line 5, column t = 0\.2 .*strictly increasing: after 0\.2 on line 4", id="repeated time"),
        pytest.param(rows([0, 0.1, 0.2, 0.15, 0.3, 0.4, 0.5]), {}, r"line 5, column t = 0\.15 ", id="time backwards"),
        # issue 8: time in ms read as seconds: 1 ms steps read as 1 s, a 3.5 s file at 0.5 ms as 3,500 s
        pytest.param(rows(range(3500)), {}, r"sample spacing = '1 s \(line 2 to 3\)' .*milliseconds",
                     id="ms as s, spacing"),
        pytest.param(rows(np.arange(7001) * 0.5), {}, r"duration = '3500 s' .*--max-duration.*milliseconds",
                     id="ms as s, duration"),
        pytest.param("t,x\n0,0\n", {"time_unit": "us"}, r"time_unit = 'us' .*'s' or 'ms'", id="time unit"),
        pytest.param("t,x\n0,0\n", {"max_duration": -1.0}, r"max_duration = -1\.0 .*> 0", id="max_duration"),
    ],
)
def test_bad_csv_is_refused_naming_what_is_wrong(tmp_path, text, kwargs, match):
    path = tmp_path / "ref.csv"
    path.write_text(text)
    with pytest.raises(ParameterError, match=match):
        hs.SampledReference.from_csv(path, **kwargs)


def test_ms_file_is_read_with_its_unit(tmp_path):
    path = tmp_path / "ms.csv"
    path.write_text(rows(np.arange(7001) * 0.5))  # 3.5 s at 0.5 ms, in ms
    ref = hs.SampledReference.from_csv(path, time_unit="ms")
    assert ref.default_duration == pytest.approx(3.5)
    np.testing.assert_allclose(ref.evaluate([1.0])[0, :2], [0.1 * 1000.0, 0.1 * 1000.0])  # x = 0.1·t_ms


def test_an_8_row_ramp_gives_no_library_warning(tmp_path, recwarn):
    t = np.linspace(0.0, 0.7, 8)
    ref = hs.SampledReference.from_csv(write_csv(tmp_path / "ramp.csv", t, 0.1 * t))
    assert len(recwarn) == 0, [str(w.message) for w in recwarn]
    assert ref.smoothing_used == 0.0  # noise-free: interpolated
    np.testing.assert_allclose(ref.evaluate([0.05, 0.35])[:, :2], [[0.005, 0.1], [0.035, 0.1]], atol=1e-12)


def test_a_smoothing_fitpack_cannot_meet_is_our_warning():
    t = np.linspace(0.0, 1.0, 50)
    x = np.sin(3 * t) + 1e-3 * np.random.default_rng(0).standard_normal(t.size)
    with pytest.warns(hs.ReferenceWarning, match=r"smoothing s = 1e-30 m² .*50 samples") as record:
        hs.SampledReference(t, x, smoothing=1e-30)
    assert all(issubclass(w.category, hs.ReferenceWarning) for w in record)  # no raw SciPy warning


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
