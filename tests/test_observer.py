"""The Levant observer of eq. (16), as a pure differentiator and inside the FOFA loop.

Sizes stated here (n = 3, i = 0 … 3 the derivative order, τ the sampling period):

* Levant's discrete-sampling accuracy is |error_i| ≤ μ_i·L·τ^(n−i+1). The differentiator here is
  advanced by **explicit Euler**, which keeps that order for the signal itself (τ⁴) but adds a
  first-order term to the derivatives: x̂2 settles on the secant slope, f'(t + τ/2), i.e. an
  error τ/2·f'' (Livne & Levant 2014); f'' then carries ≈ τ·f''', and the discontinuous last
  line chatters with amplitude ~ v4·L·τ. The tests check exactly these sizes.
* With bounded noise ε the errors scale as ε^((n−i+1)/(n+1)) (Remark 1): exponents 1, 3/4,
  1/2, 1/4 for f, f', f'', f'''.
"""

from __future__ import annotations

import numpy as np
import pytest

import hydroservo as hs
from hydroservo.errors import ParameterError

W1, W2 = 2.0, 3.1
L_TEST = 100.0  # ≥ max|f''''| = 2⁴ + 0.5·3.1⁴ ≈ 62.2
T_C = 2.0  # convergence time at this L from x̂(0) = (f(0), 0, 0, 0): measured ~1.8 s


def f_and_derivatives(t, order=4):
    """f = sin(2t) + 0.5 sin(3.1t) and its derivatives 0 … order, columns."""
    cols = []
    for k in range(order + 1):
        cols.append(W1**k * np.sin(W1 * t + k * np.pi / 2) + 0.5 * W2**k * np.sin(W2 * t + k * np.pi / 2))
    return np.column_stack(cols)


def test_test_signal_fourth_derivative_is_bounded_by_L():
    t = np.linspace(0, 50, 200001)
    assert np.max(np.abs(f_and_derivatives(t)[:, 4])) <= L_TEST


def differentiate(dt, duration=5.0, eps=0.0, seed=0, L=L_TEST, x0=None, discretisation="euler"):
    t = np.arange(round(duration / dt) + 1) * dt
    true = f_and_derivatives(t)
    noise = eps * np.random.default_rng(seed).uniform(-1.0, 1.0, t.size)
    est = hs.levant_differentiator(true[:, 0] + noise, dt, L=L, x0=x0, discretisation=discretisation)
    return t, true, est


@pytest.mark.parametrize("dt", [1e-3, 5e-4])
def test_noise_free_errors_fall_to_the_discretisation_set_in_finite_time(dt):
    t, true, est = differentiate(dt)
    err = np.abs(est - true[:, :4])
    early = err[t <= 0.1].max(axis=0)
    late = err[t >= T_C].max(axis=0)
    assert np.all(late < 1e-2 * early)  # converged: orders of magnitude below the transient
    # the sizes stated in the module docstring, with generous constants μ_i
    assert late[0] <= 10 * L_TEST * dt**4
    assert late[1] <= 0.6 * dt * np.max(np.abs(true[:, 2]))
    assert late[2] <= 1.5 * dt * np.max(np.abs(true[:, 3]))
    assert late[3] <= 5 * 1.1 * L_TEST * dt
    # the x̂2 error is Euler's secant offset τ/2·f'' and nothing else of that size
    m = t >= T_C
    offset = 0.5 * dt * true[m, 2]
    assert np.max(np.abs(est[m, 1] - true[m, 1] - offset)) <= 0.02 * np.max(np.abs(offset))
    # the set is reached, not approached: the error over [t_c, t_c + 1] is already the final one
    assert err[(t >= T_C) & (t < T_C + 1)].max(axis=0) == pytest.approx(err[t >= T_C + 1].max(axis=0), rel=0.5)


def test_discretisation_error_orders():
    """Halving τ divides the f error by ≥ 8 (order 4 nominal) and the derivatives' by ~2 (order 1)."""
    errs = []
    for dt in (1e-3, 5e-4):
        t, true, est = differentiate(dt)
        errs.append(np.abs(est - true[:, :4])[t >= T_C].max(axis=0))
    ratio = errs[0] / errs[1]
    assert ratio[0] > 8.0
    assert np.all((ratio[1:] > 1.6) & (ratio[1:] < 2.5))


def test_exact_initial_state_removes_the_transient():
    """x0 = the true derivatives at t = 0: only a small settling onto the discrete set is left."""
    dt = 1e-3
    t0 = f_and_derivatives(np.array([0.0]))[0, :4]
    t, true, est = differentiate(dt, x0=t0)
    np.testing.assert_array_equal(est[0], t0)
    warm = np.abs(est - true[:, :4])[t <= 0.1].max(axis=0)
    _, _, est_cold = differentiate(dt)
    cold = np.abs(est_cold - true[:, :4])[t <= 0.1].max(axis=0)
    assert np.all(warm < 0.1 * cold)


def test_noisy_errors_are_bounded_and_scale_as_remark_1():
    """Late errors grow with ε, as ε^((n−i+1)/(n+1)): exponents 1, 3/4, 1/2, 1/4."""
    dt = 1e-4
    epss = np.array([1e-4, 1e-3, 1e-2])
    late = []
    for eps in epss:
        t, true, est = differentiate(dt, duration=6.0, eps=eps, seed=42)
        err = np.abs(est - true[:, :4])
        assert np.all(np.isfinite(err))
        late.append(err[t >= 2.0].max(axis=0))
    late = np.array(late)
    assert np.all(np.diff(late, axis=0) > 0)  # grows with the noise
    slopes = np.polyfit(np.log(epss), np.log(late), 1)[0]
    expected = np.array([4, 3, 2, 1]) / 4
    assert np.all(np.abs(slopes - expected) < 0.15), slopes
    assert np.all(slopes[1:] < 0.85)  # sub-linear for every derivative
    # bounded by ℓ_i ε^p with constants of order one (generous)
    assert np.all(late <= 50.0 * L_TEST ** (np.arange(4) / 4) * epss[:, None] ** expected)


def test_differentiator_with_noise_is_better_than_finite_differences():
    """The point of the observer: f'' from noisy samples, far better than a second difference."""
    dt = 1e-4
    t, true, est = differentiate(dt, duration=4.0, eps=1e-5, seed=1)
    y = true[:, 0] + 1e-5 * np.random.default_rng(1).uniform(-1.0, 1.0, t.size)
    fd2 = (y[2:] - 2 * y[1:-1] + y[:-2]) / dt**2
    m = t[1:-1] >= 2.0
    assert np.max(np.abs(est[1:-1, 2] - true[1:-1, 2])[m]) < 0.01 * np.max(np.abs(fd2 - true[1:-1, 2])[m])


@pytest.mark.parametrize("call, match", [
    (lambda: hs.levant_differentiator([1.0], 1e-3), r"y = \(1,\)"),
    (lambda: hs.levant_differentiator(np.zeros((3, 2)), 1e-3), r"y = \(3, 2\)"),
    (lambda: hs.levant_differentiator([0.0, np.nan, 1.0], 1e-3), r"y = 'contains NaN/inf'"),
    (lambda: hs.levant_differentiator([0.0, 1.0], 0.0), r"dt = 0\.0"),
    (lambda: hs.levant_differentiator([0.0, 1.0], 1e-3, L=-5.0), r"L = -5\.0"),
    (lambda: hs.levant_differentiator([0.0, 1.0], 1e-3, gains=(3, 2, 1.5)), r"gains = \(3, 2, 1\.5\)"),
    (lambda: hs.levant_differentiator([0.0, 1.0], 1e-3, gains=(3, 2, 0, 1)), r"gains = \(3, 2, 0, 1\)"),
    (lambda: hs.levant_differentiator([0.0, 1.0], 1e-3, x0=(0, 0)), r"x0 = \(0, 0\)"),
])
def test_differentiator_rejects_bad_input(call, match):
    with pytest.raises(ParameterError, match=match):
        call()


# --------------------------------------------------------------------------- in the loop


def exact_fofa(plant, discretisation="taylor"):
    """FOFA with the exact θ and no adaptation, on the law-A14 preset (the v0.1 default's gains,
    k1/k2 = 120/700, which these observer bounds and docs/interpretation.md's numbers are about)."""
    return hs.FOFA.scaled_paper_law(theta0=plant.theta, gamma=(0.0, 0.0, 0.0), discretisation=discretisation)


@pytest.mark.parametrize("case", ["sine1", "p2p"])
@pytest.mark.parametrize("discretisation", ["taylor", "euler"])
def test_closed_loop_observer_tracks_the_true_states(plant, case, discretisation):
    """x_ob holds the true (y, ẏ, ÿ, d) of eq. (8); with θ̂ = θ the observer tracks it."""
    ctrl = exact_fofa(plant, discretisation)
    res = hs.simulate(plant, ctrl, case, duration=6.0)
    assert res.status == "ok"
    after = res.t >= 1.0
    err = np.abs(res.x_hat - res.x_ob)[after]
    dt, lip, v4 = res.dt, ctrl.L, ctrl.v[3]
    assert err[:, 0].max() < 1e-7
    # Euler: x̂2 carries the τ/2·ẍ secant offset; 'taylor' removes it
    lead = 0.5 * dt * np.abs(res.x_ob[:, 2]).max()  # x̂2 ≈ ẏ(t + dt/2): a half-sample lead
    assert err[:, 1].max() < (1.25 * lead if discretisation == "euler" else 2e-5)
    assert err[:, 2].max() < 20 * lip * dt**2
    # x̂4: chattering of the discontinuous line, ±(a few)·v4·L·τ, around an unbiased mean
    assert err[:, 3].max() < 4 * v4 * lip * dt
    assert abs(np.mean((res.x_hat - res.x_ob)[after, 3])) < 0.05 * np.abs(res.x_ob[:, 3]).max()


@pytest.mark.parametrize("make", [
    lambda p, d: exact_fofa(p, d),
    lambda p, d: hs.LOFC(theta0=p.theta, gamma=(0.0, 0.0, 0.0), discretisation=d, k1=8.0, k2=5.0, kL=5.0,
                         omega0=300.0),  # the ESO at 300 rad/s, where the half-sample lead shows
], ids=["FOFA", "LOFC"])
def test_taylor_discretisation_removes_eulers_half_sample_lead(plant, make):
    """sine1, exact θ, no adaptation: Euler's x̂2 error is τ/2·ẍ; 'taylor' is ≥ 10× smaller."""
    rms = {}
    for disc in ("euler", "taylor"):
        res = hs.simulate(plant, make(plant, disc), "sine1", duration=6.0)
        assert res.status == "ok"
        m = res.t >= 2.0
        rms[disc] = np.sqrt(np.mean((res.x_hat[m, 1] - res.x_ob[m, 1]) ** 2))
        if disc == "euler":
            lag = 0.5 * res.dt * np.sqrt(np.mean(res.x_ob[m, 2] ** 2))
    assert rms["euler"] == pytest.approx(lag, rel=0.2)
    assert rms["taylor"] < rms["euler"] / 10


@pytest.mark.parametrize("case", ["sine2", "p2p"])
def test_taylor_is_better_than_euler_on_the_other_cases(plant, case):
    rms = {}
    for disc in ("euler", "taylor"):
        res = hs.simulate(plant, exact_fofa(plant, disc), case, duration=6.0)
        m = res.t >= 2.0
        rms[disc] = np.sqrt(np.mean((res.x_hat[m, 1] - res.x_ob[m, 1]) ** 2))
        if disc == "euler":
            assert rms[disc] == pytest.approx(0.5 * res.dt * np.sqrt(np.mean(res.x_ob[m, 2] ** 2)), rel=0.2)
    assert rms["taylor"] < rms["euler"] / 5


def test_euler_lag_is_the_tracking_error_floor(plant):
    """docs/interpretation.md: with Euler the τ/2·ẍ lag on x̂2 dominates the sine-1 tracking
    error (exact θ): it does not depend on L, shrinks with τ, and 'taylor' removes it."""
    def max_err(**kw):
        dt = kw.pop("dt", 5e-4)
        res = hs.simulate(plant, exact_fofa(plant, kw.pop("disc", "euler")).replace(**kw), "sine1", dt=dt)
        assert res.status == "ok"
        return np.max(np.abs(res.error))

    base = max_err()
    assert max_err(L=1000.0) == pytest.approx(base, rel=0.05)
    assert max_err(L=20000.0) == pytest.approx(base, rel=0.05)
    assert max_err(dt=2.5e-4) < base / 1.8
    assert max_err(disc="taylor") < base / 50


def test_taylor_differentiator_removes_the_secant_lag():
    """With the Taylor terms x̂2 no longer settles on the secant slope: its error is orders of
    magnitude below Euler's offset dt/2·f'', x̂3's error is far smaller too, f keeps its fourth-order
    accuracy and the sign-driven x̂4 chatters about as much as with Euler."""
    errs = {}
    for dt in (1e-3, 5e-4):
        t, true, euler = differentiate(dt)
        _, _, taylor = differentiate(dt, discretisation="taylor")
        m = t >= T_C
        err_e = np.abs(euler - true[:, :4])[m].max(axis=0)
        err_t = np.abs(taylor - true[:, :4])[m].max(axis=0)
        assert err_t[1] < 1e-2 * err_e[1]
        assert err_t[2] < 0.1 * err_e[2]
        assert err_t[3] < 2.0 * err_e[3]
        assert err_t[0] <= 20 * L_TEST * dt**4
        errs[dt] = err_t
    assert errs[1e-3][0] / errs[5e-4][0] > 8.0  # f: order ≥ 3 in dt


def test_unknown_differentiator_discretisation_is_refused():
    with pytest.raises(ParameterError, match=r"discretisation = 'rk4'"):
        hs.levant_differentiator([0.0, 1.0, 2.0], 1e-3, discretisation="rk4")
