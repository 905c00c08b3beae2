"""Each published cylinder under FOFA, LOFC and PID given that cylinder's nominal θ: a measurement.

    PYTHONPATH=src python3 examples/cylinders/run_all.py          # prints a Markdown table
    PYTHONPATH=src python3 examples/cylinders/run_all.py --docs   # and writes it into docs/cylinders.md

The controllers' defaults are tuned for the paper's plant (their Ω_θ, θ̂(0), Ps and u_max). Here
each cylinder of examples/cylinders/ (and the paper's plant, for comparison) gets:

* FOFA and LOFC: their default gains with ``theta0 = plant.theta``, Ω_θ = θ ± 50 % (a component
  that is 0 — θ3 of a plant without friction and leakage — gets ±1 in its own unit) and the
  cylinder's ``Ps`` and ``u_max`` (their design knowledge of the plant);
* PID: the default gains divided by the cylinder's no-load velocity gain k_t·√Ps/A relative to
  the paper's (the same loop gain kp·k_t·√Ps/A), and the cylinder's ``u_max``; then multiplied by
  the largest factor of 1, 0.3, 0.1, 0.03, 0.01 whose linearised sampled loop is stable
  (:func:`scaled_pid`; the same loop gain can be unstable on a stiffer cylinder). The factor is
  in the table.

References: stroke-sized sine2, ``hs.Sine(amplitude=stroke/4, omega=0.5π)`` over 20 s, and
point-to-point ``hs.PointToPoint(waypoints=((1, stroke/4), (8, 0)), move_time=2)`` over 15 s, on
the paper's plant too (stroke 1.2 m; a plant without a stroke runs the paper's sine2 and p2p). The
paper's disturbance
d = 2 sin t is on (the simulator's default), noise off. Each row reports the final-5 s max |e|
(``hs.metrics(res)["steady_max_abs_error"]``), its ratio to the reference's amplitude, and the
run's status; the feasibility of each reference on its cylinder is printed first.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import hydroservo as hs
from hydroservo.linear.loop import analyze_pid_loop

sys.path.insert(0, str(Path(__file__).resolve().parent))
from table import cylinders

PAPER = hs.PlantParams()


def velocity_gain(p: hs.PlantParams) -> float:
    """No-load speed per volt k_t·√Ps/A [m/(s·V)]."""
    return p.kt * math.sqrt(p.Ps) / p.A


def bounds(theta) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """θ ± 50 % (±1 where a component is 0)."""
    lo = tuple(t - 0.5 * abs(t) if t != 0.0 else -1.0 for t in theta)
    hi = tuple(t + 0.5 * abs(t) if t != 0.0 else 1.0 for t in theta)
    return lo, hi


#: Factors tried on the loop-gain-scaled PID, largest first (the first whose linearised loop is stable).
PID_FACTORS = (1.0, 0.3, 0.1, 0.03, 0.01)


def scaled_pid(p: hs.PlantParams) -> tuple[hs.PID, float, bool]:
    """The default PID divided by the cylinder's velocity gain relative to the paper's, times the
    largest factor of :data:`PID_FACTORS` for which the linearised sampled loop at rest is stable
    (``hydroservo.linear.loop.analyze_pid_loop``, spectral radius < 1, no delay); returns
    (pid, factor, stable). Where none is stable (an undamped linearisation: B = Ct = 0 leaves no
    s³ term in the loop's characteristic polynomial, whatever the gains) the factor is 1."""
    d = hs.PID()
    scale = velocity_gain(PAPER) / velocity_gain(p)
    for factor in PID_FACTORS:
        g = scale * factor
        pid = hs.PID(kp=d.kp * g, ki=d.ki * g, kd=d.kd * g, tau_d=d.tau_d, u_max=p.u_max)
        if analyze_pid_loop(p, pid, 5e-4).spectral_radius < 1.0:
            return pid, factor, True
    return hs.PID(kp=d.kp * scale, ki=d.ki * scale, kd=d.kd * scale, tau_d=d.tau_d, u_max=p.u_max), 1.0, False


def controllers(p: hs.PlantParams) -> dict:
    lo, hi = bounds(p.theta)
    design = {"theta0": p.theta, "theta_min": lo, "theta_max": hi, "Ps": p.Ps, "u_max": p.u_max}
    pid, factor, stable = scaled_pid(p)
    label = f"PID (×{factor:g}{'' if stable else ', no stable factor'})"
    return {"FOFA": hs.FOFA(**design), "LOFC": hs.LOFC(**design), label: pid}


def references(stroke: float | None) -> dict:
    if stroke is None:
        return {"sine2": hs.reference("sine2"), "p2p": hs.reference("p2p")}
    a = stroke / 4.0
    return {"sine2": hs.Sine(amplitude=a, omega=0.5 * math.pi, name="sine2"),
            "p2p": hs.PointToPoint(waypoints=((1.0, a), (8.0, 0.0)), move_time=2.0, name="p2p")}


def amplitude(ref) -> float:
    return ref.amplitude if isinstance(ref, hs.Sine) else max(abs(w[1]) for w in ref.waypoints)


def run_table(verbose: bool = True) -> str:
    """Run every cylinder under every controller; the Markdown table of the runs."""
    rows = []
    for name, plant, stroke, _ in cylinders():
        refs = references(stroke)
        for rname, ref in refs.items():
            f = hs.feasibility(plant, ref, stroke=stroke, disturbance="paper")
            if verbose:
                print(f"# {name} / {rname}: {f.message}")
        for cname, ctrl in controllers(plant).items():
            for rname, ref in refs.items():
                res = hs.simulate(plant, ctrl, ref)
                m = hs.metrics(res)
                e = m["steady_max_abs_error"]  # None when the run stopped early
                err, rel = ("—", "—") if e is None else (f"{e:.3g}", f"{e / amplitude(ref):.2g}")
                status = str(res.status) if m["completed"] else f"{res.status} at t = {m['t_stop']:.3g} s"
                rows.append((name, f"{plant.hydraulic_natural_frequency / (2 * math.pi):.3g}", cname, rname,
                             f"{amplitude(ref):.3g}", err, rel, status, f"{m['u_saturated_fraction']:.2g}"))
    return ("| cylinder | ω_h [Hz] | controller | reference | amplitude [m] | final-5 s max abs(e) [m] "
            "| / amplitude | status | u saturated (fraction of samples) |\n" + "|" + "---|" * 9 + "\n"
            + "".join("| " + " | ".join(r) + " |\n" for r in rows))


def main() -> None:
    t0 = time.perf_counter()
    table = run_table()
    rows = table.count("\n") - 2
    print()
    print(table, end="")
    print(f"\n{rows} runs in {time.perf_counter() - t0:.0f} s")
    if "--docs" in sys.argv[1:]:
        write_docs(table)


def write_docs(table: str) -> None:
    """Rewrite the run table of docs/cylinders.md."""
    from table import DOC

    start, end = "<!-- cylinders-runs:start -->", "<!-- cylinders-runs:end -->"
    text = DOC.read_text(encoding="utf-8")
    head, rest = text.split(start, 1)
    _, tail = rest.split(end, 1)
    DOC.write_text(f"{head}{start}\n{table}{end}{tail}", encoding="utf-8")


if __name__ == "__main__":
    main()
