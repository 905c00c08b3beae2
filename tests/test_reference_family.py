"""The reference family of issue 12, item 5, on the nominal plant, for every default controller
(:mod:`hydroservo.experiments.studies.family`, the same runs as the report's table): sines from
rest with no ramp (ẋ_d(0) = A·ω while the plant is at rest, 1 mm to a quarter of the stroke,
0.05-2 Hz), point-to-point moves of other sizes, a chirp, a multisine and a sampled reference.

Every *feasible* reference completes (status ok); FOFA and LOFC end within 1e-5 m. A reference
:func:`hydroservo.feasibility` finds beyond the plant is kept apart (asserted to be flagged, not
blamed). Claims the defaults do not meet are ``xfail(strict=True)`` with the measured failure.

Runtime: a few seconds (one batch of every run).
"""

from __future__ import annotations

import math

import pytest

import hydroservo as hs
from hydroservo.experiments.studies import family as fm
from hydroservo.report.sections.family import family_sentence, family_table

#: Measured failures of the defaults on feasible references (status and time, or final max |e|).
_SLOW = "the margin-held loop (6 dB / 30°, lowest gain crossover 4.0 rad/s) lags the reference past the tracking bound"
#: docs/interpretation.md, "What a PID with accepted margins can track" (tests/test_pid_limits.py:
#: hs.pid_completions and hs.pid_tracking_limits)
_NONE = "; no PID of an 11,400-point grid that could meet 6 dB / 30° completes it in simulation (the structure's limit)"
_AT_2_HZ = "; none found below |S| = 0.54 at 2 Hz either, against the 0.4 the bound allows"
_TUNING = ("; 27 PIDs of the grid meeting 6 dB / 30° complete it (ki ≤ half the default's), each failing ≥ 11 of "
           "the selection's 30 design runs against the default's 7: the design set's trade")
XFAIL: dict = {
    ("pid", "sine from rest 0.05 m 0.5 Hz"): "lost_tracking at 0.79 s; " + _SLOW + _NONE,
    ("pid", "sine from rest 0.05 m 2 Hz"): "lost_tracking at 0.03 s; " + _SLOW + _NONE + _AT_2_HZ,
    ("pid", "sine from rest 0.15 m 0.5 Hz"): "lost_tracking at 0.80 s; " + _SLOW + _NONE,
    ("pid", "sine from rest 0.3 m 0.5 Hz"): "lost_tracking at 0.80 s; " + _SLOW + _NONE,
    ("pid", "multisine"): "lost_tracking at 1.45 s; " + _SLOW + _NONE,
    ("pid", "chirp 0.01 m 0.1-2 Hz"): "lost_tracking at 2.55 s; " + _SLOW + _TUNING,
    ("pidff", "sine from rest 0.05 m 2 Hz"): "lost_tracking at 0.04 s; feed-forward of ẋ_d(0) cannot move a "
                                             "cylinder at rest; " + _SLOW + "; with PIDFF's feed-forward, no "
                                             "feedback of the grid that could meet 6 dB / 30° completes it either",
}


@pytest.fixture(scope="module")
def runs():
    return {(r.controller, r.reference): r for r in fm.run_family()}


def _params():
    out = []
    for c in fm.CONTROLLERS:
        for name in fm.family():
            marks = [pytest.mark.xfail(strict=True, reason=XFAIL[(c, name)])] if (c, name) in XFAIL else []
            out.append(pytest.param(c, name, marks=marks, id=f"{c}-{name}"))
    return out


@pytest.mark.parametrize("controller, ref", _params())
def test_reference_family(runs, controller, ref):
    r = runs[(controller, ref)]
    if not r.feasible:
        pytest.skip(f"{ref} is beyond the plant ({r.limit}): kept apart, no controller blamed")
    assert r.status == "ok", f"{controller} on {ref}: {r.status} at {r.t_stop:.3f} s"
    if controller in ("fofa", "lofc"):
        assert r.steady_max_abs_error <= fm.BAR, f"{controller} on {ref}: final max |e| {r.steady_max_abs_error:.3g} m"


def test_the_family_spans_what_the_issue_asks():
    refs = fm.family()
    sines = [r for r in refs.values() if isinstance(r, hs.Sine)]
    assert min(s.amplitude for s in sines) == 0.001 and max(s.amplitude for s in sines) == hs.PlantParams().stroke / 4
    hz = {round(s.omega / (2 * math.pi), 6) for s in sines}
    assert min(hz) == 0.05 and max(hz) == 2.0
    assert all(s.rate == math.inf and s.evaluate([0.0])[0, 1] == pytest.approx(s.amplitude * s.omega) for s in sines)
    kinds = {type(r).__name__ for r in refs.values()}
    assert {"Sine", "PointToPoint", "MultiSine", "SampledReference"} <= kinds
    assert any("chirp" in name for name in refs)


def test_an_infeasible_reference_is_flagged_and_a_feasible_one_is_not(runs):
    fast = runs[("fofa", "sine from rest 0.3 m 2 Hz")]  # 47 m/s² at 3.8 m/s: beyond the valve under that load
    slow = runs[("fofa", "sine from rest 0.001 m 0.05 Hz")]
    assert slow.feasible and slow.limit == ""
    assert not fast.feasible and fast.limit in ("velocity", "force", "travel", "start")
    # 0.15 m at 2 Hz from rest: its own profile is within the plant, but catching up ẋ_d(0) = 1.88 m/s
    # within the tracking bound asks 1.37 kN of the 1.26 kN the margin leaves (hs.feasibility's start check)
    start = runs[("fofa", "sine from rest 0.15 m 2 Hz")]
    assert not start.feasible and start.limit == "start"


def test_the_report_table_and_sentence_come_from_these_runs(runs):
    rs = list(runs.values())
    table = family_table(rs)
    assert table.count("\n") == len(fm.family()) + 1
    assert "no (" in table  # the infeasible reference is marked
    sentence = family_sentence(rs)
    for c in fm.CONTROLLERS:
        mine = [r for r in rs if r.controller == c and r.feasible]
        done = sum(r.status == "ok" for r in mine)
        assert f"completes {done} of {len(mine)}" in sentence
