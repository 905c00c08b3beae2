"""The execution core shared by :func:`hydroservo.simulate` and :func:`hydroservo.simulate_batch`:
validated runs in, one call of the compiled loop per (controller, plant model) group
(:mod:`.groups`), raw arrays out; a long metrics-only call goes segment by segment
(:mod:`.streaming`). Nothing here is public; the two front ends validate and shape.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import _validate as v
from ..errors import ParameterError, ParameterTypeError
from ..outcomes.summary import N_ACC, steady_start
from ..registry import ControllerEntry, PlantEntry, entry_for_controller, entry_for_plant
from ..signals.disturbances import Disturbance
from ..signals.references import CallableReference, reference as named_reference
from . import streaming
from .groups import Raw, distinct_references, run_group, thread_count
from .inputs import evaluate_reference, reference_span, stacked, tables
from .memory import check_memory, estimate_bytes
from .settings import tracking_bound_of_span

#: The named references as objects, made once per name (frozen: every call with the name shares one).
_NAMED_REFERENCES: dict = {}


def as_reference(ref):
    """A name, a reference object (with ``evaluate``) or a callable, as a reference object."""
    if isinstance(ref, str):
        hit = _NAMED_REFERENCES.get(ref)
        if hit is None:
            hit = _NAMED_REFERENCES[ref] = named_reference(ref)  # an unknown name raises: nothing kept
        return hit
    if hasattr(ref, "evaluate"):
        return ref
    if callable(ref):
        return CallableReference(ref)
    raise ParameterTypeError("reference", ref, "a name ('sine1', 'sine2', 'p2p'), a reference object or a callable")


def check_seed(field_name: str, seed) -> int:
    """A validated seed; ``None`` draws a fresh one from the OS's entropy, recorded with the run
    so that the run can be repeated."""
    if seed is None:
        return int(np.random.SeedSequence().entropy % (2**63))
    return v.integer(field_name, seed, 0)


def initial_state(plant, x0, field_name: str = "x0") -> np.ndarray:
    """The plant's initial state: rest, or ``x0`` (the first three entries y, ẏ, P_L; a
    servo-valve spool may be given as a fourth)."""
    nx = len(plant.STATE_NAMES)
    x = np.zeros(nx)
    if x0 is None:
        return x
    if not v.real_entries(x0):
        raise ParameterTypeError(field_name, x0, f"a sequence of 3 or {nx} real numbers")
    try:
        arr = np.asarray(x0, dtype=float)
    except (TypeError, ValueError):
        raise ParameterTypeError(field_name, x0, f"a sequence of 3 or {nx} real numbers") from None
    if arr.ndim != 1 or arr.size not in (3, nx):
        more = f" or {nx} ({', '.join(plant.STATE_NAMES)})" if nx > 3 else ""
        raise ParameterError(field_name, x0, f"a sequence of exactly 3 real numbers (y, ẏ, P_L){more}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(field_name, x0, "finite numbers only")
    x[:arr.size] = arr
    if abs(x[2]) >= plant.Ps:
        raise ParameterError(f"{field_name}[2] (P_L)", float(x[2]), f"|P_L| < Ps = {plant.Ps} Pa (Assumption 4)")
    return x


@dataclass
class Run:
    """One validated closed-loop run (what :func:`execute` needs)."""

    plant: object
    controller: object
    reference: object
    seed: int
    noise_std: float
    pressure_noise_std: float
    delay_samples: int
    x0: np.ndarray
    disturbance: Disturbance
    tracking_bound: float | None = None  # [m]; None: default_tracking_bound of the run's reference
    plant_entry: PlantEntry = field(init=False)
    controller_entry: ControllerEntry = field(init=False)

    def __post_init__(self):
        self.plant_entry = entry_for_plant(self.plant)
        self.controller_entry = entry_for_controller(self.controller)
        stroke = getattr(self.plant, "stroke", None)
        if stroke is not None and self.noise_std > stroke:
            raise ParameterError("noise_std", self.noise_std,
                                 f"at most the plant's stroke ({stroke:g} m): position noise larger than the "
                                 "travel is not a sensor's (a unit error? noise_std is in m)")


def execute(runs: list[Run], n: int, dt: float, nsub: int, position_limit: float, steady_window: float, *,
            keep_series: bool, log_every: int = 1, threads: int | None = None, chunk: int | None = None,
            progress=None, arithmetic: str = "exact") -> Raw:
    """Run every run (samples 0 … n−1, t_k = k·dt) through the compiled loop.

    Runs are grouped by (controller, plant model) and each group is one parallel call per
    ``chunk`` runs; ``progress(k)`` is called with the number of runs finished by each call (a
    streamed call: with each segment's share of its runs, a fraction). ``arithmetic``: which
    compilation of the loop runs them (:data:`~.settings.ARITHMETIC`).
    """
    m = len(runs)
    n_refs = len({id(r.reference) for r in runs})
    n_tables = len({id(r.disturbance) for r in runs})
    rows = (n - 1) // log_every + 1
    width = max((len(r.plant_entry.state_names) + len(r.controller_entry.logged) + 4 for r in runs), default=0)
    specs = [r.disturbance.kernel_tables(r.plant) for r in runs]
    streamed = streaming.streamable(runs, specs, n, keep_series)
    check_memory(streaming.segment_bytes(nsub, n_refs, 2 * n_tables) if streamed else
                 estimate_bytes(n, nsub, n_refs=n_refs, n_tables=2 * n_tables, runs_kept=m if keep_series else 0,
                                rows=rows, width=width), n=n, dt=dt, keep_series=keep_series)
    if streamed:
        return streaming.execute_streamed(runs, specs, n, dt, nsub, position_limit, steady_window, threads,
                                          progress, arithmetic)
    ref_objs, ref_index = distinct_references(runs)
    refs = [evaluate_reference(ref, n=n, dt=dt) for ref in ref_objs]
    # one reference: a view, not a copy of its n × 4 floats (the loop reads it in place, read-only)
    refs_arr = refs[0][np.newaxis] if len(refs) == 1 else stacked(refs)
    # the default bound reads the span of x_d: once per distinct reference, where some run needs it
    spans = ([reference_span(obj, ref) for obj, ref in zip(ref_objs, refs)]
             if any(r.tracking_bound is None for r in runs) else None)
    bounds = np.array([r.tracking_bound if r.tracking_bound is not None
                       else tracking_bound_of_span(spans[j], r.plant, refs[j][0, 0] - r.x0[0])
                       for j, r in zip(ref_index.tolist(), runs)])
    # every input is evaluated (and so checked) before any run starts
    inputs = (*tables([f for f, _ in specs], n, dt, nsub), *tables([q for _, q in specs], n, dt, nsub))
    steady_from = steady_start(n, dt, steady_window)

    series: list | None = [None] * m if keep_series else None
    groups: dict[tuple, list[int]] = {}
    for i, r in enumerate(runs):
        groups.setdefault((r.controller_entry.name, r.plant_entry.name), []).append(i)
    if len(groups) > 1 or (chunk or m) < m:  # the outputs gathered from several calls
        acc = np.zeros((m, N_ACC))
        n_valid = np.zeros(m, dtype=np.int64)
        status = np.zeros(m, dtype=np.int64)
    with thread_count(threads):
        for idx in groups.values():
            size = chunk or len(idx)
            for start in range(0, len(idx), size):
                part = idx[start:start + size]
                sel = slice(None) if len(part) == m else part  # every run, in order: views, not copies
                g_acc, g_nv, g_st, logs = run_group(runs if len(part) == m else [runs[i] for i in part], refs_arr,
                                                     ref_index[sel], [a[sel] if a.ndim == 1 else a for a in inputs],
                                                     dt, nsub, position_limit, bounds[sel], steady_from, keep_series,
                                                     log_every, rows, arithmetic)
                if len(part) == m:  # one call of every run: its outputs are the call's
                    acc, n_valid, status = g_acc, g_nv, g_st
                else:
                    acc[sel], n_valid[sel], status[sel] = g_acc, g_nv, g_st
                if logs is not None:
                    for j, i in enumerate(part):
                        series[i] = {name: arr[j] for name, arr in logs.items()}
                if progress is not None:
                    progress(len(part))
    return Raw(acc, n_valid, status, [refs_arr[j] for j in ref_index.tolist()], series, log_every, inputs, nsub,
               dt / (2 * nsub), bounds)
