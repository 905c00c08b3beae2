"""The tuner (hs.tune / hydroservo tune) and the python-control loop analysis."""

from __future__ import annotations

import math

import numpy as np
import pytest

import hydroservo as hs
from hydroservo.linear import loop as analysis
from hydroservo.cli import main
from hydroservo.config import load_config
from hydroservo.controllers import FOFA, PID
from hydroservo.errors import ParameterError, ParameterTypeError
from hydroservo.fields import field_specs
from hydroservo.plants.cylinder import PlantParams
from hydroservo.experiments.tuning import (Dimension, Objective, SearchSpace, constraint_report,
                             evaluate_candidates, search_space, tune)

# Short runs: 1.5 s with a 0.5 s steady window keep every tuning test to a second or two.
FAST = dict(duration=1.5, steady_window=0.5)


def _fast_objective(**kw):
    return Objective.build(cases=("sine2",), **FAST, **kw)


# --------------------------------------------------------------------------- python-control vs own
@pytest.mark.parametrize("pid, dt", [
    (PID(kp=10, ki=50, kd=4), 5e-4),
    (PID(kp=10, ki=10000, kd=20), 5e-4),
    (PID(kp=12, ki=6000, kd=9, tau_d=2e-4), 1e-4),
    (PID.paper_literal(), 5e-4),  # unstable
    (PID(kp=30, ki=3000, kd=5, tau_d=1e-3), 1e-3),
])
def test_pid_loop_matrix_agrees_with_python_control(pid, dt):
    import control

    own = np.linalg.eigvals(analysis.pid_loop_matrix(PlantParams(), pid, dt))
    _, closed = analysis.pid_loop(PlantParams(), pid, dt)
    pc = np.asarray(control.poles(closed))
    # the own matrix carries one extra pole at 0 (the stored e_prev of an unfiltered derivative
    # or the filter state); compare the spectral radius and the non-zero poles
    assert analysis.pid_spectral_radius(PlantParams(), pid, dt) == pytest.approx(np.max(np.abs(pc)), rel=1e-9)
    nz_own = np.sort_complex(own[np.abs(own) > 1e-9])
    nz_pc = np.sort_complex(pc[np.abs(pc) > 1e-9])
    assert nz_own.size == nz_pc.size
    np.testing.assert_allclose(nz_own, nz_pc, rtol=1e-6, atol=1e-9)


def test_delay_destabilises_the_hand_found_pid():
    """(10, 10000, 20) is stable at 0.5 ms with almost no margin: one sample of delay breaks it."""
    pid = PID(kp=10, ki=10000, kd=20, tau_d=8.454769832456956e-06)  # the τ_d of the previous default
    a0 = analysis.analyze_pid_loop(PlantParams(), pid, 5e-4)
    a1 = analysis.analyze_pid_loop(PlantParams(), pid, 5e-4, delay_samples=1)
    assert a0.stable and a0.phase_margin < 1.0
    assert not a1.stable and a1.spectral_radius > 1.0


def test_printed_pid_is_stable_in_continuous_time_only_below_2us():
    pid = PID.paper_literal()
    cont = analysis.analyze_pid_continuous(PlantParams(), pid)
    assert cont.stable
    ts = analysis.max_stable_dt(PlantParams(), pid, 1e-7, 5e-4)
    assert 1e-6 < ts < 5e-6
    assert analysis.analyze_pid_loop(PlantParams(), pid, ts * 0.9).stable
    assert not analysis.analyze_pid_loop(PlantParams(), pid, ts * 1.1).stable


# --------------------------------------------------------------------------- the tuner
def test_same_seed_same_gains_other_seed_other_gains():
    """The search is a function of its seed (the margin constraints, tested below, are off here:
    they cost half a second a candidate and are not what this checks)."""
    obj = _fast_objective()
    a = tune("pid", obj, budget=16, seed=3, popsize=8, margins=False)
    b = tune("pid", obj, budget=16, seed=3, popsize=8, margins=False)
    c = tune("pid", obj, budget=16, seed=4, popsize=8, margins=False)
    assert a.best_params == b.best_params and a.best_value == b.best_value
    assert a.history == b.history
    assert c.history != a.history
    assert a.evaluations == 16 and len(a.history) == 2
    assert a.best_value <= a.start_value  # never worse than the starting (default) controller


def test_tuned_pid_respects_the_stability_constraint():
    obj = _fast_objective()
    margin = 1e-4
    res = tune("pid", obj, budget=24, seed=0, popsize=8, stability_margin=margin, margins=False)
    assert res.constraints["ok"]
    for delay in (0, 1):
        rho = analysis.analyze_pid_loop(PlantParams(), res.best, 5e-4, delay).spectral_radius
        assert rho <= 1 - margin


def test_infeasible_candidates_are_penalised_not_simulated():
    """A space of only unstable PIDs (the printed gains' neighbourhood): every candidate breaks
    the constraint and scores above 10 × penalty."""
    space = SearchSpace("pid", (Dimension("kp", 3000.0, 5000.0), Dimension("kd", 3000.0, 6000.0)),
                        {"ki": 2000.0})
    res = tune("pid", _fast_objective(), budget=8, seed=0, popsize=4, space=space)
    assert all(row[4] == 4 for row in res.history)
    assert all(row[2] >= 10.0 for row in res.history)
    assert not res.constraints["ok"]


def test_stopped_runs_score_the_penalty():
    """The printed LOFC stops (θ̂1 → 0) within 0.1 s on sine2: penalty × (2 − t_stop/T) ∈ (1, 2)."""
    obj = _fast_objective()
    scores, values = evaluate_candidates([hs.LOFC.paper_literal(), hs.LOFC()], obj)
    assert obj.penalty < scores[0] < 2 * obj.penalty
    assert scores[1] < 1e-2
    assert values.shape == (2, 1)


def test_the_objective_skips_an_infeasible_point_and_charges_no_candidate_for_it():
    """A point whose valve is 10⁴× too small for sine2 (hs.feasibility: velocity) is moved to
    ``skipped``: the candidates' scores are those of the objective without it, although run on
    it they would have scored far worse; the point is named in the objective's text and record."""
    from hydroservo.experiments import envelope as env

    bad = env.nominal_point("sine2", **{"plant.kt": 1e-4})
    obj, plain = _fast_objective(points=[bad]), _fast_objective()
    assert len(obj.points) == len(plain.points) == 1 and len(obj.skipped) == 1
    sp = obj.skipped[0]
    assert sp.point is bad and sp.limits == ("velocity",) and sp.message.startswith("not feasible: velocity")
    assert "1 infeasible point skipped, not charged: sine2: kt=0.0001× (velocity)" in obj.text()
    assert obj.to_dict()["skipped"] == [{"label": "sine2: kt=0.0001×", "limits": ["velocity"], "message": sp.message}]
    assert "skipped" not in plain.to_dict() and "infeasible" not in plain.text()  # a feasible objective: as before
    cands = [hs.LOFC(), PID()]
    scores, values = evaluate_candidates(cands, obj)
    np.testing.assert_array_equal(scores, evaluate_candidates(cands, plain)[0])
    assert values.shape == (2, 1)
    # charged, the point would have changed the worst-case score: the cylinder cannot follow
    charged = env.evaluate(cands[0], [bad], duration=FAST["duration"], steady_window=FAST["steady_window"])
    err = charged.metrics["steady_max_abs_error"][0] if charged.ok[0] else obj.penalty
    assert err > 10 * scores[0]
    # the skipped point's plant is still a loop the constraints check (stability needs no reference)
    from hydroservo.experiments.tuning.constraints import _loops

    assert any(pl == bad.plant() for pl, _, _ in _loops(obj))


def test_an_objective_with_no_feasible_point_is_refused_naming_each_case():
    tiny = PlantParams(kt=1e-11)
    with pytest.raises(ParameterError, match="objective.points") as info:
        Objective.build(cases=("sine2", "p2p"), **FAST, plant=tiny)
    assert "sine2: nominal: not feasible: velocity" in str(info.value) and "p2p: nominal" in str(info.value)


def test_cli_tune_refuses_an_objective_its_plant_cannot_follow(tmp_path, capsys):
    cfg = tmp_path / "tiny.toml"
    cfg.write_text("[plant]\nkt = 1e-11\n", encoding="utf-8")
    code = main(["tune", "--controller", "pid", "--config", str(cfg), "--budget", "8", "--duration", "1.5",
                 "--steady-window", "0.5", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and "--case" in err and "sine2: nominal: not feasible: velocity" in err
    assert not (tmp_path / "out").exists()


def test_size_to_plant_makes_the_papers_cases_feasible_on_a_short_stroke():
    """On the README's cylinder (examples/cylinders/esposito_ex17_2.toml, a 0.25 m stroke) sine2's
    0.5 m is infeasible and the objective is refused; sized to the plant (as hydroservo run
    --size-to-plant sizes it) every point, envelope samples included, is feasible."""
    from pathlib import Path

    plant = load_config(Path(__file__).resolve().parents[1] / "examples" / "cylinders" / "esposito_ex17_2.toml").plant
    with pytest.raises(ParameterError, match="travel"):
        Objective.build(cases=("sine2",), plant=plant)
    obj = Objective.build(cases=("sine2", "p2p"), plant=plant, envelope_samples=4, size_to_plant=True)
    assert len(obj.points) == 10 and not obj.skipped and "cases sine2, p2p sized to the plant" in obj.text()
    assert obj.points[0].reference().amplitude == hs.reference("sine2", plant=plant).amplitude < 0.5
    with pytest.raises(ParameterTypeError, match="size_to_plant"):
        Objective.build(size_to_plant="yes")


def test_fofa_reports_theorem1():
    rep = constraint_report(FOFA.scaled_paper_law())  # law (A14), which Theorem 1 is about
    assert rep["kind"] == "Theorem 1" and rep["ok"]
    # the default's composite law is outside the theorem: reported, not hidden
    default = constraint_report(FOFA())
    assert default["kind"] == "Theorem 1" and not default["ok"] and "Γ > 0" in default["failed"]
    bad = constraint_report(FOFA.scaled_paper_law(beta1=1e-3))
    assert not bad["ok"] and "(1) β1 bound" in bad["failed"] and "fail" in bad["text"]


@pytest.mark.parametrize("kwargs, match", [
    (dict(objective="max:no_such_metric"), "METRIC one of"),
    (dict(objective="median:steady_max_abs_error"), "AGGREGATE one of"),
    (dict(objective=""), "AGGREGATE:METRIC"),
    (dict(cases=("sine3",)), "one of sine1, sine2, p2p"),
    (dict(cases=()), "at least one"),
    (dict(noise_std=(-1.0,)), "noise_std"),
    (dict(duration=0.4), "longer than the steady window"),
])
def test_bad_objective_is_refused(kwargs, match):
    base = dict(cases=("sine2",), **FAST)
    base.update(kwargs)
    with pytest.raises(ParameterError, match=match):
        Objective.build(**base)


@pytest.mark.parametrize("budget, err, match", [
    (3, ParameterError, "≥ 2 × popsize"),
    (0, ParameterError, "≥ 2 × popsize"),
    (-5, ParameterError, "≥ 2 × popsize"),
    ("100", ParameterTypeError, "integer number of evaluations"),
    (12.5, ParameterTypeError, "integer number of evaluations"),
    (True, ParameterTypeError, "integer number of evaluations"),
])
def test_bad_budget_is_refused(budget, err, match):
    with pytest.raises(err, match=match):
        tune("pid", _fast_objective(), budget=budget, popsize=4)


def test_bad_controller_and_space_are_refused():
    with pytest.raises(ParameterError, match="one of fofa, lofc, pid"):
        tune("mpc", _fast_objective(), budget=8)
    with pytest.raises(ParameterError, match="a field of PID"):
        SearchSpace("pid", (Dimension("kq", 1.0, 2.0),))
    with pytest.raises(ParameterError, match="low > 0"):
        Dimension("kp", 0.0, 1.0)
    with pytest.raises(ParameterError, match="a dimension of the pid space"):
        search_space("pid", bounds={"k1": (1, 2)})
    with pytest.raises(TypeError):
        tune("pid", "max:steady_max_abs_error", budget=8)


def _unit_to_value(low, high, log, u):
    """The value at unit coordinate u, written here: log-uniform or uniform between the bounds."""
    return low * (high / low) ** u if log else low + (high - low) * u


@pytest.mark.parametrize("name", ["fofa", "lofc", "pid"])
def test_a_search_space_maps_unit_coordinates_to_the_fields_it_names(name):
    """Every built-in controller has a search space over fields of its class; a point of the unit
    cube builds the base controller with exactly the named fields set to the values of their
    (log-)uniform scales (a scaled vector field to the factor × its scale); ``start()`` is the
    base controller's own values on those scales, clipped to [0.02, 0.98]."""
    assert name in hs.registry.controllers()
    space = search_space(name)
    base = space.base()
    cls = type(base)
    assert cls is type(hs.registry.controller_entry(name).make("default"))
    specs = field_specs(cls)
    assert space.names and set(space.names) <= set(specs) and len(set(space.names)) == len(space.names)
    rng = np.random.default_rng(1)
    for u in [np.zeros(len(space.names)), np.ones(len(space.names)), *rng.uniform(size=(5, len(space.names)))]:
        ctrl = space.build(u)
        assert type(ctrl) is cls
        for d, ui in zip(space.dimensions, u):
            want = _unit_to_value(d.low, d.high, d.log, ui)
            got = getattr(ctrl, d.field)
            if d.scale is None:
                assert got == pytest.approx(want, rel=1e-12), d.field
            else:
                np.testing.assert_allclose(got, np.asarray(d.scale) * want, rtol=1e-12, err_msg=d.field)
        for f in set(specs) - set(space.names):
            assert getattr(ctrl, f) == getattr(base, f), f
    for d, ui in zip(space.dimensions, space.start()):
        if d.scale is None:
            value = float(getattr(base, d.field))
        else:  # a vector: the geometric mean of its ratios to the scale
            cur, s = np.asarray(getattr(base, d.field), dtype=float), np.asarray(d.scale)
            value = float(np.exp(np.mean(np.log(np.maximum(cur[s != 0] / s[s != 0], 1e-300)))))
        expected = (math.log(value / d.low) / math.log(d.high / d.low) if d.log
                    else (value - d.low) / (d.high - d.low))
        assert ui == pytest.approx(min(max(expected, 0.02), 0.98), abs=1e-12), d.field


def test_model_based_spaces_start_from_nominal_theta():
    for name in ("lofc", "fofa"):
        assert search_space(name).base().theta0 == PlantParams().theta


# --------------------------------------------------------------------------- CLI
def test_cli_tune_writes_a_loadable_config(tmp_path, capsys):
    out = tmp_path / "t"
    code = main(["tune", "--controller", "pid", "--case", "sine2", "--budget", "16", "--popsize", "8", "--seed", "0",
                 "--duration", "1.5", "--steady-window", "0.5", "--out", str(out), "--quiet", "--no-margins"])
    assert code == 0
    for name in ("tuned.toml", "TUNING.md", "tuning.json", "convergence.png"):
        assert (out / name).is_file()
    cfg = load_config(out / "tuned.toml")
    again = tune("pid", _fast_objective(), budget=16, seed=0, popsize=8, margins=False)
    assert cfg.pid == again.best
    md = (out / "TUNING.md").read_text()
    assert "budget 16" in md and "spectral radius" in md and "kp" in md
    run = main(["run", "--config", str(out / "tuned.toml"), "--controller", "pid", "--case", "sine2",
                "--duration", "1", "--no-figures", "--out", str(tmp_path / "run")])
    assert run == 0


@pytest.mark.parametrize("argv, match", [
    (["--budget", "3"], "--budget 3 is not allowed"),
    (["--budget", "0"], "--budget 0 is not allowed"),
    (["--objective", "max:foo"], "--objective 'max:foo' is not allowed"),
    (["--noise", "a,b"], "--noise 'a,b' is not allowed"),
])
def test_cli_tune_refuses_bad_input(tmp_path, capsys, argv, match):
    code = main(["tune", "--controller", "pid", "--out", str(tmp_path / "x"), "--quiet", *argv])
    assert code == 2
    assert match in capsys.readouterr().err


# --------------------------------------------------------------------------- margins as constraints
def _independent_margins(pid, delay):
    """GM (every −180° crossing) and PM of the sampled loop built here from the linearised plant
    (ZOH by the matrix exponential, the PID as its kernel computes it), by control.margin."""
    import warnings

    import control
    from scipy.linalg import expm

    from test_pidff import linear_plant

    dt = 5e-4
    a, b = linear_plant(PlantParams())
    mat = np.zeros((4, 4))
    mat[:3, :3], mat[:3, 3:] = a * dt, b * dt
    e = expm(mat)
    plant = control.ss(e[:3, :3], e[:3, 3:], [[1.0, 0.0, 0.0]], [[0.0]], dt)
    z = control.tf([1.0, 0.0], [1.0], dt)
    kp, ki, kd, tau = (float(x) for x in (pid.kp, pid.ki, pid.kd, pid.tau_d))
    g = 1.0 / (tau + dt)
    ctrl = kp + ki * dt / (z - 1) + kd * g * (z - 1) / (z - tau * g)
    loop = control.tf(plant) * ctrl * (1 / z if delay else 1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gms, pms, _sm, wpc, _wgc, _wms = control.stability_margins(loop, returnall=True)
    closed = np.max(np.abs(control.poles(control.feedback(loop, 1))))
    return np.atleast_1d(gms), np.atleast_1d(pms), closed


def test_a_tiny_pid_tune_meets_the_margins_and_the_previous_default_does_not():
    from hydroservo.experiments.tuning import MIN_GAIN_MARGIN_DB, MIN_PHASE_MARGIN_DEG

    space = search_space("pid", {"kp": (0.3, 30.0), "ki": (0.3, 300.0), "kd": (1e-3, 3.0), "tau_d": (1e-5, 1e-3)},
                         base_overrides={"kp": 1.0, "ki": 1.0, "kd": 0.01, "tau_d": 1e-3})
    res = tune("pid", _fast_objective(), budget=16, seed=1, popsize=8, space=space)
    assert res.constraints["ok"] and res.constraints["margins_required"]
    assert sum(h[4] for h in res.history) > 0  # some candidates were refused, not simulated
    gm_min = 10 ** (MIN_GAIN_MARGIN_DB / 20)
    for d in (0, 1):
        m = hs.loop_margins(PlantParams(), res.best, delay_samples=d)
        assert m.stable and not m.lower_gain_margin > 1 / gm_min
        assert m.upper_gain_margin >= gm_min and m.worst_phase_margin >= MIN_PHASE_MARGIN_DEG
        assert res.constraints["margins"][f"delay{d}"]["upper_gain_margin"] == pytest.approx(m.upper_gain_margin)
        gms, pms, rho = _independent_margins(res.best, d)  # python-control on a loop built here
        assert rho < 1 and np.all((gms >= gm_min * (1 - 1e-3)) | (gms <= (1 + 1e-3) / gm_min))
        assert np.all(pms >= MIN_PHASE_MARGIN_DEG * (1 - 1e-3))
    from hydroservo.experiments.studies.fairness import tuned_controllers

    previous = tuned_controllers()["pid"]  # the previous default, tuned on the nominal plant alone
    old = constraint_report(previous)
    assert not old["ok"] and old["margins"]["delay0"]["conditionally_stable"]
    assert old["margins"]["delay0"]["gain_margin"] < 1 and old["margins"]["delay1"]["phase_margin_deg"] < 1
    assert constraint_report(previous, margins=False)["ok"]  # stable: only the margins fail
    assert constraint_report(PID())["ok"] and constraint_report(hs.PIDFF())["ok"]  # today's defaults meet them
    text = constraint_report(PID())["text"]  # the nominal loop's margins once, loop_margins' (not python-control's too)
    assert text.count("GM 2.25") == 1 and "gain margin" not in text and "delay 1: GM 2.17" in text
    gms, pms, _ = _independent_margins(previous, 0)  # and the independent check agrees on the previous one
    assert np.min(gms) < 1 and np.min(pms) < MIN_PHASE_MARGIN_DEG


def test_the_margin_penalty_grows_with_the_shortfall():
    from hydroservo.linear.margins import LoopMargins
    from hydroservo.experiments.tuning.constraints import margin_violation

    def lm(up=4.0, low=0.0, pm=60.0, rho=0.99):
        return LoopMargins(5e-4, 0, up, pm, 1.5, 10.0, rho, low, up, pm)

    assert margin_violation(lm()) == 0
    assert 0 < margin_violation(lm(up=1.8)) < margin_violation(lm(up=1.2))
    assert 0 < margin_violation(lm(pm=25)) < margin_violation(lm(pm=5))
    assert margin_violation(lm(low=0.9)) > margin_violation(lm(low=0.6)) > 0 == margin_violation(lm(low=0.4))
    assert margin_violation(lm(rho=1.01)) > 3 > margin_violation(lm(up=1.01, low=0.99, pm=0.1))
    assert margin_violation(lm(pm=20), min_pm_deg=10) == 0


def test_pidff_has_a_search_space_like_pids():
    assert search_space("pidff").names == search_space("pid").names
