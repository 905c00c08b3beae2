"""The constraints of a tuning problem: a PID's (PIDFF's) linearised sampled loop stable with a
margin and, by default, meeting the margin rule of
:func:`hydroservo.linear.margins.margin_violation` (a gain margin ≥ 6 dB up and down and a
phase margin ≥ 30° at every crossover) without and with one sample of delay; Theorem 1's
conditions for FOFA (:func:`constraint_report`).

The rule is checked on every loop (each distinct plant and Ts of :func:`_loops`, delay 0 and 1)
through :func:`hydroservo.loop_margins`. A candidate breaking it is not simulated: its violation
(:func:`_violation`) is the largest over the loops, so the penalty grows with the shortfall.
"""

from __future__ import annotations

from ...linear.loop import feedback_of
from ...linear.margins import MIN_GAIN_MARGIN_DB, MIN_PHASE_MARGIN_DEG, margin_violation
from ...plants.cylinder import PlantParams
from ...simulation.settings import PAPER_DT
from .objective import Objective

#: Loops a PID must be stable on besides the objective's own: the nominal plant at Ts = 0.5 ms,
#: without and with the envelope's one-sample computation delay.
DEFAULT_STABILITY_LOOPS = ((None, PAPER_DT, 0), (None, PAPER_DT, 1))


def _loops(objective: Objective | None, extra=DEFAULT_STABILITY_LOOPS) -> list[tuple]:
    """Distinct (plant, dt, delay): ``extra`` (plant None = nominal), then the objective's,
    the points it skips as infeasible included (a loop's stability does not depend on the
    reference: their plants are still plants the controller must hold)."""
    seen, out = set(), []
    base = getattr(objective, "plant", None) or PlantParams()  # the objective's base plant
    items = [(base if pl is None else pl, dt, d) for pl, dt, d in extra]
    if objective is not None:
        points = tuple(objective.points) + tuple(sp.point for sp in getattr(objective, "skipped", ()))
        items += [(p.plant(base), p.dt, p.delay_samples) for p in points]
    for plant, dt, delay in items:
        key = (plant.to_array().tobytes() if hasattr(plant, "to_array") else repr(plant), dt, delay)
        if key not in seen:
            seen.add(key)
            out.append((plant, dt, delay))
    return out


def _is_loop_controller(ctrl) -> bool:
    """Whether ``ctrl``'s feedback is a sampled PID loop the linear analysis reads (PID, PIDFF, or
    any controller with a ``linear_feedback()`` method)."""
    return callable(getattr(ctrl, "linear_feedback", None))


def _pid_radius(plant, pid, dt, delay) -> float:
    from ...linear.loop import sampled_spectral_radius

    if feedback_of(pid).kp_L != 0.0:
        return _margins_of(plant, pid, dt, delay).spectral_radius
    return sampled_spectral_radius(plant, pid, dt, delay)


def _has_margins(plant) -> bool:
    """Whether :func:`hydroservo.loop_margins` applies (the paper's model, which it linearises)."""
    from ...registry import PAPER_PLANT, entry_for_plant

    try:
        return isinstance(plant, PlantParams) and entry_for_plant(plant).name == PAPER_PLANT
    except Exception:  # an unregistered plant class
        return False


def _margins_of(plant, ctrl, dt, delay):
    from ...linear.margins import loop_margins

    return loop_margins(plant, ctrl, dt, delay)  # the full grid: it also finds the crossings python-control misses


def _margin_loops(objective, stability_loops) -> list[tuple]:
    """Each distinct (plant, Ts) of :func:`_loops` with delay 0 and 1."""
    out, seen = [], set()
    for pl, dt, _d in _loops(objective, stability_loops):
        for d in (0, 1):
            key = (pl.to_array().tobytes() if hasattr(pl, "to_array") else repr(pl), dt, d)
            if key not in seen:
                seen.add(key)
                out.append((pl, dt, d))
    return out


def _margin_entry(m, min_gm_db, min_pm_deg, stability_margin) -> dict:
    return {"gain_margin": m.gain_margin, "lower_gain_margin": m.lower_gain_margin,
            "upper_gain_margin": m.upper_gain_margin, "upper_gain_margin_db": m.upper_gain_margin_db,
            "conditionally_stable": m.conditionally_stable, "phase_margin_deg": m.phase_margin,
            "worst_phase_margin_deg": m.worst_phase_margin, "sensitivity_peak": m.sensitivity_peak,
            "spectral_radius": m.spectral_radius, "stable": m.stable,
            "violation": margin_violation(m, min_gm_db, min_pm_deg, stability_margin)}


def constraint_report(ctrl, objective: Objective | None = None, stability_margin: float = 1e-5,
                      stability_loops=DEFAULT_STABILITY_LOOPS, *, margins: bool = True,
                      min_gain_margin_db: float = MIN_GAIN_MARGIN_DB,
                      min_phase_margin_deg: float = MIN_PHASE_MARGIN_DEG) -> dict:
    """The constraints of a controller and their margins.

    PID: the worst spectral radius of the linearised sampled loop over ``stability_loops``
    ((plant or None for nominal, Ts, delay); default: nominal plant, 0.5 ms, delay 0 and 1) and
    the objective's distinct (plant, Ts, delay); ``ok`` if ≤ 1 − ``stability_margin``; with the
    python-control gain and phase margins of the nominal loop of its PID part (``text`` gives them
    only where :func:`hydroservo.loop_margins` does not apply). PID and PIDFF with ``margins``
    (default): also the margin rule of this module on every (plant, Ts) with delay 0 and 1
    (``ok`` needs it), and ``"margins"``: each margin of the nominal loop, ``"delay0"`` and
    ``"delay1"``. FOFA: Theorem 1 (:func:`hydroservo.analysis.theorem1.check_gains`, ρ = 0).
    Others: no constraint.
    """
    from ...controllers import FOFA

    if _is_loop_controller(ctrl):
        from ...linear.loop import analyze_pid_loop

        radii = [(_pid_radius(pl, ctrl, dt, d), dt, d) for pl, dt, d in _loops(objective, stability_loops)]
        worst = max(radii)
        base = getattr(objective, "plant", None) or PlantParams()
        pid = feedback_of(ctrl).pid_part()  # python-control's own margins of its PID part
        nominal = analyze_pid_loop(base, pid, PAPER_DT)
        nominal_delay = analyze_pid_loop(base, pid, PAPER_DT, 1)
        rep = {"kind": "sampled-loop stability", "ok": worst[0] <= 1.0 - stability_margin,
                "stability_margin": stability_margin, "worst_spectral_radius": worst[0],
                "worst_loop": {"dt": worst[1], "delay_samples": worst[2]}, "loops_checked": len(radii),
                "nominal_spectral_radius": nominal.spectral_radius, "nominal_gain_margin": nominal.gain_margin,
                "nominal_phase_margin_deg": nominal.phase_margin,
                "nominal_delay1_spectral_radius": nominal_delay.spectral_radius,
                "text": (f"sampled loop (python-control, linearised at rest) worst spectral radius "
                         f"{worst[0]:.7g} over {len(radii)} (plant, Ts, delay) loops "
                         f"(bound 1 − {stability_margin:g}: {'holds' if worst[0] <= 1 - stability_margin else 'FAILS'})"
                         # the loop's own margins follow (_with_margins) where loop_margins applies
                         + ("" if _has_margins(base) else
                            f"; nominal Ts = 0.5 ms (python-control, of the PID part): gain margin "
                            f"{nominal.gain_margin:.3g}, phase margin {nominal.phase_margin:.3g}°"))}
        return _with_margins(rep, ctrl, objective, stability_margin, stability_loops, margins,
                             min_gain_margin_db, min_phase_margin_deg)
    if isinstance(ctrl, FOFA):
        from ...analysis.theorem1 import check_gains

        rep = check_gains(ctrl)
        return {"kind": "Theorem 1", "ok": rep.ok, "failed": [c.name for c in rep.failed],
                "conditions": {c.name: {"holds": c.holds, "margin": c.margin} for c in rep.conditions},
                "text": "Theorem 1's conditions " + ("all hold" if rep.ok else
                                                     "fail: " + ", ".join(c.name for c in rep.failed))}
    return {"kind": "none", "ok": True, "text": "no constraint declared for this controller"}


def _with_margins(rep, ctrl, objective, stability_margin, stability_loops, margins, min_gm_db, min_pm_deg) -> dict:
    """``rep`` with the margin rule (when ``margins``) and the nominal loop's margins."""
    base = getattr(objective, "plant", None) or PlantParams()
    if not _has_margins(base):
        rep["margins"] = None
        return rep
    from ...linear.margins import loop_margins

    nominal = {f"delay{d}": _margin_entry(loop_margins(base, ctrl, PAPER_DT, d), min_gm_db, min_pm_deg,
                                          stability_margin) for d in (0, 1)}
    rep["margins"] = nominal
    rep["margins_required"] = bool(margins)
    rep["min_gain_margin_db"], rep["min_phase_margin_deg"] = float(min_gm_db), float(min_pm_deg)
    words = "; ".join(
        f"delay {d}: GM {e['gain_margin']:.3g} (up {e['upper_gain_margin_db']:.3g} dB"
        + (f", conditionally stable below × {e['lower_gain_margin']:.3g}" if e["conditionally_stable"] else "")
        + f"), PM {e['phase_margin_deg']:.3g}° (worst {e['worst_phase_margin_deg']:.3g}°), Ms {e['sensitivity_peak']:.3g}"
        for d, e in ((0, nominal["delay0"]), (1, nominal["delay1"])))
    if margins:
        viol = _margin_loop_violation(ctrl, objective, stability_loops, stability_margin, min_gm_db, min_pm_deg)
        rep["margin_violation"] = viol
        rep["ok"] = bool(rep["ok"] and viol == 0.0)
        rep["kind"] = "sampled-loop stability and margins"
        rep["text"] += (f"; margins (≥ {min_gm_db:g} dB, ≥ {min_pm_deg:g}°, delay 0 and 1): "
                        f"{'hold' if viol == 0 else 'FAIL'}; nominal {words}")
    else:
        rep["text"] += f"; nominal {words}"
    return rep


def _margin_loop_violation(ctrl, objective, stability_loops, stability_margin, min_gm_db, min_pm_deg,
                           stop_at_first: bool = False) -> float:
    worst = 0.0
    for pl, dt, d in _margin_loops(objective, stability_loops):
        if _has_margins(pl):
            viol = margin_violation(_margins_of(pl, ctrl, dt, d), min_gm_db, min_pm_deg, stability_margin)
        else:  # no linearisation of this plant: its stability as before
            viol = max(_pid_radius(pl, ctrl, dt, d) - (1.0 - stability_margin), 0.0)
            viol = 3.0 + 100.0 * viol if viol > 0 else 0.0
        worst = max(worst, viol)
        if stop_at_first and worst >= 3.0:
            break
    return worst


def _violation(ctrl, objective, stability_margin, require_theorem1, stability_loops, margins: bool = True,
               min_gm_db: float = MIN_GAIN_MARGIN_DB, min_pm_deg: float = MIN_PHASE_MARGIN_DEG) -> float:
    """0 if the candidate meets the search constraints, else a positive excess."""
    from ...controllers import FOFA

    if _is_loop_controller(ctrl) and margins:
        return _margin_loop_violation(ctrl, objective, stability_loops, stability_margin, min_gm_db, min_pm_deg,
                                      stop_at_first=True)
    if _is_loop_controller(ctrl):
        worst = 0.0
        for pl, dt, d in _loops(objective, stability_loops):
            worst = max(worst, _pid_radius(pl, ctrl, dt, d))
            if worst > 1.0 - stability_margin:
                break
        return max(worst - (1.0 - stability_margin), 0.0)
    if isinstance(ctrl, FOFA) and require_theorem1:
        from ...analysis.theorem1 import check_gains

        return float(len(check_gains(ctrl).failed))
    return 0.0
