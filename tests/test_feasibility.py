"""hs.feasibility: each limit met and not met, against figures this file computes itself from the
documented formulas (the load pressure, the valve's speed at u_max with the load, Ps·A, the
half-stroke, the margin); the paper's cases on the paper's plant; the errors it raises."""

from __future__ import annotations

import math

import numpy as np
import pytest

import hydroservo as hs
from hydroservo.analysis.feasibility import DEFAULT_MARGIN

DT = 5e-4


def pure_sine(a: float, w: float):
    """x = a·sin(w t) from t = 0 (no ramp): peak speed a·w, peak acceleration a·w²."""
    return hs.CallableReference(lambda t: (a * np.sin(w * t), a * w * np.cos(w * t), -a * w * w * np.sin(w * t),
                                           -a * w**3 * np.cos(w * t)), name="pure sine", default_duration=2.0)


def expected(plant: hs.PlantParams, ref, duration: float, margin: float = DEFAULT_MARGIN, force_d=0.0, speed_d=0.0):
    """The three checks, written out here: (need, capacity, ratio, t) of velocity and force."""
    t = np.arange(round(duration / DT) + 1) * DT
    x = ref.evaluate(t)
    v, a = np.abs(x[:, 1]), np.abs(x[:, 2])
    f = plant.m * a + plant.B * v + force_d
    p_need = f / plant.A
    v_cap = np.maximum(plant.kt * plant.u_max * np.sqrt(np.maximum(plant.Ps - p_need, 0.0)) - plant.Ct * p_need, 0.0)
    v_cap = v_cap / plant.A
    need_v = v + speed_d
    with np.errstate(divide="ignore", invalid="ignore"):
        r_v = np.where(need_v > 0, need_v / v_cap, 0.0)
    kv, kf = int(np.argmax(r_v)), int(np.argmax(f))
    cap_f = plant.Ps * plant.A
    return {"velocity": (need_v[kv], v_cap[kv], r_v[kv], t[kv]), "force": (f[kf], cap_f, f[kf] / cap_f, t[kf]),
            "max_x": float(np.max(np.abs(x[:, 0]))), "t_x": float(t[np.argmax(np.abs(x[:, 0]))])}


def assert_check(check, need, capacity, ratio, t, met):
    assert check.need == pytest.approx(need, rel=1e-12)
    assert check.capacity == pytest.approx(capacity, rel=1e-12)
    assert check.ratio == pytest.approx(ratio, rel=1e-12)
    assert check.t == pytest.approx(t, abs=1e-12)
    assert check.met is met


# --- velocity -------------------------------------------------------------------------------

LIGHT = hs.PlantParams(m=1.0, B=0.0, Ct=0.0, stroke=100.0)  # a light load: the valve's speed is its no-load speed
# (a long stroke: these references travel up to 1.7 m; travel is tested on its own below)
V0 = LIGHT.kt * LIGHT.u_max * math.sqrt(LIGHT.Ps) / LIGHT.A  # 12.2 m/s


@pytest.mark.parametrize("share, met", [(0.5, True), (1.05, False)])
def test_velocity_light_load_against_the_no_load_speed(share, met):
    """With a 1 kg load the reference's peak speed a·w meets (nearly) the no-load speed
    kt·u_max·√Ps/A: half of it is feasible, 1.05 × (1 − margin) of it is not."""
    w = 2.0 * math.pi
    a = share * (1.0 - DEFAULT_MARGIN) * V0 / w
    f = hs.feasibility(LIGHT, pure_sine(a, w), 2.0)
    assert f.velocity.ratio == pytest.approx(share * (1.0 - DEFAULT_MARGIN), rel=2e-3)
    assert f.velocity.met is met and f.feasible is met
    assert f.limits == (() if met else ("velocity",))
    assert_check(f.velocity, *expected(LIGHT, pure_sine(a, w), 2.0)["velocity"], met)


LOADED = hs.PlantParams(m=20.0, B=20.0, Ct=5e-11, stroke=100.0)  # friction and leakage take speed away


@pytest.mark.parametrize("a, met", [(10.0, True), (22.0, False)])
def test_velocity_with_load_friction_and_leakage(a, met):
    """A slow, long sine (5 or 11 m/s at 0.5 rad/s, so the force stays small): the speed at
    u_max is lowered by the load pressure sample by sample, and the worst sample is where
    |ẋ_d| / v_cap is largest."""
    ref = pure_sine(a, 0.5)
    f = hs.feasibility(LOADED, ref, 2.0)
    need, cap, ratio, t = expected(LOADED, ref, 2.0)["velocity"]
    assert_check(f.velocity, need, cap, ratio, t, met)
    assert cap < V0  # the load takes speed away
    assert f.force.met and f.limits == (() if met else ("velocity",))


def test_velocity_message_names_the_limit_and_the_figures():
    f = hs.feasibility(LOADED, pure_sine(22.0, 0.5), 2.0)
    v = f.velocity
    assert not f.feasible and f.message.startswith("not feasible: velocity needs")
    assert f"{v.need:.3g} m/s at t = {v.t:.3g} s; the valve gives {v.capacity:.3g} m/s at u_max with the load" \
        in f.message
    assert "\n" not in f.message
    text = str(f)
    assert f.message in text and "velocity: NOT met" in text and "force:" in text


# --- force ----------------------------------------------------------------------------------

@pytest.mark.parametrize("m, met", [(40.0, True), (400.0, False)])
def test_force_against_the_stall_force(m, met):
    """Peak m·|ẍ_d| + B·|ẋ_d| against Ps·A = 1.4 kN: 40 kg at 3.9 m/s² is 12 % of it, 400 kg 113 %."""
    plant = hs.PlantParams(m=m)
    ref = pure_sine(0.1, 2.0 * math.pi)
    f = hs.feasibility(plant, ref, 2.0)
    assert_check(f.force, *expected(plant, ref, 2.0)["force"], met)
    assert f.force.capacity == pytest.approx(7e6 * 2e-4)
    w = 2 * math.pi  # peak of m·a·w²·|sin| + B·a·w·|cos| is a·w·√((m·w)² + B²)
    assert f.force.need == pytest.approx(0.1 * w * math.hypot(m * w, plant.B), rel=1e-5)  # sampled peak
    assert ("force" in f.limits) is (not met)
    if not met:  # where the load pressure reaches Ps the valve gives no speed at all
        assert "velocity" in f.limits and f.velocity.ratio == math.inf


def test_force_message():
    f = hs.feasibility(hs.PlantParams(m=400.0), pure_sine(0.1, 2.0 * math.pi), 2.0)
    assert "force: NOT met, ratio 1.13 (allowed 0.9); needs 1.58 kN at t = " in str(f)
    assert "the cylinder gives 1.4 kN at Ps·A (at most 1.26 kN with the margin)" in str(f)


# --- travel ---------------------------------------------------------------------------------

@pytest.mark.parametrize("stroke, met", [(0.25, True), (0.15, False)])
def test_travel_against_the_half_stroke(stroke, met):
    """max |x_d| = 0.1 m against half the stroke (centred), without a margin."""
    ref = pure_sine(0.1, 2.0 * math.pi)
    f = hs.feasibility(hs.PlantParams(), ref, 2.0, stroke=stroke)
    e = expected(hs.PlantParams(), ref, 2.0)
    assert_check(f.travel, e["max_x"], stroke / 2, e["max_x"] / (stroke / 2), e["t_x"], met)
    assert f.travel.allowed == 1.0
    assert f.limits == (() if met else ("travel",))
    if not met:
        assert "needs ±0.1 m of travel" in f.message and "the stroke gives ±0.075 m (centred)" in f.message


def test_travel_reads_the_plants_stroke_and_the_argument_wins():
    ref = pure_sine(0.1, 2.0 * math.pi)
    plant = hs.PlantParams(stroke=0.15)
    f = hs.feasibility(plant, ref, 2.0)
    assert f.travel.capacity == 0.075 and f.limits == ("travel",)
    assert hs.feasibility(plant, ref, 2.0, stroke=1.0).travel.met  # the argument wins
    assert hs.feasibility(hs.PlantParams(), ref, 2.0).travel.capacity == hs.PlantParams().stroke / 2


# --- the margin, the disturbance, the sampling --------------------------------------------------

def test_the_margin_moves_the_threshold():
    w = 2.0 * math.pi
    ref = pure_sine(0.95 * V0 / w, w)  # 95 % of the no-load speed
    assert not hs.feasibility(LIGHT, ref, 2.0).feasible
    f = hs.feasibility(LIGHT, ref, 2.0, margin=0.0)
    assert f.feasible and f.velocity.allowed == 1.0


def test_the_paper_disturbance_as_a_force_and_a_flow():
    plant = hs.PlantParams()
    ref = pure_sine(0.1, 2.0 * math.pi)
    lam = 4 * plant.beta_e * plant.Ct / plant.Vt
    force_d = plant.m * 2.0 / math.sqrt(1.0 + lam**2)  # L̇ + λL = m·d, d = 2 sin t
    speed_d = 2.0 / plant.hydraulic_natural_frequency**2  # Q_E/A = d·mVt/(4A²βe)
    e = expected(plant, ref, 2.0, force_d=force_d, speed_d=speed_d)
    f = hs.feasibility(plant, ref, 2.0, disturbance="paper")
    assert_check(f.force, *e["force"], True)
    assert_check(f.velocity, *e["velocity"], True)
    assert f.disturbance and not hs.feasibility(plant, ref, 2.0).disturbance
    same = hs.feasibility(plant, ref, 2.0, disturbance=hs.SineDisturbance(2.0, 1.0))
    assert same.force == f.force


def test_samples_at_the_runs_dt_over_the_references_default_duration():
    f = hs.feasibility(hs.PlantParams(), "p2p")
    assert f.duration == 15.0 and f.dt == 5e-4
    assert f.velocity.t == pytest.approx(round(f.velocity.t / 5e-4) * 5e-4)
    coarse = hs.feasibility(hs.PlantParams(), "p2p", 15.0, dt=1e-2)
    assert coarse.dt == 1e-2 and coarse.velocity.need <= f.velocity.need + 1e-12


# --- the paper's cases -------------------------------------------------------------------------

@pytest.mark.parametrize("case", ["sine1", "sine2", "p2p"])
@pytest.mark.parametrize("disturbance", [None, "paper"])
def test_the_papers_cases_are_feasible_on_the_papers_plant(case, disturbance):
    f = hs.feasibility(hs.PlantParams(), case, disturbance=disturbance)
    assert f.feasible and f.limits == () and f.travel.met  # within the default stroke's ±0.6 m
    assert f.message.startswith("feasible:")
    assert f.velocity.ratio < 0.1 and f.force.ratio < 0.2  # far inside: 12 m/s and 1.4 kN against ~1 m/s, ~0.2 kN


# --- errors ------------------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, field, kind", [
    ({"plant": "nominal"}, "plant", hs.ParameterTypeError),
    ({"reference": 3}, "reference", hs.ParameterTypeError),
    ({"reference": "sine3"}, "reference", hs.ParameterError),
    ({"dt": -1e-3}, "dt", hs.ParameterError),
    ({"duration": 1.00025}, "duration", hs.ParameterError),
    ({"duration": 0.0}, "duration", hs.ParameterError),
    ({"stroke": -0.2}, "stroke", hs.ParameterError),
    ({"stroke": "long"}, "stroke", hs.ParameterTypeError),
    ({"margin": 1.0}, "margin", hs.ParameterError),
    ({"margin": -0.1}, "margin", hs.ParameterError),
    ({"disturbance": "strong"}, "disturbance", hs.ParameterTypeError),
])
def test_bad_input_names_the_field(kwargs, field, kind):
    args = {"plant": hs.PlantParams(), "reference": "sine2", **kwargs}
    with pytest.raises(kind) as err:
        hs.feasibility(args.pop("plant"), args.pop("reference"), **args)
    assert err.value.field == field and field in str(err.value)


def test_a_reference_returning_nan_is_refused():
    bad = hs.CallableReference(lambda t: (t * np.nan, t, t, t), default_duration=1.0)
    with pytest.raises(hs.ParameterError, match="NaN"):
        hs.feasibility(hs.PlantParams(), bad)


def test_the_record_is_frozen():
    f = hs.feasibility(hs.PlantParams(), "sine2")
    with pytest.raises(AttributeError):
        f.margin = 0.5  # type: ignore[misc]
    assert isinstance(f, hs.Feasibility) and f.checks == (f.velocity, f.force, f.travel)


def test_a_sine_from_rest_is_checked_for_its_start_and_one_on_its_envelope_is_not():
    """ẋ_d(0) = A·ω with the cylinder at rest: catching it up within the default tracking bound b
    asks m·v0²/(2b) + B·v0 (computed here), against Ps·A with the margin."""
    import math

    from hydroservo.simulation.settings import default_tracking_bound

    plant = hs.PlantParams()
    fast = hs.Sine(0.15, 4 * math.pi, rate=math.inf)  # 1.88 m/s at t = 0
    f = hs.feasibility(plant, fast, 8.0)
    v0 = 0.15 * 4 * math.pi
    b = default_tracking_bound(fast.evaluate(np.arange(16001) * 5e-4)[:, 0], plant)
    assert f.start.need == pytest.approx(plant.m * v0**2 / (2 * b) + plant.B * v0, rel=1e-12)
    assert not f.feasible and f.limits == ("start",) and "catch up" in f.message
    slow = hs.feasibility(plant, hs.Sine(0.05, 4 * math.pi, rate=math.inf), 8.0)
    assert slow.feasible and slow.start.met and slow.start.ratio < 0.5
    assert hs.feasibility(plant, "sine2", 8.0).start is None  # the paper's envelope starts it at rest


# --- the rule the studies share: a run's feasibility -------------------------------------------


def test_a_scenarios_feasibility_is_hs_feasibility_with_the_runs_dt_duration_and_disturbance():
    """Scenario.feasibility (what sweeps, the tuner and the studies ask) is hs.feasibility of the
    run's true plant at its dt over its duration, with its disturbance; the nominal plant the
    controller was designed for plays no part."""
    from hydroservo.analysis.feasibility import run_feasibility

    weak = hs.PlantParams(kt=hs.PlantParams().kt / 100.0)  # a valve 100× smaller: sine2 asks too much flow
    settings = hs.RunSettings(dt=1e-3, duration=6.0)
    sc = hs.Scenario(weak, hs.LOFC(), "sine2", settings, nominal=hs.PlantParams())
    f = sc.feasibility()
    same = hs.feasibility(weak, "sine2", 6.0, dt=1e-3, disturbance="paper")
    assert (f.feasible, f.limits, f.velocity.ratio, f.dt, f.duration, f.disturbance) == \
        (False, ("velocity",), same.velocity.ratio, 1e-3, 6.0, True)
    assert f.reason == "velocity" and same.reason == "velocity"
    ok = hs.Scenario(hs.PlantParams(), hs.LOFC(), "sine2", settings.replace(disturbance="none")).feasibility()
    assert ok.feasible and ok.reason == "" and not ok.disturbance
    # the duration: the settings', else the reference's own
    assert run_feasibility(hs.PlantParams(), "p2p", hs.RunSettings()).duration == hs.reference("p2p").default_duration
    with pytest.raises(hs.ParameterTypeError, match="settings"):
        run_feasibility(hs.PlantParams(), "sine2", {"dt": 1e-3})


def test_an_envelope_points_feasibility_reads_its_plant_relative_to_the_base():
    from hydroservo.experiments.envelope import nominal_point

    p = nominal_point("sine2", **{"plant.kt": 1 / 40})
    f = p.feasibility()
    assert not f.feasible and f.limits == ("velocity",) and f.dt == p.dt
    assert nominal_point("sine2").feasibility().feasible
    short = hs.PlantParams(stroke=0.5)  # sine2 travels ±0.31 m in its 20 s: beyond ±0.25 m
    assert nominal_point("sine2").feasibility(short).limits == ("travel",)


# --------------------------------------------------------------------------- long references, in slices

_SLICED_CASES = [
    ("sine2", {}),
    ("p2p", {"disturbance": "paper"}),
    ("multisine", {"stroke": 0.2}),
    (hs.Sine(0.05, 2 * math.pi * 0.5, rate=math.inf), {"disturbance": "paper"}),  # from rest: the start check
    (hs.Sine(0.3, 2 * math.pi * 2.0, rate=math.inf), {"margin": 0.0}),  # beyond the plant: the worst samples
]


@pytest.mark.parametrize("reference, kwargs", _SLICED_CASES)
@pytest.mark.parametrize("chunk", [1, 997, 4096])
def test_a_reference_checked_in_slices_gives_the_whole_runs_verdict_and_figures(reference, kwargs, chunk,
                                                                                 monkeypatch):
    """A long analytic reference is checked slice by slice (no array of the whole run); every
    figure is that of the check at once: the worst sample of each limit (the first of equal
    ones), its time, and the start check's bound from the whole run's span."""
    from hydroservo.analysis import feasibility as fz

    plant = hs.PlantParams()
    whole = hs.feasibility(plant, reference, 4.0, **kwargs)
    monkeypatch.setattr(fz, "FEASIBILITY_CHUNK", chunk)
    sliced = hs.feasibility(plant, reference, 4.0, **kwargs)
    assert sliced == whole


def test_a_long_reference_is_checked_without_the_whole_runs_arrays():
    import tracemalloc

    plant, ref = hs.PlantParams(), hs.reference("sine2")
    hs.feasibility(plant, ref, 1.0)
    n = 2_000_000  # 1,000 s at 0.5 ms: 256 MB of samples and needs at once
    tracemalloc.start()
    try:
        result = hs.feasibility(plant, ref, n * 5e-4)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert result.feasible
    assert peak < 16 * 8 * n / 4, peak  # a few slices' worth, not the run's


def _worst_by_numpy(x, m, B, A, Ps, kt, u_max, Ct, force_d, speed_d, half_stroke):
    """The rules of the module docstring, written with whole arrays: the test's own reading."""
    vel, acc, pos = np.abs(x[:, 1]), np.abs(x[:, 2]), np.abs(x[:, 0])
    force_need = m * acc + B * vel + force_d
    p_need = force_need / A
    v_cap = np.maximum(kt * u_max * np.sqrt(np.maximum(Ps - p_need, 0.0)) - Ct * p_need, 0.0) / A
    rows = []
    for need, cap in ((vel + speed_d, v_cap), (force_need, np.full_like(vel, Ps * A)), (pos, np.full_like(vel, half_stroke))):
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(need > 0.0, need / cap, 0.0)
        ratio = np.where(np.isnan(ratio), np.inf, ratio)
        k = int(np.argmax(ratio))
        rows.append((ratio[k], need[k], cap[k], k))
    return np.array(rows), float(x[:, 0].min()), float(x[:, 0].max())


@pytest.mark.parametrize("seed", range(6))
def test_the_limits_kernel_is_the_rules_written_with_whole_arrays(seed):
    """worst_samples against the same rules in NumPy, bit for bit, on random samples (plateaus
    and zero capacities included: ties and infinite ratios)."""
    from hydroservo.analysis.feasibility import worst_samples

    rng = np.random.default_rng(seed)
    x = rng.normal(0.0, [0.1, 0.3, 3.0, 30.0], size=(500, 4))
    x[100:140] = x[100]  # a plateau: equal ratios, the first one counts
    p = hs.PlantParams(m=float(rng.uniform(10, 500)), B=float(rng.uniform(0, 500)))
    half = float(rng.choice([0.05, 0.2, np.inf]))
    force_d, speed_d = float(rng.uniform(0, 50)), float(rng.uniform(0, 0.01))
    if seed == 0:
        x[:, 2] = 1e6  # a load pressure past Ps: no valve speed, an infinite velocity ratio
    args = (p.m, p.B, p.A, p.Ps, p.kt, p.u_max, p.Ct, force_d, speed_d, half)
    out = np.empty((3, 4))
    lo, hi = worst_samples(x, *args, out)
    expected, lo_e, hi_e = _worst_by_numpy(x, *args)
    rows = 3 if np.isfinite(half) else 2
    np.testing.assert_array_equal(out[:rows], expected[:rows])
    assert (lo, hi) == (lo_e, hi_e)
    if seed == 0:
        assert out[0, 0] == np.inf
