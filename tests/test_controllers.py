"""FOFA (eqs. 17-21, A14), LOFC and PID in closed loop."""

from __future__ import annotations

import numpy as np
import pytest

import hydroservo as hs
from hydroservo.linear.loop import pid_loop_matrix, pid_spectral_radius
from hydroservo.controllers.fofa import PAPER_GAMMA
from hydroservo.controllers.lofc import PAPER_LOFC_GAMMA
from hydroservo.signals.references import blend7
from hydroservo.experiments.scenario import make_controller, run_scenario

from _core_helpers import all_finite, result_arrays

CASES = ("sine1", "sine2", "p2p")
CONTROLLERS = ("fofa", "lofc", "pid")


def steady_max(res, window=5.0):
    """max |e| over the last ``window`` seconds, computed here from the arrays."""
    return np.max(np.abs(res.x[:, 0] - res.x_ref[:, 0])[res.t >= res.t[-1] - window + 1e-12])


def assert_in_bounds(res):
    lo, hi = np.array(res.controller.theta_min), np.array(res.controller.theta_max)
    assert res.theta_hat.shape[0] == res.t.size
    assert np.all(res.theta_hat >= lo) and np.all(res.theta_hat <= hi)


# --------------------------------------------------------------------------- FOFA


@pytest.mark.parametrize("base", [hs.FOFA, hs.FOFA.scaled_paper_law], ids=["default", "A14-preset"])
def test_fofa_exact_theta_no_adaptation_tracks_case_2(plant, base):
    # Adaptation off (Γ = 0 and, for the default's composite law, Γpe = 0): the default gains
    # (k1/k2 = 60/300) and the v0.1 gains (120/700) both track with the exact θ.
    ctrl = base(theta0=plant.theta, gamma=(0.0, 0.0, 0.0), gamma_pe=(0.0, 0.0, 0.0))
    res = hs.simulate(plant, ctrl, "sine2", duration=8.0)
    assert res.status == "ok"
    np.testing.assert_array_equal(res.theta_hat, np.broadcast_to(plant.theta, res.theta_hat.shape))
    e = np.abs(res.error[res.t >= 2.0])
    assert e.max() < 1e-5  # "well below 1e-4 m" (and below the paper's 3.1e-5 m)


def spow(x, a):
    return np.abs(x) ** a * np.sign(x)


def replay_model_based(res, plant, blend=True):
    """Recompute every logged FOFA/LOFC quantity from the logged inputs, from the paper.

    Uses x̂_k, θ̂_k (logged before the update with sample k), y_k and P_L,k and the reference,
    and returns the control u_k, the sliding variable (FOFA: s of eq. 20; LOFC: e3) and the
    one-step predictions x̂_{k+1}, θ̂_{k+1}.
    """
    c = res.controller
    xh, th, y, p_meas, ref, dt = res.x_hat, res.theta_hat, res.y_meas, res.x[:, 2], res.x_ref, res.dt
    xd, xd1, xd2, xd3 = ref.T
    if blend and getattr(c, "reach_time", 0.0) > 0.0:  # the smoothed initial reference x_d + δ0·(1 − b(t/T))
        T, d0 = c.reach_time, xh[0, 0] - xd[0]
        b = np.array([blend7(k * dt / T) for k in range(len(xd))])
        xd, xd1 = xd + d0 * (1.0 - b[:, 0]), xd1 - d0 * b[:, 1] / T
        xd2, xd3 = xd2 - d0 * b[:, 2] / T**2, xd3 - d0 * b[:, 3] / T**3
    x1h, x2h, x3h, x4h = xh.T
    fofa = isinstance(c, hs.FOFA)
    if fofa:  # eq. (16), lines 1-2 (rates of x̂1, x̂2)
        lip, (v1, v2, v3, v4) = c.L, c.v
        r1 = -v1 * lip**0.25 * spow(x1h - y, 0.75) + x2h
        r2 = -v2 * lip ** (1 / 3) * spow(x2h - r1, 2 / 3) + x3h
    else:  # linear ESO, poles at −ω0
        w0 = c.omega0
        r1 = x2h + 4 * w0 * (y - x1h)
        r2 = x3h + 6 * w0**2 * (y - x1h)
    k1, k2 = c.k1, c.k2
    # eq. (17), with the second derivative of x̂1 replaced by the observer's rate of x̂2
    e1 = x1h - xd
    x4eq = xd1 - k1 * e1
    e2 = x2h - x4eq
    x5eq = xd2 - k1 * (r1 - xd1) - k2 * e2
    e3 = x3h - x5eq
    dx5eq = xd3 - k1 * r2 + k1 * xd2 - k2 * r2 + k2 * xd2 - k1 * k2 * r1 + k1 * k2 * xd1
    de1 = r1 - xd1
    de2 = r2 - (xd2 - k1 * de1)
    if fofa:
        s = c.c1 * e1 + c.c2 * e2 + e3  # eq. (20)
        beta2 = 2 * c.eps * c.beta1 if c.beta2 is None else c.beta2
        un = np.concatenate([[0.0], np.cumsum(-dt * beta2 * np.sign(s) / 2)[:-1]])  # eq. (21), line 2
        num = (th[:, 1] * x2h + th[:, 2] * x3h - x4h - c.c1 * de1 - c.c2 * de2 + dx5eq + un
               - c.beta1 * spow(s, 0.5))  # eq. (21), line 1
    else:
        s = e3
        num = th[:, 1] * x2h + th[:, 2] * x3h - x4h + dx5eq - c.kL * e3
    root = np.sqrt(np.maximum(plant.Ps - np.sign(num) * p_meas, 1e-6 * plant.Ps))
    u = np.clip(num / (th[:, 0] * root), -plant.u_max, plant.u_max)
    phi = np.column_stack([root * u, -x2h, -x3h])
    model = np.sum(th * phi, axis=1)
    if fofa:  # eq. (16), lines 3-4
        r3 = model - v3 * np.sqrt(lip) * spow(x3h - r2, 0.5) + x4h
        r4 = -v4 * lip * np.sign(x4h - (r3 - model))
        w = spow(s, 0.5) * (c.lam + 4 * c.eps**2) - 4 * un * c.eps  # Theorem 1 (3), eq. (A14)
    else:
        r3 = model + x4h + 4 * w0**3 * (y - x1h)
        r4 = w0**4 * (y - x1h)
        w = e3
    xh_next = xh + dt * np.column_stack([r1, r2, r3, r4])
    if c.discretisation == "taylor":
        jerk = model + x4h
        xh_next[:, 0] += dt**2 / 2 * x3h + dt**3 / 6 * jerk
        xh_next[:, 1] += dt**2 / 2 * jerk
    rate = np.array(c.gamma) * phi * w[:, None]
    if fofa and c.adaptation == "composite":  # module docstring of controllers/fofa.py
        a = 1.0 - np.exp(-c.pe_filter * dt)
        zf, pf = np.empty(len(x4h)), np.empty_like(phi)
        z_prev, p_prev = 0.0, np.zeros(3)
        for k in range(len(x4h)):  # first-order filters on x̂4 and Φ, from 0
            z_prev, p_prev = z_prev + a * (x4h[k] - z_prev), p_prev + a * (phi[k] - p_prev)
            zf[k], pf[k] = z_prev, p_prev
        w_dz = np.where(np.abs(s) < c.s_dead_zone, 0.0, w)
        q = np.array(c.theta_scale)
        psi = q * pf
        dz = np.sign(zf) * np.maximum(np.abs(zf) - c.pe_dead_zone, 0.0)
        g = dz / (c.pe_norm + np.sum(psi**2, axis=1))
        if c.pe_reach_gate > 0:  # the reaching gate: paused while |s| ≥ s_g
            g = g * np.maximum(0.0, 1.0 - np.abs(s) / c.pe_reach_gate)
        rate = (np.array(c.gamma) * phi * w_dz[:, None] + q * np.array(c.gamma_pe) * psi * g[:, None]
                - c.sigma * (th - np.array(c.theta0)))
    lo, hi = np.array(c.theta_min), np.array(c.theta_max)
    rate = np.where(((th >= hi) & (rate > 0)) | ((th <= lo) & (rate < 0)), 0.0, rate)  # eq. (13)
    th_next = np.clip(th + dt * rate, lo, hi)
    return u, s, xh_next, th_next


# The (A14) cases use the law-A14 preset (the v0.1 default); "fofa-default" is the project
# default (composite law, blend), "fofa-composite-all" switches on every term of the composite law
# (its dead zone on s holds 40-55 % of the samples of these runs).
REPLAY_CASES = {
    "fofa-euler": hs.FOFA.scaled_paper_law(discretisation="euler"),
    "fofa-taylor": hs.FOFA.scaled_paper_law(),
    "fofa-c1c2": hs.FOFA.scaled_paper_law(c1=2.0, c2=0.01, beta2=3e-3, gamma=(1e-3, 2e4, 5e2)),
    "fofa-default": hs.FOFA(),
    "fofa-composite-all": hs.FOFA(gamma=(1e-3, 2e4, 5e2), s_dead_zone=0.02, pe_dead_zone=2.0, sigma=0.5,
                                  discretisation="euler"),
    "fofa-paper": hs.FOFA.paper_literal(),
    "lofc-euler": hs.LOFC(discretisation="euler"),
    "lofc-taylor": hs.LOFC(),
}


@pytest.mark.parametrize("case", ["sine1", "p2p"])
@pytest.mark.parametrize("name", list(REPLAY_CASES))
def test_logged_run_obeys_the_control_observer_and_adaptation_laws(plant, name, case):
    """u (eq. 21 / LOFC law), s (eq. 20), x̂ (eq. 16 / ESO) and θ̂ (eqs. 13, 14, A14),
    recomputed sample by sample from the logged arrays, equal the kernel's."""
    ctrl = REPLAY_CASES[name]
    res = hs.simulate(plant, ctrl, case, duration=1.0, noise_std=1e-7, seed=2)
    _check_replay(res, plant)


def test_replay_from_an_initial_offset_covers_the_blend(plant):
    """The default removes an initial offset along the blend of reach_time: the replay of the
    logged run with the blended reference equals the kernel's, and the blend is active."""
    res = hs.simulate(plant, hs.FOFA(), "sine1", duration=1.0, x0=(0.01, 0.0, 0.0), noise_std=1e-7, seed=2)
    assert res.status == "ok"
    _check_replay(res, plant)
    # without the blend the same replay disagrees: it is not vacuous
    u_raw, *_ = replay_model_based(res, plant, blend=False)
    assert np.max(np.abs(u_raw - res.u)) > 1e-3


def _check_replay(res, plant):
    assert res.t.size > 10
    u, s, xh_next, th_next = replay_model_based(res, plant)
    np.testing.assert_allclose(res.aux, s, rtol=1e-7, atol=1e-9 * np.max(np.abs(s)))
    np.testing.assert_allclose(res.u, u, rtol=1e-7, atol=1e-9 * plant.u_max)
    scale = np.max(np.abs(res.x_hat), axis=0)
    for i in range(4):  # per column: each estimate has its own scale
        np.testing.assert_allclose(res.x_hat[1:, i], xh_next[:-1, i], rtol=1e-7, atol=1e-9 * scale[i])
    np.testing.assert_allclose(res.theta_hat[1:], th_next[:-1], rtol=1e-9, atol=0)


@pytest.mark.parametrize("name", ["default", "A14-preset-exact-theta"])
def test_fofa_sliding_variable_converges(plant, name):
    # The default as it is, and the v0.1 test subject: the A14 preset with the exact θ and no
    # adaptation. (At the default k1/k2 = 60/300 with the exact θ and no adaptation the ratio
    # below is 0.107, just over the 0.1 this test asks; with its own θ0 and adaptation, 0.079.)
    # the default from a 1 cm offset without its pre-filter: s0 ≈ k1·k2·e1(0) to reach from (sine1
    # starts on the reference, and the default's β1 reaches s = 0 within a few samples)
    ctrl = (hs.FOFA(reach_time=0.0) if name == "default"
            else hs.FOFA.scaled_paper_law(theta0=plant.theta, gamma=(0.0, 0.0, 0.0)))
    res = hs.simulate(plant, ctrl, "sine1", duration=1.0, x0=(0.01 if name == "default" else 0.0, 0.0, 0.0))
    s = res.aux
    assert np.all(np.isfinite(s))
    # the super-twisting pair keeps s in a small band once converged
    assert np.max(np.abs(s[res.t >= 0.5])) < 0.1 * np.max(np.abs(s))


CTRL_FOR_BOUNDS = {
    "fofa-default": hs.FOFA(),
    "fofa-a14-preset": hs.FOFA.scaled_paper_law(),
    "fofa-printed-gamma": hs.FOFA.scaled_paper_law(gamma=PAPER_GAMMA),  # law A14 with the printed Γ
    "fofa-paper-literal": hs.FOFA.paper_literal(),
    "lofc-default": hs.LOFC(),
    "lofc-printed-gamma": hs.LOFC(gamma=PAPER_LOFC_GAMMA),
}


@pytest.mark.parametrize("noise_std", [0.0, 1e-5])
@pytest.mark.parametrize("name", list(CTRL_FOR_BOUNDS))
def test_adaptation_keeps_theta_hat_in_its_bounds(plant, name, noise_std):
    res = hs.simulate(plant, CTRL_FOR_BOUNDS[name], "sine1", duration=3.0, noise_std=noise_std, seed=5)
    assert res.t.size > 0
    assert_in_bounds(res)
    assert all_finite(*result_arrays(res))


def test_printed_gamma_actually_drives_theta_hat_onto_its_bounds(plant):
    """The bound test above is not vacuous: with the printed Γ the projection is active."""
    res = hs.simulate(plant, CTRL_FOR_BOUNDS["fofa-printed-gamma"], "sine1", duration=3.0)
    lo, hi = np.array(res.controller.theta_min), np.array(res.controller.theta_max)
    at_bound = (res.theta_hat == lo) | (res.theta_hat == hi)
    assert at_bound.any(axis=0).sum() >= 2
    assert_in_bounds(res)


@pytest.mark.parametrize("field", ["gamma", "gamma_pe"])
def test_adaptation_moves_theta_hat(plant, field):
    """A rate > 0 changes θ̂ from θ0, a rate of 0 does not, component by component: Γ of law
    (A14) (on its preset, the v0.1 default) and Γpe of the default's composite law."""
    base = hs.FOFA.scaled_paper_law() if field == "gamma" else hs.FOFA()
    assert min(getattr(base, field)) > 0
    for i in range(3):
        rates = [0.0, 0.0, 0.0]
        rates[i] = getattr(base, field)[i]
        res = hs.simulate(plant, base.replace(**{field: tuple(rates)}), "sine1", duration=2.0)
        assert res.status == "ok"
        moved = np.any(res.theta_hat != res.theta_hat[0], axis=0)
        assert moved[i] and not np.delete(moved, i).any()


def test_paper_literal_fofa_stops_instead_of_dividing_by_theta1(plant):
    ctrl = hs.FOFA.paper_literal()
    assert ctrl.theta_min[0] < 0.0 < ctrl.theta_max[0]  # the printed range includes 0
    duration = 10.0
    res = hs.simulate(plant, ctrl, "sine1", duration=duration)
    assert res.status == "theta1_nonpositive"
    assert not res.ok
    assert "θ̂1" in res.message and f"{res.t_stop:.4f}" in res.message
    assert len(res.t) > 0 and res.t_stop < duration
    assert res.t[-1] < res.t_stop <= res.t[-1] + res.dt + 1e-12
    for a in result_arrays(res):
        assert a.shape[0] == res.t.size
    assert all_finite(*result_arrays(res))
    # every kept sample was computed with θ̂1 > 0; the next update took it to ≤ 0
    assert np.all(res.theta_hat[:, 0] > 0.0)
    assert res.theta_hat[-1, 0] < res.theta_hat[0, 0]


def test_fofa_with_a_negative_theta1_range_needs_the_flag():
    with pytest.raises(hs.ParameterError, match=r"FOFA\.theta_min\[0\] = -1\.0.*allow_nonpositive_theta1"):
        hs.FOFA(theta_min=(-1.0, 100.0, -10.0))
    assert hs.FOFA(theta_min=(-1.0, 100.0, -10.0), allow_nonpositive_theta1=True).theta_min[0] == -1.0


# --------------------------------------------------------------------------- the three controllers


_PID_SINE1 = pytest.mark.xfail(strict=True, reason="measured: the default PID, held to 6 dB / 30° (lowest gain crossover 4.0 rad/s), "
                               "loses tracking on sine1 (π rad/s) at 4.2 s")


@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("case", CASES)
def test_default_configuration_runs_cleanly(default_runs, plant, case, controller):
    if (case, controller) == ("sine1", "pid"):
        pytest.xfail(_PID_SINE1.kwargs["reason"])
    res = default_runs(case, controller)
    ref = hs.reference(case)
    assert res.status == "ok" and res.ok
    assert res.t_stop == pytest.approx(ref.default_duration)
    assert res.t.size == round(ref.default_duration / res.dt) + 1
    assert all_finite(*result_arrays(res))
    assert np.all(np.abs(res.u) <= plant.u_max)
    assert np.all(np.abs(res.x[:, 2]) < plant.Ps)
    # no divergence: the error stays well inside the motion, and does not grow at the end
    amp = np.max(np.abs(res.x_ref[:, 0]))
    assert np.max(np.abs(res.error)) < 0.5 * amp
    end = res.t[-1]
    last, before = res.t > end - 5.0, (res.t > end - 10.0) & (res.t <= end - 5.0)
    e_last, e_before = np.max(np.abs(res.error[last])), np.max(np.abs(res.error[before]))
    if case.startswith("sine"):  # the sine envelope still grows: compare relative to the motion
        e_last /= np.max(np.abs(res.x_ref[last, 0]))
        e_before /= np.max(np.abs(res.x_ref[before, 0]))
    assert e_last < 1.5 * e_before
    if controller != "pid":
        assert_in_bounds(res)


@pytest.mark.parametrize("case", CASES)
def test_the_model_based_controllers_beat_the_pid_in_steady_max_error(default_runs, case):
    """Section 4's ranking against the PID holds in the project defaults (measured, then asserted)."""
    e = {c: steady_max(default_runs(case, c)) for c in CONTROLLERS if (case, c) != ("sine1", "pid")}
    assert e["fofa"] < e.get("pid", np.inf) and e["lofc"] < e.get("pid", np.inf)
    assert default_runs(case, "fofa").metrics()["steady_max_abs_error"] == pytest.approx(e["fofa"])


@pytest.mark.xfail(strict=True, reason="measured: with every default chosen on the same design set (selection study) "
                   "LOFC is the more accurate on the paper's three cases: FOFA 1.6-3.3e-6 m, LOFC 4.7-5.7e-8 m")
@pytest.mark.parametrize("case", CASES)
def test_fofa_beats_lofc_in_steady_max_error(default_runs, case):
    """Section 4's FOFA < LOFC, in the project defaults."""
    assert steady_max(default_runs(case, "fofa")) < steady_max(default_runs(case, "lofc"))


@pytest.mark.parametrize("case, paper_steady", [("sine1", 2.1e-5), ("sine2", 3.1e-5), ("p2p", 2.9e-6)])
def test_fofa_default_is_at_least_as_accurate_as_the_paper_reports(default_runs, case, paper_steady):
    """The steady error the paper quotes for FOFA (Section 4) is an upper bound here."""
    assert steady_max(default_runs(case, "fofa")) < paper_steady


def test_p2p_final_error_settles(default_runs):
    """Point-to-point: after the last move the FOFA error is tiny and stays so."""
    res = default_runs("p2p", "fofa")
    wp = hs.reference("p2p").waypoints
    rest = res.t >= wp[-1][0] + hs.reference("p2p").move_time + 1.0
    assert np.max(np.abs(res.error[rest])) < 1e-5


@pytest.mark.parametrize("configuration", ["default", "paper"])
@pytest.mark.parametrize("name", CONTROLLERS)
def test_make_controller_configurations(name, configuration):
    ctrl = make_controller(name, configuration)
    cls = {"fofa": hs.FOFA, "lofc": hs.LOFC, "pid": hs.PID}[name]
    assert isinstance(ctrl, cls)
    assert ctrl == (cls.paper_literal() if configuration == "paper" else cls())


def test_paper_literal_values_are_the_printed_ones():
    f = hs.FOFA.paper_literal()
    assert (f.k1, f.k2, f.L, f.beta1, f.eps, f.lam) == (120.0, 700.0, 5000.0, 10.0, 1e-4, 1e-3)
    assert f.gamma == (8.0, 1e8, 1e7)
    assert f.theta0 == (0.1, 200.0, 1.0)
    assert f.theta_min == (-1.0, 100.0, -10.0) and f.theta_max == (10.0, 1e4, 100.0)
    assert f.beta2_effective == pytest.approx(2 * 1e-4 * 10.0)  # Theorem 1, condition (2)
    lofc = hs.LOFC.paper_literal()
    assert (lofc.k1, lofc.k2, lofc.kL, lofc.gamma) == (8.0, 5.0, 5.0, (2.0, 3920.0, 200.0))
    p = hs.PID.paper_literal()
    assert (p.kp, p.ki, p.kd) == (4000.0, 2000.0, 4500.0)


def test_controller_replace_revalidates():
    assert hs.FOFA().replace(k1=50.0).k1 == 50.0
    with pytest.raises(hs.ParameterError, match=r"FOFA\.k1 = -1"):
        hs.FOFA().replace(k1=-1)
    with pytest.raises(hs.ParameterError, match=r"LOFC\.kL = 0"):
        hs.LOFC().replace(kL=0)
    with pytest.raises(hs.ParameterError, match=r"PID\.kd = -4"):
        hs.PID().replace(kd=-4)


# --------------------------------------------------------------------------- PID and its linear analysis


@pytest.mark.parametrize("pid", [hs.PID(), hs.PID(kp=10.0, ki=50.0, kd=4.0, tau_d=1e-3),
                                 hs.PID(kp=30.0, ki=5.0, kd=2.0, tau_d=5e-4)],
                         ids=["default", "filtered", "other"])
def test_sampled_pid_small_signal_response_matches_the_loop_matrix(plant, pid):
    """analysis.pid_loop_matrix iterated from the same initial state reproduces the
    simulated regulation transient (the plant is linear to O(P_L/Ps) at this amplitude)."""
    dt, y0 = 5e-4, 1e-5
    zero_ref = lambda t: (0 * t, 0 * t, 0 * t, 0 * t)  # noqa: E731
    # the regulation transient of the loop itself: no pre-filter blending the offset away
    res = hs.simulate(plant, pid.replace(reach_time=0.0), zero_ref, duration=0.5, dt=dt, disturbance=None,
                      x0=(y0, 0.0, 0.0))
    assert res.status == "ok"
    m = pid_loop_matrix(plant, pid, dt)
    z = np.array([y0, 0.0, 0.0, 0.0, -y0, 0.0])  # (y, ẏ, P_L, ∫e, e_prev, D): no derivative kick
    traj = [z]
    for _ in range(res.t.size - 1):
        z = m @ z
        traj.append(z)
    traj = np.array(traj)[:, :3]
    scale = np.max(np.abs(traj), axis=0)
    # the valve's R = √(Ps ∓ P_L) deviates from its linearisation by ~|P_L|/(2Ps) ≲ 1e-4 here
    assert np.max(np.abs(res.x[:, 2])) < 1e-3 * plant.Ps
    assert np.all(np.max(np.abs(res.x - traj), axis=0) < 1e-3 * scale)
    # and the spectral radius says whether the transient dies out
    rho = pid_spectral_radius(plant, pid, dt)
    z = np.array([y0, 0.0, 0.0, 0.0, -y0, 0.0])
    far = np.linalg.matrix_power(m, 200000) @ z
    assert (np.max(np.abs(far)) < y0) == (rho < 1.0)


def test_printed_pid_gains_are_unstable_when_sampled(plant):
    """kp, ki, kd = 4000, 2000, 4500 at 0.5 ms: spectral radius > 1, and the simulated
    regulation from a 1 µm offset grows until the valve saturates."""
    pid = hs.PID.paper_literal()
    assert pid_spectral_radius(plant, pid, 5e-4) > 1.0
    zero_ref = lambda t: (0 * t, 0 * t, 0 * t, 0 * t)  # noqa: E731
    res = hs.simulate(plant, pid, zero_ref, duration=0.2, disturbance=None, x0=(1e-6, 0.0, 0.0))
    assert np.max(np.abs(res.u)) == plant.u_max
    assert np.max(np.abs(res.x[:, 0])) > 10 * 1e-6


def test_pid_is_the_printed_law(plant):
    """u_k = kp·e_k + ki·Σ_{j<k} e_j·dt + kd·(e_k − e_{k−1})/dt (unfiltered), from the arrays."""
    pid = hs.PID(kp=7.0, ki=3.0, kd=0.5, tau_d=0.0)
    res = hs.simulate(plant, pid, "sine1", duration=0.5)
    e = res.x_ref[:, 0] - res.y_meas
    integral = np.concatenate([[0.0], np.cumsum(e)[:-1]]) * res.dt
    deriv = np.concatenate([[0.0], np.diff(e)]) / res.dt
    u = np.clip(pid.kp * e + pid.ki * integral + pid.kd * deriv, -plant.u_max, plant.u_max)
    np.testing.assert_allclose(res.u, u, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(res.aux, deriv, rtol=1e-9, atol=1e-9)
    assert res.x_hat is None and res.theta_hat is None


def test_run_scenario_uses_the_named_reference(plant):
    res = run_scenario("sine2", "pid", duration=1.0)
    np.testing.assert_array_equal(res.x_ref, hs.reference("sine2").evaluate(res.t))
