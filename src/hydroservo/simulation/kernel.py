"""The compiled sampled-data loop: one closed-loop run on plain arrays, and a batch of them over threads.

Order of operations in one sample ``k`` (t_k = k·dt), for k = 0 … N — the one place it is
written down (:func:`hydroservo.simulate` refers here):

1. **Measure.** ``y_k = y(t_k) + n_y[k]`` and ``P_L,k = P_L(t_k) + n_p[k]``; the noise is drawn
   from the run's own generator (:mod:`.noise`: NumPy's legacy stream of the run's seed), y before P_L.
2. **Log** the plant state x(t_k) and the controller's logged state ``st[0:n_logged]`` (the
   slots its :class:`~hydroservo.registry.ControllerState` declares logged, e.g. x̂_k, θ̂_k)
   *before* it is updated with this sample (every ``log_every``-th sample, when series are kept).
3. **Control.** The controller computes u_k from y_k, P_L,k, the reference at t_k and its
   state, and advances its own state (observer, adaptation, integrators) by one sample,
   using u_k as the voltage it applied.
4. **Summarise** sample k into the run's metrics accumulator (:mod:`hydroservo.outcomes.summary`),
   with θ̂_k read (before step 3) from the slots the declaration names ``theta_hat``, if any;
   then, if the true error |e_k| = |x_d(t_k) − y(t_k)| exceeds the run's ``tracking_bound``, the
   run stops with status ``lost_tracking`` at t_k, sample k kept (docs/interpretation.md,
   "Lost tracking").
5. **Hold and integrate.** The plant receives u_k (``delay_samples = 0``, the paper's timing)
   or u_{k−1} (``delay_samples = 1``: a controller that needs one period to compute; u_{−1} = 0)
   and holds it on [t_k, t_{k+1}) while it is integrated by ``substeps`` RK4 steps, the valve
   clipping it to the plant's ±u_max. The last sample (k = N) is measured, controlled and
   summarised but not integrated.

A run stops early, keeping every sample computed so far, when the plant step reports the
pressure limit, when the controller reports a status (θ̂1 reached 0), when u or the state
becomes non-finite, when |y| exceeds ``position_limit``, or when |e| exceeds
``tracking_bound``; it returns the status code and the number of valid samples (for
``lost_tracking`` the last valid sample is the one that lost tracking).

How it is compiled (one fused loop per (controller, plant model) pair, from the readable kernels):
the dispatch (:mod:`hydroservo.simulation.dispatch`) hands the loop the registered kernels
compiled to be inlined into it (:func:`~hydroservo.simulation.dispatch.inlined`: the same source,
so every equation is still written once, in its kernel), and the loop keeps the controller's
state, the plant's state, the metrics accumulator and copies of the two parameter arrays on its
own stack (:mod:`hydroservo.simulation.stack`). With nothing left in memory that a store could
alias, LLVM keeps the state in registers and hoists everything computed from parameters alone
out of the sample loop. A run that keeps metrics only runs the same compiled loop with
``log_every = 0``: its log branch is a test of a loop invariant, which costs nothing measurable
(0.97-1.03 of a loop compiled without the branch, FOFA, LOFC and PID, interleaved), and one
compiled loop per (controller, plant model) instead of two takes a cold ``reproduce`` from 10
compilations to 7. The arithmetic, and its order, is that of the kernels: results are the
same bit for bit.

Where the time goes (issue 15; docs/performance.md, "How far the loop is from a hand-written
one"): a hand-fused numba loop of one FOFA sample, every state in a local, the same operations
in the same order (metrics equal bit for bit), runs at 0.89-0.93 of this loop's time, and is
even with it once this loop's FOFA kernel is put back in; no single construct of the kernels
accounts for the difference. The plant's RK4 alone is a chain of four dependent square roots,
about 40 % of a FOFA sample.
"""

from __future__ import annotations

import functools
import inspect
import math
import os
import types
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numba import njit

from .. import status as st
from .dispatch import (CALLS, arithmetic_options, controller_init, controller_n_logged, controller_step,
                       controller_theta_slots, inlined_callees, plant_check, plant_outputs, plant_sample)
from ..outcomes.summary import N_ACC, accumulate, reset
from .noise import seeded, standard_normal
from .stack import borrowed, local_params, local_state, local_zeros


@njit(cache=True)
def run_one(ctag, cp, ptag, pp, x0, ref, force_tab, force_scale, flow_tab, flow_scale,
            noise_y, noise_p, seed, dt, nsub, delay, position_limit, tracking_bound, steady_from, sat_level,
            th1_floor, acc, k0, n_total, carry, log_every, x_log, y_log, est_log, u_log, aux_log, root_log):
    """One closed-loop run. Logs go to the ``*_log`` arrays when ``log_every`` > 0 (row
    k // log_every for every k divisible by ``log_every``; 0: metrics only, the arrays unread). Returns (n_valid, status code).

    The controller's state, the plant's and the metrics accumulator are arrays on this
    function's stack (:mod:`hydroservo.simulation.stack`), of the sizes their declarations
    give; the accumulator is copied to ``acc`` at the end.

    A run may be computed in segments (a metrics-only run streamed through its inputs,
    :mod:`hydroservo.simulation.streaming`): this call computes samples ``k0 … k0 + n − 1``
    of a run of ``n_total`` samples, ``ref`` and the tables holding that segment's rows (the
    plant reads them at the segment's own sample index). At the end the plant state goes back
    to ``x0``, the controller state and u_{k−1} to ``carry`` (its first slots, then the last),
    the accumulator to ``acc``; a call with ``k0 > 0`` starts from them instead of from rest
    (segments are noise-free: the noise generator, :mod:`.noise`, is the run's own and starts
    from ``seed`` at every call). The number of logged controller
    slots and θ̂'s slots come from the same declaration, as constants of the dispatch
    (:func:`~hydroservo.simulation.dispatch.controller_theta_slots`)."""
    n = ref.shape[0]
    logs = log_every > 0
    cp = local_params(ctag, cp)  # read-only copies: no store can alias them, LLVM keeps them in registers
    pp = local_params(ptag, pp)
    force_tab = borrowed(force_tab)  # held by the caller: no reference counting per sample
    flow_tab = borrowed(flow_tab)
    ctrl = local_state(ctag)
    x = local_state(ptag)
    nx = x.shape[0]
    for i in range(nx):
        x[i] = x0[i]
    a = local_zeros(N_ACC)
    ns = ctrl.shape[0]
    resume = k0 > 0
    u_prev = 0.0
    if resume:  # the state the previous segment left
        for i in range(ns):
            ctrl[i] = carry[i]
        u_prev = carry[ns]
        for i in range(N_ACC):
            a[i] = acc[i]
    else:
        reset(a)
    noisy = noise_y > 0.0 or noise_p > 0.0
    rng, block = seeded(seed, noisy)  # the run's own generator, if it draws (a resumed run is noise-free)
    t1, t2, t3 = controller_theta_slots(ctag)  # θ̂'s slots: constants from the declaration
    has_theta = t1 >= 0
    n_est = controller_n_logged(ctag)  # logged slots: a constant, so the copy unrolls
    row = 0  # next log row
    countdown = 0  # samples until the next logged one (a counter, not k % log_every: no division)
    n_valid, code = k0 + n, st.OK
    for k in range(n):
        kg = k0 + k  # the sample's index in the run
        y_m, p_m = plant_outputs(ptag, x)  # 1. measure
        if noisy:
            if noise_y > 0.0:
                y_m += noise_y * standard_normal(rng, block)
            if noise_p > 0.0:
                p_m += noise_p * standard_normal(rng, block)
        if kg == 0:
            controller_init(ctag, ctrl, cp, y_m)
        logging = logs and countdown == 0
        if logging:  # 2. log
            for i in range(nx):
                x_log[row, i] = x[i]
            y_log[row] = y_m
            for i in range(n_est):
                est_log[row, i] = ctrl[i]
        th1, th2, th3 = (ctrl[t1], ctrl[t2], ctrl[t3]) if has_theta else (0.0, 0.0, 0.0)
        u, aux, root, cstat = controller_step(ctag, ctrl, cp, y_m, p_m,  # 3. control
                                              ref[k, 0], ref[k, 1], ref[k, 2], ref[k, 3], dt)
        if cstat != st.OK:
            n_valid, code = kg, cstat
            break
        if not (math.isfinite(u) and math.isfinite(aux)):
            n_valid, code = kg, st.NONFINITE
            break
        if logging:
            u_log[row] = u
            aux_log[row] = aux
            root_log[row] = root
            row += 1
            countdown = log_every
        countdown -= 1
        e = x[0] - ref[k, 0]
        accumulate(a, kg, e, u, u_prev, kg >= steady_from, sat_level,  # 4. summarise
                   has_theta, th1, th2, th3, th1_floor)
        if abs(e) > tracking_bound:
            n_valid, code = kg + 1, st.LOST_TRACKING
            break
        if kg == n_total - 1:
            break
        u_applied = u_prev if delay == 1 else u  # 5. hold and integrate
        u_prev = u
        pstat = plant_sample(ptag, x, u_applied, k, nsub, dt, force_tab, force_scale, flow_tab, flow_scale, pp)
        if pstat != st.OK:
            n_valid, code = kg + 1, pstat
            break
        cs = plant_check(ptag, x, position_limit)
        if cs != st.OK:
            n_valid, code = kg + 1, cs
            break
    for i in range(N_ACC):
        acc[i] = a[i]
    for i in range(nx):
        x0[i] = x[i]
    for i in range(ns):
        carry[i] = ctrl[i]
    carry[ns] = u_prev
    return n_valid, code


@njit(cache=True, nogil=True)
def run_many(ctag, cps, ptag, pps, x0s, refs, ref_index, force_tabs, force_index, force_scale,
             flow_tabs, flow_index, flow_scale,
             noise_y, noise_p, seeds, dt, nsub, delays, position_limit, tracking_bounds, steady_from, sat_levels,
             th1_floors, accs, k0, n_total, carries, log_every, x_logs, y_logs, est_logs, u_logs, aux_logs, root_logs, n_valid, status):
    """:func:`run_one` for every row of the per-run arrays, on the calling thread, without the GIL
    (:func:`run_threaded` calls it from several threads, each on its own rows).

    One compiled loop serves runs that keep their series and runs that keep metrics only (zero
    log rows, or ``log_every`` 0: :func:`run_one` then never reads the logs).

    Every run has the same controller and plant model (the dispatch tags). External inputs
    are rows of shared tables (run i reads ``force_tabs[force_index[i]]`` scaled by
    ``force_scale[i]``; scale 0: no input, the table is not read); logs have one leading row
    per run (zero rows when no series are kept). ``k0``, ``n_total``: the segment these
    tables hold (:func:`run_one`); ``x0s``, ``carries`` and ``accs`` are updated in place.
    """
    m = cps.shape[0]
    keep = x_logs.shape[0] > 0 and log_every > 0
    every = log_every if keep else 0
    for i in range(m):
        j = np.int64(i) if keep else np.int64(0)
        nv, code = run_one(ctag, cps[i], ptag, pps[i], x0s[i], refs[ref_index[i]],
                           force_tabs[force_index[i]], force_scale[i], flow_tabs[flow_index[i]], flow_scale[i],
                           noise_y[i], noise_p[i], seeds[i], dt, nsub, delays[i], position_limit,
                           tracking_bounds[i], steady_from, sat_levels[i], th1_floors[i], accs[i], k0, n_total,
                           carries[i], every, x_logs[j], y_logs[j], est_logs[j], u_logs[j], aux_logs[j],
                           root_logs[j])
        n_valid[i] = nv
        status[i] = code


def _rebind(func, name=None, **names):
    """``func`` with some of its globals replaced (the same code, other callees); ``name``: under
    another name (numba's on-disk cache names a function's files by its qualified name)."""
    out = types.FunctionType(func.__code__, {**func.__globals__, **names}, name or func.__name__, func.__defaults__)
    out.__qualname__ = name or func.__qualname__
    return out


def _loops(arithmetic: str, cached: bool) -> object:
    """:func:`run_many` for one arithmetic (:data:`~.settings.ARITHMETIC`), cached on disk or not:
    the same code, calling the dispatch functions of that arithmetic (:data:`~.dispatch.CALLS`),
    and for "fast" compiled with :data:`~.dispatch.FAST_MATH` itself, every kernel it reaches a fast
    clone (:func:`~.dispatch.inlined_callees`). Named apart, because
    numba's on-disk cache names a function's files by its qualified name."""
    if arithmetic == "exact" and cached:
        return run_many
    suffix = ("_fast" if arithmetic == "fast" else "") + ("" if cached else "_uncached")
    options = arithmetic_options(arithmetic == "fast")
    names = {**inlined_callees(run_one.py_func, True), **CALLS[arithmetic]._asdict()} if options else {}
    # The fast run_one is inlined into run_many: called out of line, the call goes to a weak symbol,
    # which a process that compiled the loop resolves to run_one's own compilation and a process that
    # loaded it from the cache to the copy in run_many's, and with reassoc those two gave other bits.
    inline = {"forceinline": True} if options else {}
    one = njit(cache=cached, **inline, **options)(_rebind(run_one.py_func, "run_one" + suffix, **names))
    return njit(cache=cached, nogil=True, **options)(_rebind(run_many.py_func, "run_many" + suffix, run_one=one))


#: The batch loops by (arithmetic, cached). Uncached: for controllers and plant models registered
#: from outside the package (see :func:`hydroservo.register_controller`): numba's cache index of a
#: loop pickles the dispatch tags of every compiled version, and a tag from a user's module could
#: not be unpickled by a process that does not import that module.
LOOPS = {(arithmetic, cached): _loops(arithmetic, cached) for arithmetic in CALLS for cached in (True, False)}


def loop_for(controller_entry, plant_entry, arithmetic: str = "exact"):
    """The batch loop to call for a (controller, plant model) pair and an arithmetic: :func:`run_many`,
    its fast compilation, or the uncached compilation of either for a pair registered from outside the package."""
    return LOOPS[arithmetic, controller_entry.builtin and plant_entry.builtin]


#: The arguments of :func:`run_many` with one leading row per run: what :func:`run_threaded`
#: slices (the logs too, where they are kept); every other argument is shared by the runs.
PER_RUN = frozenset(("cps", "pps", "x0s", "ref_index", "force_index", "force_scale", "flow_index", "flow_scale",
                     "noise_y", "noise_p", "seeds", "delays", "tracking_bounds", "sat_levels", "th1_floors", "accs",
                     "carries", "n_valid", "status"))
LOGS = frozenset(("x_logs", "y_logs", "est_logs", "u_logs", "aux_logs", "root_logs"))
_PARAMS = tuple(inspect.signature(run_many.py_func).parameters)
#: Pieces per thread a batch is cut into: small enough that a thread that finishes early takes
#: another (runs of one batch may stop early, or differ in cost), large enough that the call
#: overhead (tens of µs) stays negligible.
PIECES_PER_THREAD = 4


def run_threaded(loop, args: tuple, threads: int) -> None:
    """``loop(*args)`` (:func:`run_many`'s arguments) for a batch of runs on ``threads`` threads.

    The runs are cut into contiguous pieces (:data:`PIECES_PER_THREAD` per thread), and each
    piece is one call of the same compiled loop on views of the per-run arrays
    (:data:`PER_RUN`), taken by the next free thread of a pool; the loop releases the GIL, so
    the pieces run at once. Why threads here and not numba's ``prange``: a ``parallel=True``
    loop is compiled separately from the serial one, for every (controller, plant model),
    and its parallel lowering costs seconds per compilation (a cold ``reproduce`` compiled ten
    of them); one compiled loop now serves every thread count. Each run is still computed by
    one thread from its own seed, so the results do not depend on ``threads`` (tested).
    """
    m = args[_PARAMS.index("cps")].shape[0]
    if threads <= 1 or m <= 1:
        loop(*args)
        return
    keep = args[_PARAMS.index("x_logs")].shape[0] > 0
    sliced = [i for i, name in enumerate(_PARAMS) if name in PER_RUN or (keep and name in LOGS)]
    size = -(-m // (threads * PIECES_PER_THREAD))

    def piece(start: int) -> None:
        part = list(args)
        for i in sliced:
            part[i] = args[i][start:start + size]
        loop(*part)

    list(_pool(min(threads, -(-m // size))).map(piece, range(0, m, size)))


@functools.lru_cache(maxsize=None)
def _pool_of(threads: int, pid: int) -> ThreadPoolExecutor:
    return ThreadPoolExecutor(threads, thread_name_prefix="hydroservo")


def _pool(threads: int) -> ThreadPoolExecutor:
    """A pool of ``threads`` threads, kept for the process (a forked child makes its own)."""
    return _pool_of(threads, os.getpid())
