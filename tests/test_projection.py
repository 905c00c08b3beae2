"""The discontinuous projection of eqs. (13)-(15), on random inputs (seeded numpy Generator)."""

from __future__ import annotations

import numpy as np
import pytest

import hydroservo as hs
from hydroservo.controllers.fofa import PAPER_GAMMA, PAPER_THETA_MAX, PAPER_THETA_MIN
from hydroservo.errors import ParameterError

LO = np.array(PAPER_THETA_MIN)
HI = np.array(PAPER_THETA_MAX)
N_CASES = 3000
EPS = np.finfo(float).eps


def random_box(rng):
    """Random bounds lo < hi in 3 dimensions, with widely different scales."""
    scale = 10.0 ** rng.uniform(-3, 4, size=3)
    lo = rng.uniform(-1, 1, size=3) * scale
    return lo, lo + rng.uniform(0.01, 2.0, size=3) * scale


def random_point(rng, lo, hi, p_bound=0.4):
    """A point of Ω_θ; each coordinate sits exactly on a bound with probability p_bound."""
    th = rng.uniform(lo, hi)
    r = rng.uniform(size=3)
    th = np.where(r < p_bound / 2, lo, th)
    return np.where((r >= p_bound / 2) & (r < p_bound), hi, th)


def random_rate(rng, scale):
    """A rate with random signs and magnitudes from tiny to huge (zeros included)."""
    rate = rng.standard_normal(3) * scale * 10.0 ** rng.uniform(-6, 6, size=3)
    return np.where(rng.uniform(size=3) < 0.05, 0.0, rate)


def test_projected_update_never_leaves_the_box():
    rng = np.random.default_rng(20211014)
    for _ in range(N_CASES):
        lo, hi = random_box(rng)
        th = random_point(rng, lo, hi)
        rate = random_rate(rng, hi - lo)
        dt = 10.0 ** rng.uniform(-6, 1)
        new = hs.projected_update(th, rate, lo, hi, dt)
        assert np.all(new >= lo) and np.all(new <= hi), (th, rate, lo, hi, dt, new)


def test_projected_update_repeated_steps_stay_in_the_box():
    """A long chain of updates with the printed huge Γ times a random τ stays in Ω_θ."""
    rng = np.random.default_rng(3)
    th = np.array([0.1, 200.0, 1.0])
    gamma = np.array(PAPER_GAMMA)
    hit = np.zeros(3, dtype=bool)
    for _ in range(5000):
        th = hs.projected_update(th, gamma * rng.standard_normal(3) * 10.0, LO, HI, 5e-4)
        assert np.all(th >= LO) and np.all(th <= HI)
        hit |= (th == LO) | (th == HI)
    assert hit.all()  # the chain did reach the bounds, so the clipping was exercised


def test_projected_update_is_the_euler_step_inside_and_clips_at_the_bound():
    rng = np.random.default_rng(11)
    for _ in range(N_CASES):
        lo, hi = random_box(rng)
        th = rng.uniform(lo, hi)
        rate = random_rate(rng, hi - lo)
        dt = 10.0 ** rng.uniform(-6, 0)
        expected = np.clip(th + dt * rate, lo, hi)
        np.testing.assert_array_equal(hs.projected_update(th, rate, lo, hi, dt), expected)


def test_eq15_inequality_holds_for_any_tau():
    """θ̃ᵀ[Γ⁻¹Proj_θ̂(Γτ) − τ] ≤ 0 for θ̂, θ ∈ Ω_θ and any τ, with θ̃ = θ̂ − θ."""
    rng = np.random.default_rng(15)
    strictly_negative = 0
    for _ in range(N_CASES):
        lo, hi = random_box(rng)
        theta_hat = random_point(rng, lo, hi)
        theta = random_point(rng, lo, hi, p_bound=0.2)
        gamma = 10.0 ** rng.uniform(-4, 8, size=3)
        tau = random_rate(rng, 1.0)
        proj = hs.project_rate(theta_hat, gamma * tau, lo, hi)
        value = (theta_hat - theta) @ (proj / gamma - tau)
        # interior terms are θ̃_i·(fl(fl(Γτ)/Γ) − τ_i): zero up to rounding of Γ⁻¹Γ
        rounding = 4 * EPS * np.sum(np.abs((theta_hat - theta) * tau))
        assert value <= rounding, (theta_hat, theta, gamma, tau, value)
        strictly_negative += value < -rounding
    assert strictly_negative > N_CASES // 10  # the projection was active in many cases


def test_eq15_termwise():
    """Each term θ̃_i·(Γ_i⁻¹Proj_i − τ_i) is ≤ 0 (the projection is element-wise)."""
    rng = np.random.default_rng(16)
    for _ in range(N_CASES):
        lo, hi = random_box(rng)
        theta_hat, theta = random_point(rng, lo, hi), random_point(rng, lo, hi)
        gamma = 10.0 ** rng.uniform(-4, 8, size=3)
        tau = random_rate(rng, 1.0)
        terms = (theta_hat - theta) * (hs.project_rate(theta_hat, gamma * tau, lo, hi) / gamma - tau)
        assert np.all(terms <= 4 * EPS * np.abs((theta_hat - theta) * tau))


def test_interior_points_pass_the_rate_unchanged():
    rng = np.random.default_rng(17)
    for _ in range(N_CASES):
        lo, hi = random_box(rng)
        th = rng.uniform(lo, hi)
        assert np.all((th > lo) & (th < hi))
        rate = random_rate(rng, hi - lo)
        np.testing.assert_array_equal(hs.project_rate(th, rate, lo, hi), rate)


@pytest.mark.parametrize("i", [0, 1, 2])
@pytest.mark.parametrize("side", ["min", "max"])
def test_at_a_bound_the_outward_rate_is_zeroed_and_the_inward_kept(i, side):
    th = np.array([0.5, 500.0, 5.0])
    th[i] = LO[i] if side == "min" else HI[i]
    outward = -1.0 if side == "min" else 1.0
    for mag in (1e-12, 1.0, 1e9):
        rate = np.array([3.0, -2.0, 1.0])
        rate[i] = outward * mag
        out = hs.project_rate(th, rate, LO, HI)
        assert out[i] == 0.0
        np.testing.assert_array_equal(np.delete(out, i), np.delete(rate, i))  # others untouched
        rate[i] = -outward * mag
        np.testing.assert_array_equal(hs.project_rate(th, rate, LO, HI), rate)
        # and the sampled update holds it on the bound / moves it inward
        stepped = hs.projected_update(th, np.where(np.arange(3) == i, outward * mag, 0.0), LO, HI, 5e-4)
        assert stepped[i] == th[i]
        stepped = hs.projected_update(th, np.where(np.arange(3) == i, -outward * mag, 0.0), LO, HI, 5e-4)
        if mag >= 1.0:  # (a 1e-12 step on 100 is below rounding)
            assert (stepped[i] - th[i]) * outward < 0.0


def test_zero_rate_is_zero_everywhere():
    rng = np.random.default_rng(18)
    for _ in range(200):
        lo, hi = random_box(rng)
        th = random_point(rng, lo, hi)
        np.testing.assert_array_equal(hs.project_rate(th, np.zeros(3), lo, hi), np.zeros(3))


def test_projection_does_not_modify_its_inputs():
    th = np.array([LO[0], 500.0, HI[2]])
    rate = np.array([-1.0, 2.0, 3.0])
    th0, rate0 = th.copy(), rate.copy()
    hs.project_rate(th, rate, LO, HI)
    hs.projected_update(th, rate, LO, HI, 1e-3)
    np.testing.assert_array_equal(th, th0)
    np.testing.assert_array_equal(rate, rate0)


@pytest.mark.parametrize("call, match", [
    (lambda: hs.project_rate([1, 2, 3], [0, 0, 0], [0, 0, 4], [2, 3, 4]), r"theta_min = \[0\.0, 0\.0, 4\.0\]"),
    (lambda: hs.project_rate([1, 2, 3], [0, 0], [0, 0, 0], [2, 3, 4]), r"rate = \(2,\)"),
    (lambda: hs.project_rate([1, 2, 3], [0, 0, 0], [0, 0], [2, 3, 4]), r"theta_min/theta_max"),
    (lambda: hs.projected_update([5, 2, 3], [0, 0, 0], [0, 0, 0], [2, 3, 4], 1e-3), r"theta_hat = \[5\.0, 2\.0, 3\.0\]"),
    (lambda: hs.projected_update([1, 2, 3], [0, 0, 0], [0, 0, 0], [2, 3, 4], 0.0), r"dt = 0\.0"),
    (lambda: hs.projected_update([1, 2, 3], [0, 0, 0], [0, 0, 0], [2, 3, 4], -1e-3), r"dt = -0\.001"),
])
def test_projection_rejects_bad_input(call, match):
    with pytest.raises(ParameterError, match=match):
        call()
