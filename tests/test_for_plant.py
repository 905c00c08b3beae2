"""The design step ``for_plant`` (issue 12, item 2): a controller designed for a given nominal
plant, its fields for the paper's plant, its bad inputs, the registry's ``design_for``, and the
evidence of docs/interpretation.md ("Designing for a plant: for_plant"): each designed
controller on two other cylinders."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

import hydroservo as hs
from hydroservo import registry
from hydroservo.linear.margins import loop_margins
from hydroservo.config import load_config
from hydroservo.controllers import interface
from hydroservo.controllers import pid_design
from hydroservo.linear.margins import margin_violation
from hydroservo.fields import ParamSet, param, paramset
from hydroservo.simulation.settings import RunSettings

#: The 450 kg / ~59 Hz cylinder of the issue and a 100 kg / 25 Hz one.
HEAVY = hs.PlantParams(m=450, A=3.23e-3, Vt=8.19e-4, beta_e=1.2e9, kt=2.79e-8, Ps=7e6, B=100, Ct=7e-12, u_max=10,
                       stroke=0.25)
MEDIUM = hs.PlantParams(m=100, A=1e-3, Vt=1e-3, beta_e=6.2e8, kt=2e-8, Ps=7e6, B=500, Ct=1e-11, u_max=10, stroke=0.4)
CLASSES = {"fofa": hs.FOFA, "lofc": hs.LOFC, "pid": hs.PID}

CLASSES_ALL = {**CLASSES, "pidff": hs.PIDFF}


def differing(a, b) -> set:
    return {f.name for f in dataclasses.fields(a) if getattr(a, f.name) != getattr(b, f.name)}


@pytest.mark.parametrize("name", CLASSES_ALL)
def test_the_class_defaults_are_the_design_for_the_paper_plant(name):
    cls = CLASSES_ALL[name]
    assert cls.for_plant(hs.PlantParams()) == cls()  # issue 12, item 2: field for field
    assert differing(cls.for_plant(hs.PlantParams()), cls()) == set()


def test_without_a_tolerance_the_defaults_theta_and_omega_move_with_the_plants_theta():
    for cls in (hs.FOFA, hs.LOFC):
        base, c = cls(), cls.for_plant(MEDIUM)
        r = [t / t0 for t, t0 in zip(MEDIUM.theta, hs.PlantParams().theta)]
        for i in range(3):
            assert c.theta_min[i] == pytest.approx(base.theta_min[i] * r[i], rel=1e-14)
            assert c.theta_max[i] == pytest.approx(base.theta_max[i] * r[i], rel=1e-14)
            assert c.theta0[i] == pytest.approx(base.theta0[i] * r[i], rel=1e-14)
    assert hs.FOFA.for_plant(MEDIUM).theta0[0] == pytest.approx(2.0 * MEDIUM.theta[0])  # the safe side, kept
    assert hs.LOFC.for_plant(MEDIUM).theta0 == pytest.approx(MEDIUM.theta)


def test_the_paper_plant_has_time_scale_ratios_one_and_the_rate_limit_is_half_the_paper_sampling_rate():
    assert interface.plant_time_scales(hs.PlantParams()) == (1.0, 1.0)
    assert interface.DESIGN_RATE_LIMIT == 1.0 / (2.0 * RunSettings.dt)


def test_a_model_based_design_starts_at_the_defaults_theta_moved_to_the_plant_with_its_ps_and_u_max():
    plant = HEAVY.replace(Ps=9e6, u_max=8.0)
    for cls in (hs.FOFA, hs.LOFC):
        c = cls.for_plant(plant, 0.3)
        assert c.Ps == 9e6 and c.u_max == 8.0
        assert all(lo <= t <= hi for lo, t, hi in zip(c.theta_min, c.theta0, c.theta_max))
    assert hs.LOFC.for_plant(plant, 0.3).theta0 == pytest.approx(plant.theta)
    # FOFA's θ̂1(0) = 2θ1, held inside the ±30 % box (whose θ1 top is 1.3²/0.7 θ1 = 2.41 θ1)
    assert hs.FOFA.for_plant(plant, 0.3).theta0[0] == pytest.approx(2.0 * plant.theta[0])
    assert hs.PID.for_plant(plant).u_max == 8.0


def test_omega_theta_is_the_range_of_theta_over_the_tolerance_box():
    tol = 0.3
    c = hs.FOFA.for_plant(MEDIUM, tol)
    corners = [MEDIUM.replace(**{f: getattr(MEDIUM, f) * s for f, s in zip(interface.TOLERANCE_FIELDS, signs)}).theta
               for signs in itertools.product((1 - tol, 1 + tol), repeat=len(interface.TOLERANCE_FIELDS))]
    for i in range(3):
        assert c.theta_min[i] == pytest.approx(min(t[i] for t in corners))
        assert c.theta_max[i] == pytest.approx(max(t[i] for t in corners))
    inner = MEDIUM.replace(m=MEDIUM.m * 1.2, beta_e=MEDIUM.beta_e * 0.8, B=MEDIUM.B * 1.1, Ct=MEDIUM.Ct * 0.75).theta
    assert all(lo <= t <= hi for lo, t, hi in zip(c.theta_min, inner, c.theta_max))
    wide = hs.FOFA.for_plant(MEDIUM, 0.6)
    assert wide.theta_min[1] < c.theta_min[1] and wide.theta_max[1] > c.theta_max[1]


def test_the_default_tolerance_is_documented_and_a_degenerate_theta3_gets_an_interior():
    assert 0.0 < interface.DEFAULT_DESIGN_TOLERANCE < 1.0
    for tol in (None, 0.3):  # θ3 = 0: nothing to move the default's bounds by, so the box, with an interior
        c = hs.LOFC.for_plant(MEDIUM.replace(B=0.0, Ct=0.0), tol)
        assert c.theta0[2] == 0.0 and c.theta_min[2] < 0.0 < c.theta_max[2]


@pytest.mark.parametrize("name", CLASSES)
@pytest.mark.parametrize("tolerance", [0.0, 1.0, -0.2, 1.5, math.nan, "0.3"])
def test_a_tolerance_outside_0_1_is_refused_naming_it(name, tolerance):
    with pytest.raises((hs.ParameterError, hs.ParameterTypeError), match=r"for_plant\.tolerance"):
        CLASSES[name].for_plant(hs.PlantParams(), tolerance)


@pytest.mark.parametrize("name", CLASSES)
def test_a_plant_that_is_not_plant_params_is_refused(name):
    with pytest.raises(hs.ParameterTypeError, match=r"for_plant\.plant"):
        CLASSES[name].for_plant({"m": 40.0})


def test_changes_override_the_design_and_are_validated():
    assert hs.FOFA.for_plant(HEAVY, k1=33.0).k1 == 33.0
    assert hs.PID.for_plant(HEAVY, kp=1.0).kp == 1.0
    with pytest.raises(hs.ParameterError, match="k2"):
        hs.LOFC.for_plant(HEAVY, k2=-1.0)


def test_the_gains_follow_the_rule_on_another_plant():
    r_omega, r_speed = interface.plant_time_scales(HEAVY)
    assert r_omega == pytest.approx(18.43, rel=1e-3) and r_speed == pytest.approx(0.01868, rel=1e-3)
    f, lo, p = hs.FOFA.for_plant(HEAVY), hs.LOFC.for_plant(HEAVY), hs.PID.for_plant(HEAVY)
    for k in ("k1", "k2"):  # × r_ω, up to the rate limit
        assert getattr(f, k) == pytest.approx(min(getattr(hs.FOFA(), k) * r_omega, interface.DESIGN_RATE_LIMIT))
    assert f.beta1 == hs.FOFA().beta1  # acts on s, sized by the reference
    assert f.L == pytest.approx(hs.FOFA().L * r_omega ** 2, rel=1e-14)  # x4 grows as θ2 = ω_h²
    for k in ("k1", "k2", "kL"):
        assert getattr(lo, k) == pytest.approx(interface.scaled_rate(getattr(hs.LOFC(), k), r_omega))
    assert lo.omega0 == pytest.approx(hs.LOFC().omega0 * r_omega ** 0.5, rel=1e-14)  # the ESO's power of r_ω
    d = pid_design.loop_design(HEAVY, hs.PID())  # C'(s) = a·C(s/b), a = g·b/r_q
    assert d.a == pytest.approx(d.g * d.b / pid_design.flow_gain_ratio(HEAVY), rel=1e-14)
    shape = d.shape(hs.PID())  # the default's loop, or its PI part (kd = 0)
    assert shape == (hs.PID() if d.derivative else hs.PID(kd=0.0))
    assert p == hs.PID(**pid_design.shape_scaled(shape, d.a, d.b), u_max=HEAVY.u_max)
    assert p.kp == pytest.approx(hs.PID().kp * d.a) and p.ki == pytest.approx(hs.PID().ki * d.a * d.b)
    assert p.kd == pytest.approx(shape.kd * d.a / d.b) and p.tau_d == pytest.approx(hs.PID().tau_d / d.b)


def test_every_builtin_designs_for_a_plant_and_a_controller_without_for_plant_is_refused(monkeypatch):
    for name in CLASSES:
        assert registry.controller_entry(name).designs_for_plant
        assert registry.design_for(name, HEAVY, 0.3) == CLASSES[name].for_plant(HEAVY, 0.3)

    @paramset
    class Bare(ParamSet):
        kp: float = param(1.0, "positive", doc="gain")

    pid = registry.controller_entry("pid")
    entry = dataclasses.replace(pid, name="pvf", cls=Bare)
    monkeypatch.setitem(registry._CONTROLLERS, "pvf", entry)
    assert not entry.designs_for_plant
    with pytest.raises(hs.ParameterError, match="controller 'pvf' has no for_plant: construct it with its own fields"):
        registry.design_for("pvf", HEAVY)


def _references(plant):
    a = plant.stroke / 4.0
    return {"sine2": hs.reference("sine2", amplitude=a), "p2p": hs.reference("p2p", waypoints=((1.0, a), (8.0, 0.0)))}


@pytest.mark.parametrize("plant", [HEAVY, MEDIUM], ids=["450kg", "100kg"])
@pytest.mark.parametrize("name", ["pid", "fofa", "lofc", "pidff"])
def test_designed_controllers_track_other_cylinders(name, plant):
    """The evidence of the doc: sine2 and p2p of amplitude stroke/4, noise-free, Ts = 0.5 ms; the
    doc's table (docs/interpretation.md, "Evidence") gives these runs' errors to 2 digits."""
    controller = registry.design_for(name, plant)
    measured = []
    for case, ref in _references(plant).items():
        res = hs.simulate(plant, controller, ref)
        assert res.status == "ok", (case, res.status)
        steady = hs.metrics(res)["steady_max_abs_error"]
        bound = 2e-2 * plant.stroke / 4.0 if name in ("pid", "pidff") else 1e-5
        assert steady <= bound, (case, steady)
        measured.append(float(f"{steady:.1e}"))
    assert _evidence_cell(f"{plant.m:.0f} kg", name) == measured


def _evidence_cell(cylinder: str, name: str) -> list[float]:
    """The two errors (sine2, p2p) the evidence table of docs/interpretation.md gives."""
    import re

    text = (ROOT / "docs" / "interpretation.md").read_text(encoding="utf-8")
    table = text.split("**Evidence** (`tests/test_for_plant.py::test_designed_controllers_track_other_cylinders`", 1)[1]
    header = next(line for line in table.splitlines() if line.startswith("| cylinder"))
    column = [c.strip() for c in header.strip("|").split("|")].index(f"{name.upper()} sine2 / p2p")
    row = next(line for line in table.splitlines() if line.startswith(f"| {cylinder}"))
    cell = [c.strip() for c in row.strip("|").split("|")][column]
    return [float(x) for x in re.findall(r"\d\.\de-\d+", cell)[:2]]


# --------------------------------------------------------------------------- the PID design search
ROOT = __import__("pathlib").Path(__file__).resolve().parent.parent
CYLINDERS = {p.stem: load_config(p).plant for p in sorted((ROOT / "examples" / "cylinders").glob("*.toml"))}
#: The published cylinders whose linearised loop a PID can hold (hopsan_position_servo has B = Ct = 0).
DAMPED = [name for name, plant in CYLINDERS.items() if plant.B > 0 or plant.Ct > 0]


def _violation(plant, controller) -> float:
    return max(margin_violation(loop_margins(plant, controller, 5e-4, d)) for d in (0, 1))


def test_the_published_set_has_one_undamped_cylinder_and_the_rest_damped():
    assert set(CYLINDERS) - set(DAMPED) == {"hopsan_position_servo"} and len(DAMPED) >= 2


@pytest.mark.parametrize("name", DAMPED)
def test_the_designed_pid_loop_meets_the_margin_rule_on_each_damped_cylinder(name):
    """6 dB / 30°, delay 0 and 1, Ts = 0.5 ms, on the full-resolution margins of the plant's own
    linearisation."""
    plant = CYLINDERS[name]
    d = pid_design.loop_design(plant, hs.PID())
    assert d.meets_margins and not d.reason
    assert _violation(plant, hs.PID.for_plant(plant)) == 0.0


@pytest.mark.parametrize("name", sorted(CYLINDERS))
def test_the_designed_pidff_loop_meets_the_margin_rule_on_every_cylinder(name, recwarn):
    """With the load-pressure feedback of pid_design.pressure_feedback, on the undamped cylinder too,
    and no DesignWarning; without it, PIDFF's own loop shape cannot on Esposito's cylinder."""
    plant = CYLINDERS[name]
    c = hs.PIDFF.for_plant(plant)
    assert not [w for w in recwarn if issubclass(w.category, pid_design.DesignWarning)]
    assert c.kp_L > 0.0 and _violation(plant, c) == 0.0
    if name in ("esposito_ex17_2", "kluever_eha"):  # kp_L = 0 and its kd: ≈ 23° and 16° at best
        assert not pid_design.loop_design(plant, hs.PIDFF(), pi_shape=False).meets_margins


@pytest.mark.parametrize("name", sorted(CYLINDERS))
def test_the_pressure_feedback_lifts_the_damping_to_the_paper_plants(name):
    """kp_L acts on eq. (2) as the extra leakage K_q·kp_L (K_q = kt·√Ps): the plant with that leakage
    has the paper plant's damping ratio; the paper's plant, as damped as itself, gets none."""
    plant = CYLINDERS[name]
    kp_l = pid_design.pressure_feedback(plant)
    zeta = pid_design.damping_ratio(plant.replace(Ct=plant.Ct + plant.kt * math.sqrt(plant.Ps) * kp_l))
    assert zeta == pytest.approx(pid_design.damping_ratio(hs.PlantParams()), rel=1e-6)
    assert pid_design.pressure_feedback(hs.PlantParams()) == 0.0
    assert pid_design.damping_ratio(hs.PlantParams()) == pytest.approx(0.131, abs=5e-4)
    # the same ζ from the closed form of the linearised mode, B and the leakage together
    c = plant.pressure_gain
    p1, p0 = plant.B / plant.m + c * plant.Ct, c * (plant.A ** 2 / plant.m + plant.Ct * plant.B / plant.m)
    lam = np.roots([1.0, p1, p0])  # s² + p1·s + p0 of the (ẏ, P_L) block at rest
    assert pid_design.damping_ratio(plant) == pytest.approx(-lam[0].real / abs(lam[0]), rel=1e-9)


def test_a_user_kp_l_is_designed_with():
    plant = CYLINDERS["hopsan_position_servo"]
    with pytest.warns(pid_design.DesignWarning):  # without pressure feedback no loop holds this one
        c = hs.PIDFF.for_plant(plant, kp_L=0.0)
    assert c.kp_L == 0.0 and c.ka == pytest.approx(hs.controllers.pidff.feedforward_gains(plant)[1])
    plant = CYLINDERS["esposito_ex17_2"]  # PIDFF's PI part holds this one without it
    c = hs.PIDFF.for_plant(plant, kp_L=0.0)
    assert c.kp_L == 0.0 and _violation(plant, c) == 0.0
    with pytest.raises(hs.ParameterError, match="PIDFF.kp_L"):
        hs.PIDFF.for_plant(plant, kp_L=-1.0)


@pytest.mark.parametrize("name", DAMPED)
def test_the_search_takes_the_largest_admissible_loop_gain_at_the_fastest_admissible_frequency(name):
    """g is the largest that meets the rule (g·(1 + 2·rtol) breaks it, unless g = 1) for the shape
    taken, and the other shape (the default's or its PI part) has no larger admissible g at that b;
    b is the first of r_ω·DESIGN_B_STEP^k with an admissible g for either shape (none of the
    scanned g meets it at b/step with either)."""
    plant, base = CYLINDERS[name], hs.PID()
    d = pid_design.loop_design(plant, base)
    shape, other = d.shape(base), (base.replace(kd=0.0) if d.derivative else base)
    r_omega, r_q = interface.plant_time_scales(plant)[0], pid_design.flow_gain_ratio(plant)
    assert d.b <= r_omega and d.g <= 1.0
    assert pid_design.design_violation(plant, shape, d.a, d.b) == 0.0
    if d.g < 1.0:
        g_up = d.g * (1.0 + 2.0 * pid_design.DESIGN_G_RTOL)
        for s in (shape, other):
            assert pid_design.design_violation(plant, s, g_up * d.b / r_q, d.b) > 0.0
    if d.b < r_omega:
        faster = min(d.b / pid_design.DESIGN_B_STEP, r_omega)
        j_max = round(math.log(pid_design.DESIGN_G_MIN) / math.log(pid_design.DESIGN_G_STEP))
        for j in range(j_max + 1):
            g = pid_design.DESIGN_G_STEP ** j
            for s in (shape, other):
                assert pid_design.design_violation(plant, s, g * faster / r_q, faster) > 0.0


def test_an_undamped_cylinder_gets_the_smallest_loop_and_a_warning():
    """No PID with kp, ki, kd ≥ 0 stabilises an undamped resonance (pid_design.undamped)."""
    plant = CYLINDERS["hopsan_position_servo"]
    assert pid_design.undamped(plant) and not any(pid_design.undamped(CYLINDERS[n]) for n in DAMPED)
    assert not pid_design.undamped(hs.PlantParams())
    d = pid_design.loop_design(plant, hs.PID())
    assert (d.g, d.b) == (pid_design.DESIGN_G_MIN, 1.0) and not d.meets_margins and "undamped" in d.reason
    with pytest.warns(hs.DesignWarning, match="undamped"):  # exported: a user can filter it
        c = hs.PID.for_plant(plant)
    assert issubclass(hs.DesignWarning, hs.HydroservoWarning)
    assert c == hs.PID(**pid_design.shape_scaled(hs.PID(), d.a, d.b), u_max=plant.u_max)
    assert loop_margins(plant, c, 5e-4, 0).spectral_radius > 1.0  # measured: and so it is not stable


def test_another_plant_model_is_designed_on_its_paper_model_core():
    sv = registry.as_plant_model(MEDIUM, "servo_valve").replace(tau_v=2e-3)
    assert pid_design.design_plant(sv) == MEDIUM and pid_design.design_plant(MEDIUM) is MEDIUM
    assert hs.PID.for_plant(sv) == hs.PID.for_plant(MEDIUM)
    with pytest.raises(hs.ParameterTypeError, match="plant"):
        loop_margins(sv, hs.PID())  # the margins themselves stay the paper model's only


def test_the_margin_rule_is_judged_at_the_sampling_period_it_is_given():
    """design_violation's dt (pid_limits passes its own): the default PID meets 6 dB / 30° at the
    paper's Ts, its default, and not at 10 times it, where the loop's lag has grown."""
    plant, pid = hs.PlantParams(), hs.PID()
    assert pid_design.design_violation(plant, pid, 1.0, 1.0) == 0.0
    assert pid_design.design_violation(plant, pid, 1.0, 1.0, 5e-4) == 0.0
    slow = pid_design.design_violation(plant, pid, 1.0, 1.0, 5e-3)
    from hydroservo.linear.margins import margin_violation

    assert slow > 0.0 and slow == margin_violation(loop_margins(plant, pid, 5e-3, 1))  # the delayed loop fails


def _cells(text: str) -> list[str]:
    return [c.strip() for c in text.strip().strip("|").split("|")]


def _number(text: str) -> float:
    text = text.replace("−", "-").strip()
    if "/" in text:
        num, den = text.split("/")
        return float(num) / float(den)
    return float(text)


def test_the_pid_design_table_on_the_published_cylinders_is_what_the_evidence_script_measures():
    """docs/interpretation.md, "The PID design on the published cylinders": every row's gains, (b, g),
    margins (delay 0 / 1) and sized errors are those ``scripts/for_plant_evidence.py`` computes today
    (to the digits the table gives)."""
    import sys

    sys.path.insert(0, str(ROOT / "scripts"))
    import for_plant_evidence as fpe

    rows = {(r["cylinder"], r["controller"], r["when"]): r for r in fpe.design_rows()}
    text = (ROOT / "docs" / "interpretation.md").read_text(encoding="utf-8")
    table = text.split("**The PID design on the published cylinders**", 1)[1].split("\n\n", 2)[1]
    lines = [line for line in table.splitlines() if line.startswith("|")][2:]
    assert len(lines) == 22
    cylinder, checked = None, set()
    for line in lines:
        cyl, ctrl, gains, bg, margins, errors = _cells(line)
        if cyl:
            cylinder = "paper" if cyl == "paper's" else cyl.split(" (")[0]
        name, _, rest = ctrl.partition(" ") if "," not in ctrl.split(" ")[0] else ctrl.partition(", ")
        rest = rest.split(" (")[0]
        whens = ["before", "after"] if rest == "before = after" else [rest]
        for when in whens:
            r = rows[(cylinder, name.rstrip(","), when)]
            c, label = r["c"], f"{cylinder} {name} {when}"
            for got, want, rel in zip((c.kp, c.ki, c.kd, c.tau_d), gains.split(", "), (6e-3, 6e-3, 6e-3, 0.06)):
                assert got == pytest.approx(_number(want), rel=rel), (label, "gains", got, want)
            if bg != "—" and r["design"] is not None:  # "before" is the previous rule: no (b, g)
                b, g = (_number(x) for x in bg.split(", "))
                assert (r["design"].b, r["design"].g) == (pytest.approx(b, rel=6e-3), pytest.approx(g, rel=6e-3)), label
            for m, part in zip(r["margins"], margins.replace(", unstable", "").split(" / ")):
                fields = [f.strip() for f in part.split(",")]
                assert m.stable == ("unstable" not in margins), label
                if len(fields) == 3:
                    assert m.upper_gain_margin_db == pytest.approx(_number(fields[0]), abs=0.051), (label, m)
                    assert m.sensitivity_peak == pytest.approx(_number(fields[2]), abs=0.0051), (label, m)
                assert m.worst_phase_margin == pytest.approx(_number(fields[-2 if len(fields) == 3 else 0].rstrip("°")),
                                                             abs=0.51), (label, m)
            for run, part in zip(r["sized"], errors.replace("lost tracking at ", "").split(" / ")):
                if part.endswith("%"):
                    assert run["status"] == "ok" and 100 * run["share"] == pytest.approx(_number(part[:-1]), rel=0.06), \
                        (label, run, part)
                else:
                    assert run["status"] == "lost_tracking" and run["t_stop"] == pytest.approx(_number(part[:-2]),
                                                                                               abs=0.006), (label, run)
            checked.add((cylinder, name.rstrip(","), when))
    assert set(rows) - checked == {("paper", "PIDFF", "kp_L = 0")}  # kp_L is 0 there: the same loop as after


def _pid_without_the_pi_shape(plant) -> hs.PID:
    """PID.for_plant by the rule before the PI shape (pid_design.feedback_design(..., pi_shape=False))."""
    return hs.PID().replace(**pid_design.feedback_design(hs.PID(), plant, pi_shape=False))


def test_the_pi_shape_was_judged_on_the_generated_cylinders_and_the_docs_quote_it():
    """docs/interpretation.md, "The PID design on the published cylinders": with the PI part in its
    family, PID.for_plant completes more of the generated cylinders' nominal runs, and more within
    5 % of the reference's peak, on the design set (seed 1) and held out (seed 2); the sentence gives
    the counts."""
    import warnings

    from hydroservo.experiments.studies import generated_set as gs

    counts = {}
    for seed in (gs.DESIGN_SEED, gs.HELD_OUT_SEED):
        cases = [c for c in gs.study_cases(seed) if c.kind == "nominal"]
        for label, make in (("without", _pid_without_the_pi_shape), ("with", hs.PID.for_plant)):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", hs.DesignWarning)
                runs = gs.run_cases(cases, make)
            done = [(c, r) for c, r in zip(cases, runs) if r["status"] == "ok"]
            counts[seed, label] = (len(done), sum(r["error"] <= 0.05 * gs.peak(c.reference) for c, r in done),
                                   len(cases))
    for seed in (gs.DESIGN_SEED, gs.HELD_OUT_SEED):
        (done0, few0, _), (done1, few1, _) = counts[seed, "without"], counts[seed, "with"]
        assert done1 > done0 and few1 > few0
    d0, d1 = counts[gs.DESIGN_SEED, "without"], counts[gs.DESIGN_SEED, "with"]
    h0, h1 = counts[gs.HELD_OUT_SEED, "without"], counts[gs.HELD_OUT_SEED, "with"]
    sentence = (f"on the design set (seed {gs.DESIGN_SEED}) it completes {d1[0]} of {d1[2]} runs against "
                f"{d0[0]} without it, {d1[1]} against {d0[1]} within 5 % of the reference's peak; held out "
                f"(seed {gs.HELD_OUT_SEED}), {h1[0]} of {h1[2]} against {h0[0]}, and {h1[1]} against {h0[1]}")
    text = " ".join((ROOT / "docs" / "interpretation.md").read_text(encoding="utf-8").split())
    assert sentence in text, sentence
    from hydroservo.experiments.studies.on_generated import load_study  # the report's held-out study

    stored = {k: v["summary"]["nominal"] for k, v in load_study()["controllers"].items()}
    assert stored["pid"]["completed"] == h1[0] and stored["pid"]["runs"] == h1[2]
    assert (f"Held out, the PID still loses {h1[2] - h1[0]} of the {h1[2]} and PIDFF "
            f"{stored['pidff']['runs'] - stored['pidff']['completed']}") in text


def test_on_kluevers_cylinder_the_default_shape_alone_lost_what_an_admissible_pi_tracks():
    """The paragraph under the PID design table: without the PI shape the design is b = 1.13 and
    loses tracking on both sized references (9.64 s, 1.95 s); the grid's best admissible PID at sine2's
    frequency has kd = 0 and |S(j·π/2)| = 0.0073; with the PI shape the design meets the rule at
    b = r_ω/2 = 9.0."""
    from hydroservo.analysis.pid_limits import pid_tracking_limits

    plant = CYLINDERS["kluever_eha"]
    old = pid_design.loop_design(plant, hs.PID(), pi_shape=False)
    assert old.meets_margins and old.b == pytest.approx(1.13, abs=0.005)
    stops = [hs.simulate(plant, _pid_without_the_pi_shape(plant), hs.reference(case, plant=plant))
             for case in ("sine2", "p2p")]
    assert [str(r.status) for r in stops] == ["lost_tracking"] * 2
    assert [f"{r.t_stop:.2f}" for r in stops] == ["9.64", "1.95"]
    (lim,) = pid_tracking_limits(plant, omegas=(0.5 * math.pi,))
    assert lim.pid.kd == 0.0 and f"{lim.sensitivity:.2g}" == "0.0073"
    new = pid_design.loop_design(plant, hs.PID())
    r_omega = interface.plant_time_scales(plant)[0]
    assert not new.derivative and new.b == pytest.approx(r_omega / 2) and f"{new.b:.2g}" == "9"
    text = " ".join((ROOT / "docs" / "interpretation.md").read_text(encoding="utf-8").split())
    assert ("met the rule only at b = 1.13, a loop crossing over at about 1 rad/s, and lost tracking on both sized "
            "references (at 9.64 s and 1.95 s), while `hs.pid_tracking_limits` found an admissible PID with kd = 0 at "
            "|S(j·π/2)| = 0.0073. Without kd the family meets the rule at b = r_ω/2 = 9.0") in text
    m = loop_margins(plant, _pid_without_the_pi_shape(plant), 5e-4, 0)
    assert 0.5 < min(m.gain_crossovers) < 2.0  # "about 1 rad/s"
    # the other two damped cylinders: the PI shape at b = r_ω; Esposito's before it at r_ω/2, g = 0.32
    for name in ("esposito_ex17_2", "hopsan_pressure_feedback"):
        d, r_w = pid_design.loop_design(CYLINDERS[name], hs.PID()), interface.plant_time_scales(CYLINDERS[name])[0]
        assert not d.derivative and d.b == r_w
    esposito = CYLINDERS["esposito_ex17_2"]
    old = pid_design.loop_design(esposito, hs.PID(), pi_shape=False)
    assert old.b == pytest.approx(interface.plant_time_scales(esposito)[0] / 2) and f"{old.g:.2f}" == "0.32"
    from hydroservo.experiments.studies.cylinders import amplitude as cyl_amplitude

    shares = []
    for case in ("sine2", "p2p"):
        ref = hs.reference(case, plant=esposito)
        e = hs.metrics(hs.simulate(esposito, _pid_without_the_pi_shape(esposito), ref))["steady_max_abs_error"]
        shares.append(100 * e / cyl_amplitude(ref))
    assert ("at b = r_ω on Esposito's (where the default's shape needed b = r_ω/2 at g = 0.32 and ended at "
            f"{shares[0]:.2g} % / {shares[1]:.2g} %), and at b = r_ω on the 50 kg one") in text


def test_the_pidff_paragraph_quotes_the_damping_the_phase_margins_and_the_crossovers():
    """docs/interpretation.md, "PIDFF's load-pressure feedback": each published cylinder's ζ, the best
    worst-case PM PIDFF's own shape (with kd, kp_L = 0) reaches over the design's (b, g) grid on the
    two where the sentence gives it, and the previous PID rule's crossovers and phase margins."""
    import sys

    sys.path.insert(0, str(ROOT / "scripts"))
    import for_plant_evidence as fpe

    text = " ".join((ROOT / "docs" / "interpretation.md").read_text(encoding="utf-8").split())
    part = text[text.index("**PIDFF's load-pressure feedback.**"):text.index("What the scaling buys")]
    zetas = ", ".join(f"{pid_design.damping_ratio(p):.3g}" for p in CYLINDERS.values())
    assert f"less damped (ζ = {zetas})" in part
    pm = {n: fpe.best_phase_margin_without_kp_l(CYLINDERS[n]) for n in ("esposito_ex17_2", "kluever_eha")}
    assert (f"reaches at most {pm['esposito_ex17_2']:.0f}° of phase margin on Esposito's cylinder and "
            f"{pm['kluever_eha']:.0f}° on Kluever's") in part
    margins = [loop_margins(CYLINDERS[n], fpe.previous_rule(hs.PID(), CYLINDERS[n]), 5e-4, 0) for n in DAMPED]
    crossings = ", ".join(f"{m.gain_crossovers[0]:.2g}" for m in margins).rsplit(", ", 1)
    assert f"cross over at {' and '.join(crossings)} rad/s" in part
    pms = ", ".join(f"{m.worst_phase_margin:.0f}°" for m in margins).rsplit(", ", 1)
    assert f"finds {' and '.join(pms)} there" in part
