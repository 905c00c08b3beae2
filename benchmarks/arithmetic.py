"""What ``arithmetic="fast"`` changes in results: the metrics of each built-in controller on the
paper's plant and references, computed exact and fast, and how far apart they are.

Run: ``PYTHONPATH=src python3 benchmarks/arithmetic.py``

It prints a Markdown table (docs/performance.md, "Fast arithmetic", quotes it): for each
controller and reference, the status of both runs, max |e| and rms e of the exact run and the
fast run's relative difference from them (fast / exact − 1), and the largest difference of the position y over the
run. The speed of the two is measured by ``benchmarks/run.py`` (its per-sample table).
"""

from __future__ import annotations

import argparse

import numpy as np

import hydroservo as hs
from hydroservo import registry

REFERENCES = ("sine1", "sine2", "p2p")


def rows() -> list[dict]:
    plant = hs.PlantParams()
    out = []
    for name, entry in registry.controllers().items():
        if not entry.builtin:
            continue
        ctrl = entry.make()
        for ref in REFERENCES:
            exact, fast = (hs.simulate(plant, ctrl, ref, arithmetic=a) for a in ("exact", "fast"))
            e, f = exact.metrics(), fast.metrics()
            n = min(len(exact.y_meas), len(fast.y_meas))
            out.append({"controller": entry.display, "reference": ref,
                        "status": (str(exact.status), str(fast.status)),
                        "max_abs_error": e["max_abs_error"], "rms_error": e["rms_error"],
                        "d_max": f["max_abs_error"] / e["max_abs_error"] - 1.0,
                        "d_rms": f["rms_error"] / e["rms_error"] - 1.0,
                        "max_dy": float(np.max(np.abs(exact.y_meas[:n] - fast.y_meas[:n])))})
    return out


def table(rs: list[dict]) -> str:
    lines = ["| controller | reference | status (exact, fast) | max \\|e\\| exact [m] | fast / exact − 1 | "
             "rms e exact [m] | fast / exact − 1 | max \\|Δy\\| [m] |", "|---|---|---|---|---|---|---|---|"]
    for r in rs:
        st = r["status"][0] if r["status"][0] == r["status"][1] else " / ".join(r["status"])
        lines.append(f"| {r['controller']} | {r['reference']} | {st} | {r['max_abs_error']:.3e} | {r['d_max']:+.2e} | "
                     f"{r['rms_error']:.3e} | {r['d_rms']:+.2e} | {r['max_dy']:.1e} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args(argv)
    print(table(rows()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
