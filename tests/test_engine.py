"""The engine's contracts: one declaration per field, one status enum, batch = simulate run by
run, failures that stay local, input errors before any run, the order of operations (delay,
zero-order hold, the controller's own design plant) and the plant-model interface."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import hydroservo as hs
from hydroservo import registry, status
from hydroservo.fields import field_specs

PARAM_CLASSES = [hs.PlantParams, hs.ServoValvePlantParams, hs.TwoChamberPlantParams, hs.FOFA, hs.LOFC, hs.PID, hs.PIDFF]


# --------------------------------------------------------------------------- declarations


@pytest.mark.parametrize("cls", PARAM_CLASSES, ids=lambda c: c.__name__)
def test_packed_layout_follows_the_field_declarations(cls):
    """Each packed field sits at its slot, with its width; derived constants follow; nothing overlaps."""
    obj = cls()
    arr = obj.to_array()
    specs = field_specs(cls)
    covered = np.zeros(arr.size, dtype=int)
    for name, start in cls.SLOTS._asdict().items():
        spec = specs.get(name)
        width = 1 if spec is None else spec.width
        covered[start:start + width] += 1
        if spec is None:  # a derived constant
            assert arr[start] == getattr(obj, name)
        elif spec.check == "choice":
            assert arr[start] == spec.choices.index(getattr(obj, name))
        else:
            value = getattr(obj, spec.pack or name)
            np.testing.assert_array_equal(arr[start:start + width], np.atleast_1d(value))
    assert np.all(covered == 1) and arr.size == len(covered)
    unpacked = {n for n, s in specs.items() if not s.packed}
    assert set(specs) == set(cls.SLOTS._fields) - set(cls.DERIVED) | unpacked


def test_a_base_layout_is_a_prefix_of_its_subclass():
    """Kernels of the paper plant read the servo-valve plant's array with the base slots."""
    base, sub = hs.PlantParams.SLOTS._asdict(), hs.ServoValvePlantParams.SLOTS._asdict()
    assert all(sub[k] == v for k, v in base.items())
    np.testing.assert_array_equal(hs.ServoValvePlantParams().to_array()[:len(hs.PlantParams().to_array())],
                                  hs.PlantParams().to_array())


@pytest.mark.parametrize("cls", PARAM_CLASSES, ids=lambda c: c.__name__)
def test_every_field_is_documented_with_its_unit(cls):
    for name, spec in field_specs(cls).items():
        assert spec.doc, name
        assert f"    {name} : " in cls.__doc__
        if spec.unit:
            assert f"[{spec.unit}]" in cls.__doc__


def test_status_codes_are_the_enum_positions():
    assert [s.code for s in hs.Status] == list(range(len(hs.Status)))
    assert (status.OK, status.PRESSURE_LIMIT, status.THETA1_NONPOSITIVE, status.NONFINITE,
            status.POSITION_LIMIT, status.END_STOP, status.LOST_TRACKING) == tuple(s.code for s in hs.Status)
    for s in hs.Status:
        assert hs.Status.from_code(s.code) is s and s == s.value and str(s) == s.value
        assert s.text and (s is hs.Status.OK or "at t = 1.5000 s" in s.describe(1.5))


def test_registry_lists_the_builtins():
    assert list(registry.controllers()) == ["fofa", "lofc", "pid", "pidff"]
    assert list(registry.plants()) == ["ideal_valve", "servo_valve", "two_chamber"]
    assert registry.entry_for_controller(hs.LOFC()).display == "LOFC" == hs.LOFC.name
    with pytest.raises(hs.ParameterTypeError, match="registered controller: FOFA, LOFC, PID or PIDFF"):
        registry.entry_for_controller(object())


# --------------------------------------------------------------------------- batch = simulate


def _assert_same_run(a, b):
    assert a.status == b.status and a.t_stop == b.t_stop
    for name in ("t", "x", "y_meas", "u", "aux", "x_ref", "x_ob"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    for name in ("x_hat", "theta_hat", "valve_root"):
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None)
        if x is not None:
            np.testing.assert_array_equal(x, y, err_msg=name)
    assert hs.metrics(a) == hs.metrics(b)


def _mixed_runs():
    """One batch with every controller on both plant models, noise, delay and initial offsets."""
    plants = [hs.PlantParams(), hs.ServoValvePlantParams(tau_v=1e-3), hs.PlantParams(kt=1.5e-7)]
    ctrls = [hs.FOFA(), hs.LOFC(), hs.PID(kp=10.0, ki=2000.0, kd=4.0)]
    runs = []
    for i, (p, c) in enumerate((p, c) for p in plants for c in ctrls):
        runs.append(dict(plant=p, controller=c, reference=("sine1", "sine2", "p2p")[i % 3], seed=i,
                         noise_std=(0.0, 1e-6)[i % 2], delay_samples=(i // 2) % 2, x0=(0.002 * (i % 3), 0.0, 0.0)))
    return runs


def test_batch_run_i_is_bit_identical_to_simulate():
    runs = _mixed_runs()
    batch = hs.simulate_batch([r["plant"] for r in runs], [r["controller"] for r in runs],
                              [r["reference"] for r in runs], duration=1.0, seeds=[r["seed"] for r in runs],
                              noise_std=[r["noise_std"] for r in runs],
                              delay_samples=[r["delay_samples"] for r in runs], x0=[r["x0"] for r in runs],
                              keep="series")
    assert len(batch) == len(runs) == 9
    for i, r in enumerate(runs):
        solo = hs.simulate(r["plant"], r["controller"], r["reference"], 1.0, seed=r["seed"],
                           noise_std=r["noise_std"], delay_samples=r["delay_samples"], x0=r["x0"])
        _assert_same_run(batch[i], solo)
        series_only = ("observer_rms_error", "warnings")  # these need the time series
        assert batch.metrics_of(i) == {k: v for k, v in hs.metrics(solo).items() if k not in series_only}
        assert batch.metrics["steady_max_abs_error"][i] == hs.metrics(solo)["steady_max_abs_error"]


@pytest.mark.parametrize("keep", ["series", "metrics"])
def test_a_batch_on_two_threads_is_the_batch_on_one_bit_for_bit(keep):
    """A batch cut into pieces over a pool of threads (kernel.run_threaded) computes every run as
    the calling thread does: noise from each run's own seed, logs and metrics bit for bit, with
    pieces of one run and of several (9 runs on 2 threads: pieces of 2, the last of 1)."""
    m = 9
    kw = dict(duration=0.5, seeds=range(m), noise_std=1e-6, keep=keep,
              x0=[(0.001 * (i - 4), 0.0, 0.0) for i in range(m)])
    one = hs.simulate_batch(hs.PlantParams(), hs.FOFA(), "sine2", threads=1, **kw)
    two = hs.simulate_batch(hs.PlantParams(), hs.FOFA(), "sine2", threads=2, **kw)
    for i in range(m):
        if keep == "series":
            _assert_same_run(one[i], two[i])
        assert one.metrics_of(i) == two.metrics_of(i)
    assert len({one.metrics["steady_max_abs_error"][i] for i in range(m)}) == m  # nine different runs


def test_the_pieces_of_a_threaded_batch_cover_every_run_once():
    """run_threaded hands each run's rows to exactly one call, as views (written in place)."""
    from hydroservo.simulation import kernel

    seen = []

    def loop(*args):
        cps, n_valid = args[kernel._PARAMS.index("cps")], args[kernel._PARAMS.index("n_valid")]
        seen.append(cps[:, 0].copy())
        n_valid[:] = cps[:, 0].astype(np.int64)

    m = 11
    args = [np.zeros(0)] * len(kernel._PARAMS)
    for name in kernel.PER_RUN:
        args[kernel._PARAMS.index(name)] = np.zeros((m, 2)) if name in ("cps", "pps") else np.zeros(m, dtype=np.int64)
    args[kernel._PARAMS.index("cps")][:, 0] = np.arange(m)
    args[kernel._PARAMS.index("x_logs")] = np.zeros((0, 0, 3))
    kernel.run_threaded(loop, tuple(args), 3)
    assert sorted(np.concatenate(seen).tolist()) == list(range(m)) and len(seen) > 1
    assert args[kernel._PARAMS.index("n_valid")].tolist() == list(range(m))


def test_packed_parameters_are_computed_once_and_handed_out_as_copies():
    ctrl = hs.FOFA()
    a = ctrl.to_array()
    a[:] = -1.0  # the caller's copy
    b = ctrl.to_array()
    assert b is not a and np.all(b != -1.0)
    np.testing.assert_array_equal(b, hs.FOFA().to_array())
    assert ctrl == hs.FOFA() and hash(ctrl) == hash(hs.FOFA()) and repr(ctrl) == repr(hs.FOFA())
    changed = ctrl.replace(k1=50.0)
    assert changed.to_array()[hs.FOFA.SLOTS.k1] == 50.0 and ctrl.to_array()[hs.FOFA.SLOTS.k1] != 50.0


def test_a_small_call_does_not_read_the_available_memory(monkeypatch):
    from hydroservo.simulation import memory

    def unreadable():
        raise AssertionError("read")

    monkeypatch.setattr(memory, "available_bytes", unreadable)
    memory.check_memory(memory.SMALL_CALL, n=10, dt=5e-4, keep_series=True)
    with pytest.raises(AssertionError, match="read"):
        memory.check_memory(memory.SMALL_CALL + 1, n=10, dt=5e-4, keep_series=True)
    with pytest.raises(memory.MemoryBudgetError):  # a given figure is always checked
        memory.check_memory(1000, n=10, dt=5e-4, keep_series=True, available=1000)


def test_metrics_only_batch_matches_a_series_batch():
    kw = dict(duration=0.5, seeds=range(4), noise_std=1e-6)
    a = hs.simulate_batch(hs.PlantParams(), hs.FOFA(), "sine2", **kw)
    b = hs.simulate_batch(hs.PlantParams(), hs.FOFA(), "sine2", keep="series", **kw)
    for name in a.metrics:
        np.testing.assert_array_equal(a.metrics[name], b.metrics[name])
    with pytest.raises(hs.ParameterError, match="keep"):
        a[0]
    assert len({float(m) for m in a.metrics["max_abs_error"]}) == 4  # four seeds, four realisations


def test_decimated_series_are_the_full_series_thinned():
    full = hs.simulate(hs.PlantParams(), hs.LOFC(), "sine1", 0.5)
    dec = hs.simulate_batch(hs.PlantParams(), hs.LOFC(), "sine1", duration=0.5, keep="series", decimate=7)[0]
    np.testing.assert_array_equal(dec.t, full.t[::7])
    np.testing.assert_array_equal(dec.x, full.x[::7])
    np.testing.assert_array_equal(dec.u, full.u[::7])
    assert hs.metrics(dec)["max_abs_error"] == hs.metrics(full)["max_abs_error"]  # from the online summary
    with pytest.raises(hs.ParameterError, match="decimated"):
        hs.metrics(dec, steady_window=0.1)


@pytest.mark.parametrize("controller, reference, duration", [
    (hs.FOFA(), "sine2", 0.5),
    (hs.FOFA.paper_literal(), "sine1", 1.0),  # stops early: its last logged row is a valid sample
])
def test_simulate_decimated_is_the_full_run_thinned(controller, reference, duration):
    full = hs.simulate(hs.PlantParams(), controller, reference, duration)
    dec = hs.simulate(hs.PlantParams(), controller, reference, duration, decimate=7)
    assert dec.log_every == 7 and dec.status == full.status and dec.t_stop == full.t_stop
    for name in ("t", "x_ref", "x", "x_ob", "y_meas", "u", "x_hat", "theta_hat", "aux", "valve_root"):
        np.testing.assert_array_equal(getattr(dec, name), getattr(full, name)[::7], err_msg=name)
    np.testing.assert_array_equal(dec.summary, full.summary)  # every sample, in the loop
    m_dec, m_full = hs.metrics(dec), hs.metrics(full)
    obs_dec, obs_full = m_dec.pop("observer_rms_error"), m_full.pop("observer_rms_error")
    assert m_dec == m_full
    if obs_full is None:  # stopped before the final window
        assert obs_dec is None
    else:  # the observer's error is the one metric read from the series: over the kept samples
        window = full.t > full.duration - full.steady_window + 0.5 * full.dt  # the final window
        kept = window & (np.arange(full.t.size) % 7 == 0)
        rms = np.sqrt(np.mean((full.x_hat[kept] - full.x_ob[kept]) ** 2, axis=0))
        np.testing.assert_allclose(obs_dec, rms, rtol=1e-12)
        assert obs_dec != obs_full


@pytest.mark.parametrize("bad", [0, -3, 2.5, "7", True])
def test_simulate_refuses_a_bad_decimate(bad):
    with pytest.raises((hs.ParameterError, hs.ParameterTypeError), match="decimate"):
        hs.simulate(hs.PlantParams(), hs.LOFC(), "sine2", 0.01, decimate=bad)


def test_one_diverging_run_spoils_no_other():
    ctrls = [hs.FOFA(), hs.FOFA.paper_literal(), hs.LOFC()]
    batch = hs.simulate_batch(hs.PlantParams(), ctrls, "sine1", duration=1.0, keep="series")
    assert list(batch.status) == ["ok", "theta1_nonpositive", "ok"]
    assert batch.t_stop[1] == pytest.approx(0.344) and "θ̂1 reached 0" in batch.messages[1]
    for i in (0, 2):
        _assert_same_run(batch[i], hs.simulate(hs.PlantParams(), ctrls[i], "sine1", 1.0))
    stopped = batch[1]
    assert stopped.t[-1] < 0.344 and np.all(np.isfinite(stopped.x))  # its data are kept
    assert batch.to_dataframe().loc[1, "status"] == "theta1_nonpositive"


@pytest.mark.parametrize("kwargs, match", [
    (dict(seeds=[0, 1], noise_std=[0.0, 1e-6, 2e-6]), "same length"),
    (dict(noise_std=[0.0, float("nan")], seeds=[0, 1]), r"noise_std\[1\] = nan"),
    (dict(delay_samples=[0, 2], seeds=[0, 1]), r"delay_samples\[1\] = 2"),
    (dict(seeds=[0, -1]), r"seeds\[1\] = -1"),
    (dict(x0=[(0.0, 0.0, 0.0), (0.0, 0.0, 8e6)]), r"x0\[1\]\[2\]"),
    (dict(keep="all"), "keep = 'all'"),
    (dict(seeds=[]), "at least one run"),
])
def test_bad_batch_input_is_refused_before_any_run(kwargs, match, monkeypatch):
    from hydroservo.simulation import groups

    calls = []
    monkeypatch.setattr(groups, "loop_for", lambda *e: lambda *a: calls.append(a))
    with pytest.raises((hs.ParameterError, hs.ParameterTypeError), match=match):
        hs.simulate_batch(hs.PlantParams(), hs.FOFA(), "sine2", duration=0.1, **kwargs)
    assert calls == []


def test_a_bad_input_signal_of_a_late_run_stops_the_batch_before_any_run(monkeypatch):
    from hydroservo.simulation import groups

    calls = []
    monkeypatch.setattr(groups, "loop_for", lambda *e: lambda *a: calls.append(a))
    bad = hs.Disturbance(force=lambda t: np.where(t > 0.05, np.nan, 0.0))
    with pytest.raises(hs.ParameterError, match="disturbance.force"):
        hs.simulate_batch(hs.PlantParams(), [hs.PID(), hs.FOFA()], "sine2", duration=0.1,
                          disturbance=["paper", bad])
    assert calls == []


# --------------------------------------------------------------------------- order of operations


@pytest.mark.parametrize("delay", [0, 1])
@pytest.mark.parametrize("ctrl", [hs.FOFA(), hs.PID()], ids=["fofa", "pid"])
def test_the_plant_receives_u_k_or_u_k_minus_1(ctrl, delay):
    """Zero-order hold and computation delay: the closed loop's plant trajectory is the open
    loop driven by the logged commands, shifted by ``delay`` samples (u_{-1} = 0)."""
    res = hs.simulate(hs.PlantParams(), ctrl, "sine2", 0.5, delay_samples=delay, disturbance=None)
    u = res.u[:-1] if delay == 0 else np.concatenate([[0.0], res.u[:-2]])
    ol = hs.simulate_open_loop(hs.PlantParams(), u, duration=0.5)
    np.testing.assert_array_equal(ol.x, res.x)


def test_one_sample_of_delay_costs_fofa_accuracy():
    a = hs.metrics(hs.simulate(hs.PlantParams(), hs.FOFA(), "sine2", 6.0))
    b = hs.metrics(hs.simulate(hs.PlantParams(), hs.FOFA(), "sine2", 6.0, delay_samples=1))
    assert b["steady_max_abs_error"] > 2.0 * a["steady_max_abs_error"]


def test_the_controller_uses_its_own_supply_pressure_not_the_plants():
    """R is evaluated with the controller's nominal Ps and the measured P_L; the true plant's Ps
    only acts through the plant."""
    true = hs.PlantParams(Ps=8e6)
    res = hs.simulate(true, hs.FOFA(), "sine2", 0.5)
    r_expected = np.sqrt(hs.FOFA().Ps - np.sign(res.u) * res.x[:, 2])
    np.testing.assert_allclose(res.valve_root[1:], r_expected[1:], rtol=1e-12)
    same_design = hs.simulate(hs.PlantParams(), hs.FOFA(), "sine2", 0.5)
    other_design = hs.simulate(hs.PlantParams(), hs.FOFA(Ps=8e6), "sine2", 0.5)
    assert not np.array_equal(same_design.u, other_design.u)


@pytest.mark.parametrize("y0", [0.013, -0.007, 0.0, -0.0])
def test_the_prefilter_past_its_blend_is_the_blend_formula_bit_for_bit(y0):
    """offset_blend stops evaluating blend7 once τ = k·dt/T reaches 1 (its counter becomes −1):
    every sample, before and after, is the formula x_d + δ0·(1 − b0), ẋ_d − δ0·b1/T, … of the
    reference pre-filter with b = blend7(k·dt/T), bit for bit (signed zeros included)."""
    from hydroservo.controllers.prefilter import offset_blend
    from hydroservo.signals.references import blend7

    dt, t_reach, n = 5e-4, 0.01, 60  # the blend ends at sample 20
    st = np.zeros(2)
    rng = np.random.default_rng(0)
    for k in range(n):
        ref = rng.normal(size=4) if k % 3 else np.array([-0.0, 0.0, -0.0, 0.0])
        got = np.array(offset_blend(st, 0, y0 if k == 0 else 1.0, *ref, t_reach, dt))
        d0 = y0 - ref[0] if k == 0 else d0  # δ0, taken at the first sample
        b0, b1, b2, b3 = blend7(k * dt / t_reach)
        want = np.array([ref[0] + d0 * (1.0 - b0), ref[1] - d0 * b1 / t_reach,
                         ref[2] - d0 * b2 / (t_reach * t_reach), ref[3] - d0 * b3 / (t_reach * t_reach * t_reach)])
        np.testing.assert_array_equal(got.view(np.uint64), want.view(np.uint64), err_msg=f"sample {k}")
    assert st[0] == -1.0 and st[1] == d0


# --------------------------------------------------------------------------- the servo-valve plant


def _valve_rhs(plant, u):
    def rhs(t, x):
        y, v, p_load, xv = x
        q = plant.kt * xv * math.sqrt(plant.Ps - np.sign(xv) * p_load)  # eq. (5), driven by the spool
        acc = (plant.A * p_load - plant.B * v) / plant.m  # eq. (1)
        dp = 4.0 * plant.beta_e / plant.Vt * (-plant.A * v - plant.Ct * p_load + q)  # eq. (2)
        return [v, acc, dp, (u - xv) / plant.tau_v]  # τv·ẋv = u − xv
    return rhs


@pytest.mark.parametrize("tau_v", [5e-4, 2e-3])
def test_servo_valve_open_loop_matches_solve_ivp(tau_v):
    plant = hs.ServoValvePlantParams(tau_v=tau_v)
    dt, n = 5e-4, 400
    u = np.repeat([1.0, -0.5, 2.0, 0.0], n // 4)
    x = np.zeros(4)
    ref = [x.copy()]
    for k in range(n):
        sol = solve_ivp(_valve_rhs(plant, u[k]), (k * dt, (k + 1) * dt), x, method="DOP853", rtol=1e-12,
                        atol=[1e-15, 1e-13, 1e-6, 1e-13])
        x = sol.y[:, -1]
        ref.append(x.copy())
    ref = np.array(ref)
    scale = np.max(np.abs(ref), axis=0)
    errors = {}
    for substeps in (4, 16, 64):
        ours = hs.simulate_open_loop(plant, u, duration=n * dt, substeps=substeps)
        errors[substeps] = np.max(np.abs(ours.x[:, :3] - ref[:, :3]) / scale[:3])
    # converges on the reference (at second order or better: the flow law has a kink where the
    # spool crosses zero inside a sample, which RK4's stages straddle)
    assert errors[64] <= 2e-8 and errors[16] <= errors[4] / 4 and errors[64] <= errors[16] / 4
    # the spool is integrated exactly: xv(t_k) = u + (xv0 − u)·e^(−dt/τv) per held sample
    xv = [0.0]
    for uk in u:
        xv.append(uk + (xv[-1] - uk) * math.exp(-dt / tau_v))
    np.testing.assert_allclose(ours.x[:, 3], xv, rtol=1e-12, atol=1e-15)


def test_servo_valve_with_no_lag_is_the_ideal_valve():
    a = hs.simulate(hs.ServoValvePlantParams(tau_v=0.0), hs.FOFA(), "sine2", 1.0)
    b = hs.simulate(hs.PlantParams(), hs.FOFA(), "sine2", 1.0)
    np.testing.assert_array_equal(a.x[:, :3], b.x)
    np.testing.assert_array_equal(a.u, b.u)
    assert list(a.columns())[5:9] == ["y", "y_dot", "P_L", "x_v"]


def test_spool_lag_makes_fofa_track_worse():
    errs = [hs.metrics(hs.simulate(hs.ServoValvePlantParams(tau_v=tau), hs.FOFA(), "sine2", 6.0))
            ["steady_max_abs_error"] for tau in (0.0, 2e-3)]
    assert errs[1] > 2.0 * errs[0]


def test_a_users_reference_is_evaluated_anew_on_every_call():
    """Only the package's analytic references are remembered across calls: a user's callable
    may depend on state that changed since the last call."""
    level = {"x": 0.0}

    def ref(t):
        t = np.asarray(t, dtype=float)
        return (np.full_like(t, level["x"]), 0.0 * t, 0.0 * t, 0.0 * t)

    a = hs.simulate(hs.PlantParams(), hs.PID(), ref, 0.05)
    level["x"] = 0.01
    b = hs.simulate(hs.PlantParams(), hs.PID(), ref, 0.05)
    assert np.all(a.x_ref[:, 0] == 0.0) and np.all(b.x_ref[:, 0] == 0.01)
    from hydroservo.simulation import execute as engine

    t = np.arange(101) * 5e-4
    first = engine.evaluate_reference(hs.reference("sine2"), t)
    assert engine.evaluate_reference(hs.reference("sine2"), t) is first  # an equal analytic one: remembered
    assert not first.flags.writeable  # shared, so read-only


def test_batch_dataframe_keeps_the_plant_parameters_it_varied():
    """to_dataframe() has one column per plant parameter, so a batch over plants can be read
    back: each row holds its own run's plant values."""
    pytest.importorskip("pandas")
    plants = [hs.PlantParams(m=40.0), hs.PlantParams(m=80.0, B=120.0), hs.ServoValvePlantParams(tau_v=1e-3)]
    df = hs.simulate_batch(plants, hs.LOFC(), "sine2", duration=0.5).to_dataframe()
    assert list(df["plant.m"]) == [40.0, 80.0, hs.PlantParams().m]
    assert list(df["plant.B"]) == [hs.PlantParams().B, 120.0, hs.PlantParams().B]
    assert df["plant.tau_v"].isna().tolist() == [True, True, False] and df["plant.tau_v"].iloc[2] == 1e-3


def test_warm_loops_compiles_into_the_cache_that_a_run_then_uses():
    """simulation.warm: a warmed loop is in numba's on-disk index (what a cold report's second
    process leaves for the first) and the next run of that (controller, plant model) compiles
    nothing, whether it keeps metrics only or its series (one compiled loop serves both)."""
    from hydroservo.simulation import kernel, warm

    assert warm.warm_loops([(hs.LOFC(), hs.PlantParams())]) == 1
    assert warm.cached_loops() >= 1
    before = len(kernel.run_many.overloads)
    hs.simulate_batch(hs.PlantParams(), hs.LOFC(k1=61.0), "p2p", 0.01, keep="metrics", seeds=range(2))
    hs.simulate_batch(hs.PlantParams(), hs.LOFC(k1=61.0), "p2p", 0.01, keep="series", seeds=range(2))
    hs.simulate(hs.PlantParams(), hs.LOFC(), "sine1", 0.01)
    assert len(kernel.run_many.overloads) == before
