"""What the Pareto fronts (:mod:`hydroservo.experiments.studies.pareto`) say: each controller's
knee, which knee is best on each objective, which controllers have no front point that completes
90 % of the envelope, and how far one front dominates another (set coverage)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["KneeRow", "ParetoFinding", "pareto_finding", "coverage"]


@dataclass(frozen=True)
class KneeRow:
    """One controller's knee point and its front."""

    name: str
    display: str
    n_points: int
    nominal_error: float
    envelope_p90: float
    envelope_failures: int
    n_envelope: int
    activity: float
    chattering: float
    envelope_activity_median: float
    params: dict
    scaled: tuple
    completes: bool  # the knee fails on at most 10 % of the envelope and completes every nominal run
    any_completes: bool  # some front point does


@dataclass(frozen=True)
class ParetoFinding:
    """The comparison of the fronts."""

    knees: tuple  # KneeRow, in the records' order
    best: dict  # objective -> (display, value): the smallest knee value among the knees that complete
    none_completes: tuple  # displays of controllers none of whose front points complete
    coverage: tuple  # (A, B, share of B's front points dominated by a point of A's), A ≠ B
    fofa_vs: tuple  # (display, "dominates" | "is dominated by" | "trades off with"): FOFA's knee against each other knee
    noisy_activity: tuple = ()  # (display, median TV(u)/s over the envelope runs) of the completing knees, lowest first


def _dominates(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return bool(np.all(a <= b) and np.any(a < b))


def coverage(front_a, front_b) -> float:
    """Share of the points of ``front_b`` ((n, k), minimised) dominated by some point of ``front_a``."""
    a, b = np.asarray(front_a, dtype=float), np.asarray(front_b, dtype=float)
    if b.shape[0] == 0:
        return 0.0
    return float(np.mean([any(_dominates(p, q) for p in a) for q in b]))


def pareto_finding(records) -> ParetoFinding:
    """The finding of a :class:`hydroservo.experiments.studies.pareto.ParetoRecords`."""
    fail, act_fail = records.failure_penalty, records.activity_penalty

    def ok(p) -> bool:
        return p.envelope_p90 < fail and p.nominal_error < fail and p.activity < act_fail

    knees = []
    for f in records.fronts:
        k = f.knee_point
        knees.append(KneeRow(f.name, f.display, len(f.points), k.nominal_error, k.envelope_p90, k.envelope_failures,
                             records.n_envelope, k.activity, k.chattering, k.envelope_activity_median, dict(k.params),
                             tuple(f.scaled), ok(k), any(ok(p) for p in f.points)))
    best = {}
    for obj in ("nominal_error", "envelope_p90", "activity"):
        cand = [(getattr(r, obj), r.display) for r in knees if r.completes]
        if cand:
            v, d = min(cand)
            best[obj] = (d, v)
    pts = {f.display: np.array([p.objectives for p in f.points]) for f in records.fronts}
    cov = tuple((a, b, coverage(pts[a], pts[b])) for a in pts for b in pts if a != b)
    fofa_vs = []
    fofa = next((r for r in knees if r.name == "fofa"), None)
    if fofa is not None:
        fk = (fofa.nominal_error, fofa.envelope_p90, fofa.activity)
        for r in knees:
            if r.name == "fofa":
                continue
            rk = (r.nominal_error, r.envelope_p90, r.activity)
            rel = "dominates" if _dominates(fk, rk) else "is dominated by" if _dominates(rk, fk) else "trades off with"
            fofa_vs.append((r.display, rel))
    noisy = tuple(sorted(((r.display, r.envelope_activity_median) for r in knees
                          if r.completes and np.isfinite(r.envelope_activity_median)), key=lambda x: x[1]))
    return ParetoFinding(tuple(knees), best, tuple(r.display for r in knees if not r.any_completes), cov,
                         tuple(fofa_vs), noisy)
