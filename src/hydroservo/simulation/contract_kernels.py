"""The kernel checks of :func:`hydroservo.check_controller`: ``init`` and ``step`` compiled and run
on a guarded state, the array bounds they keep, and a short closed loop (see
:mod:`hydroservo.simulation.contract`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..status import Status
from .settings import PAPER_DT

#: The nominal inputs of the kernel checks: the first samples of sine1 at the paper's period.
CHECK_DT = PAPER_DT
CHECK_SAMPLES = 20
#: Length of the closed-loop check on the nominal plant [s].
CHECK_DURATION = 0.2
#: Guard slots after the declared state in the compiled checks: a kernel that writes past the
#: declared size writes there (found), not into other memory.
GUARD = 64
_SENTINEL = -1.2345678e300


@dataclass(frozen=True)
class ContractCheck:
    """One point of the contract: ``passed`` True, False, or None (skipped: ``message`` says why)."""

    name: str
    passed: bool | None
    message: str

    def __str__(self) -> str:
        mark = {True: "pass", False: "FAIL", None: "skip"}[self.passed]
        return f"[{mark}] {self.name}: {self.message}"


class _Checks:
    """The checks so far, and the values later checks need."""

    def __init__(self):
        self.items: list[ContractCheck] = []

    def add(self, name: str, passed: bool | None, message: str) -> bool:
        self.items.append(ContractCheck(name, passed, message))
        return bool(passed)

    def skip(self, name: str, needs: str) -> bool:
        return self.add(name, None, f"not checked: needs {needs}")


def _kernel_problem(kernel) -> str | None:
    if not (callable(kernel) and hasattr(kernel, "py_func") and hasattr(kernel, "signatures")):
        return f"{getattr(kernel, '__name__', repr(kernel))} is not a numba kernel: decorate it with @njit"
    return None


def _error(exc: Exception) -> str:
    """The first line of an error (numba's typing errors are long)."""
    lines = [ln for ln in str(exc).strip().splitlines() if ln.strip()]
    return f"{type(exc).__name__}: {lines[0] if lines else ''}"[:400]


def _guarded(size: int, fill: float):
    """(buffer, st): ``st`` the first ``size`` slots (filled with ``fill``), guard slots after."""
    buf = np.full(size + GUARD, _SENTINEL)
    st = buf[:size]
    st[:] = fill
    return buf, st


def _padded(cp: np.ndarray) -> np.ndarray:
    """``cp`` as a view of a buffer with :data:`GUARD` zeros after it: a compiled kernel that reads
    past the parameters (numba does not check bounds) then reads a defined 0 instead of whatever
    memory follows, so the checks before "array bounds" do not depend on it; that check names
    the read."""
    return np.concatenate([cp, np.zeros(GUARD)])[:cp.size]


def _inputs():
    """The nominal inputs: sine1's first samples, y on the reference, P_L = 0."""
    from ..signals.references import reference

    t = np.arange(CHECK_SAMPLES) * CHECK_DT
    return np.ascontiguousarray(reference("sine1").evaluate(t), dtype=float)


def _init(c: _Checks, entry, cp, state) -> bool:
    name = "init"
    problem = _kernel_problem(entry.init)
    if problem:
        return c.add(name, False, problem)
    _, st = _guarded(state.size, np.nan)
    cp = _padded(cp)
    try:
        entry.init(st, cp, float(_inputs()[0, 0]))
    except Exception as exc:  # noqa: BLE001
        return c.add(name, False, f"init(st, cp, y0) does not compile or run on a state of {state.size} slots: "
                     f"{_error(exc)}")
    unset = [n for i, n in enumerate(state.logged) if not np.isfinite(st[i])]
    if unset:
        return c.add(name, False, f"leaves logged slot(s) {', '.join(unset)} unset (the loop logs them before "
                     "the first step)")
    return c.add(name, True, f"compiles on {state.size} slots and sets every logged slot")


def _step(c: _Checks, entry, cp, state) -> bool:
    name = "step"
    problem = _kernel_problem(entry.step)
    if problem:
        return c.add(name, False, problem)
    ref = _inputs()
    _, st = _guarded(state.size, 0.0)
    cp = _padded(cp)
    entry.init(st, cp, float(ref[0, 0]))
    for k in range(ref.shape[0]):
        try:
            out = entry.step(st, cp, float(ref[k, 0]), 0.0, *(float(x) for x in ref[k]), CHECK_DT)
        except Exception as exc:  # noqa: BLE001
            return c.add(name, False, "step(st, cp, y, p_meas, xd, xd1, xd2, xd3, dt) does not compile or run: "
                         + _error(exc))
        if not (isinstance(out, tuple) and len(out) == 4):
            got = f"{len(out)} values" if isinstance(out, tuple) else type(out).__name__
            return c.add(name, False, f"returns {got}; the contract is (u, aux, R, status)")
        u, aux, root, code = out
        if not all(isinstance(x, float) for x in (u, aux, root)) or not isinstance(code, int):
            return c.add(name, False, f"returns ({', '.join(type(x).__name__ for x in out)}); the contract is "
                         "(float u, float aux, float R, int status)")
        if not all(np.isfinite((u, aux, root))):
            return c.add(name, False, f"returns u = {u!r}, aux = {aux!r}, R = {root!r} at sample {k} of the "
                         "nominal inputs; all must be finite")
        if code != Status.OK.code:
            label = Status.from_code(code).value if 0 <= code < len(Status) else f"unknown code {code}"
            return c.add(name, False, f"returns status {label} at sample {k} of the nominal inputs")
    return c.add(name, True, f"compiles; (u, aux, R, status) finite and ok over {ref.shape[0]} nominal samples")


def _bounds(c: _Checks, entry, cp, state) -> bool:
    name = "array bounds"
    ref = _inputs()
    advice = "compiled, it reads or overwrites other memory"
    buf, st = _guarded(state.size, 0.0)  # compiled, with guard slots: writes past the end
    padded = _padded(cp)
    entry.init(st, padded, float(ref[0, 0]))
    for k in range(ref.shape[0]):
        entry.step(st, padded, float(ref[k, 0]), 0.0, *(float(x) for x in ref[k]), CHECK_DT)
    written = np.flatnonzero(buf[state.size:] != _SENTINEL)
    if written.size:
        return c.add(name, False, f"init or step writes st[{state.size + int(written[0])}], past the declared "
                     f"state of {state.size} slots ({advice}): declare every slot it uses")
    # as plain Python, one array exact and the other padded: which one is read past its end
    wide_cp = np.concatenate([cp, np.zeros(GUARD)])
    for what, st_size, params, fix in (
            (f"the declared state of {state.size} slots", state.size, wide_cp, "declare every slot it uses"),
            (f"the packed parameters ({cp.size} values)", state.size + GUARD, cp,
             "read cp only at the parameter class's SLOTS")):
        st = np.zeros(st_size)
        try:
            entry.init.py_func(st, params, float(ref[0, 0]))
            for k in range(ref.shape[0]):
                entry.step.py_func(st, params, float(ref[k, 0]), 0.0, *(float(x) for x in ref[k]), CHECK_DT)
        except IndexError as exc:
            return c.add(name, False, f"init or step indexes past {what} ({_error(exc)}; {advice}): {fix}")
        except Exception as exc:  # noqa: BLE001 - the kernels need not run as plain Python
            c.add(name, None, f"writes past the state checked; reads not checked: the kernels do not run as "
                  f"plain Python ({_error(exc)})")
            return True
    return c.add(name, True, f"init and step stay within the {state.size} declared slots and the {cp.size} packed "
          "parameters")


def _closed_loop(c: _Checks, inst) -> None:
    from ..plants.cylinder import PlantParams
    from .single import simulate

    name = "closed loop"
    try:
        res = simulate(PlantParams(), inst, "sine1", CHECK_DURATION)
    except Exception as exc:  # noqa: BLE001
        c.add(name, False, f"simulate fails: {_error(exc)}")
        return
    if res.status != Status.OK:
        c.add(name, False, f"a {CHECK_DURATION:g} s run on the nominal plant (sine1) stopped: {res.message}")
        return
    logged = res.logged if res.logged is not None else np.zeros((1, 0))
    if not (np.all(np.isfinite(res.u)) and np.all(np.isfinite(logged))):
        c.add(name, False, "u or the logged state is not finite along the nominal run")
        return
    c.add(name, True, f"{CHECK_DURATION:g} s on the nominal plant (sine1): ok, max |e| = "
          f"{float(np.max(np.abs(res.error))):.3g} m")
