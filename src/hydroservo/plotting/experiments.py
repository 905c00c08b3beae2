"""Figures of the experiments beyond the paper: the robustness envelope (factors, outcome map), the
fair-baselines envelope and the tuners' convergence.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from .style import (
    _CYCLE, new_figure, save_figure, _color, _tex_number,
)

__all__ = [
    "plot_robustness_factors", "plot_robustness_status", "plot_fairness_envelope",
    "plot_tuning_convergence",
]


def plot_robustness_factors(designs, path=None, *, bar: float, title: str | None = None) -> Figure:
    """Robustness study: for each design, the worst final-window error over the cases at each
    envelope factor taken alone to an extreme (log bars; a stopped run is a hatched bar to the top).

    Parameters
    ----------
    designs : dict
        design name -> {factor label: worst steady max |e| [m], ``inf`` where a run stopped, NaN
        where no point of that factor is feasible for its plant (no bar, marked "infeasible")};
        every design with the same factor labels, in the order drawn.
    bar : float
        The bar on the steady error [m], drawn dashed.
    path : str or Path, optional
    title : str, optional
    """
    designs = dict(designs)
    if not designs:
        raise ValueError("designs is empty")
    keys = list(next(iter(designs.values())))
    fig, ax = new_figure(path=path, figsize=(11.0, 5.6))
    width = 0.8 / len(designs)
    finite = [v for d in designs.values() for v in d.values() if np.isfinite(v) and v > 0]
    top = 10 ** np.ceil(np.log10(max(finite + [bar]) * 3))
    for j, (name, vals) in enumerate(designs.items()):
        xs = np.arange(len(keys)) + (j - (len(designs) - 1) / 2) * width
        v = np.array([vals[k] for k in keys], dtype=float)
        apart = np.isnan(v)  # no feasible point: nothing to blame the design for
        bars = ax.bar(xs, np.where(apart, np.nan, np.where(np.isfinite(v), v, top)), width, label=name,
                      color=_CYCLE[j % len(_CYCLE)], log=True)
        for b, x in zip(bars, v):
            if np.isinf(x):
                b.set_hatch("//")
                b.set_edgecolor("k")
        for x in xs[apart]:
            ax.text(x, bar, "infeasible", rotation=90, ha="center", va="bottom", fontsize=6, color="0.4")
    ax.axhline(bar, color="k", ls="--", lw=1, label=f"bar {_tex_number(bar, 1)} m")
    ax.set_ylim(top=top * 1.5)
    ax.set_xticks(np.arange(len(keys)), [k.replace("_", " ") for k in keys], rotation=60, ha="right", fontsize=8)
    ax.set_xlabel("factor at an extreme, the others nominal [× nominal, or its value in SI units]")
    ax.set_ylabel("worst steady max |e| over the cases [m]")
    ax.grid(alpha=0.3, axis="y", which="major")
    ax.plot([], [], " ", label="hatched, to the top: a run stopped")
    fig.legend(loc="outside lower center", fontsize=8, ncol=3)
    fig.suptitle(title or "FOFA designs, one envelope factor at a time at its extremes")
    return save_figure(fig, path)


def plot_robustness_status(designs, cases, path=None, *, title: str | None = None) -> Figure:
    """Robustness study: the outcome of every design at every envelope point, points grouped by
    case (red: stopped, yellow: above the bar, green: meets it, grey: infeasible for its plant,
    kept apart).

    Parameters
    ----------
    designs : dict
        design name -> sequence of outcomes per point, each 0 (stopped), 1 (above the bar),
        2 (meets it) or 3 (infeasible: its reference asks more than its plant has); every design
        on the same points.
    cases : sequence of str
        The case of each point (points of one case are drawn together, in their order).
    path : str or Path, optional
    title : str, optional
    """
    from matplotlib.colors import ListedColormap

    designs = dict(designs)
    cases = list(cases)
    if not designs or not cases:
        raise ValueError("designs and cases must not be empty")
    order = sorted(range(len(cases)), key=lambda i: (list(dict.fromkeys(cases)).index(cases[i]), i))
    grid = np.array([[list(v)[i] for i in order] for v in designs.values()], dtype=float)
    fig, ax = new_figure(path=path, figsize=(12.0, 1.6 + 0.45 * len(designs)))
    ax.imshow(grid, aspect="auto", cmap=ListedColormap(["tab:red", "gold", "tab:green", "0.75"]), vmin=0, vmax=3,
              interpolation="nearest")
    ax.set_yticks(range(len(designs)), list(designs), fontsize=7)
    sorted_cases = [cases[i] for i in order]
    start = 0
    for case in dict.fromkeys(sorted_cases):
        n = sorted_cases.count(case)
        ax.axvline(start - 0.5, color="k", lw=1.5)
        ax.text(start + n / 2 - 0.5, -0.6, f"{case} ({n})", ha="center", va="bottom", fontsize=9)
        start += n
    counts = [f"{int(np.sum(row == 2))} green" for row in grid]
    for y, text in enumerate(counts):
        ax.text(len(cases) - 0.5 + 0.5, y, " " + text, va="center", fontsize=7)
    ax.set_xlabel("envelope point, grouped by case [index within the study]")
    ax.set_ylabel("design [row of the table]")
    grey = ", grey infeasible (kept apart)" if np.any(grid == 3) else ""
    fig.suptitle(title or f"FOFA designs on the envelope: red stopped, yellow above the bar, green meets it{grey}")
    return save_figure(fig, path)


def plot_fairness_envelope(results, n_points: int, path=None, *, title: str | None = None) -> Figure:
    """Fair-baselines study: every controller's final-window error at every point of the ranking
    sample (one column per controller, jittered; a stopped run drawn as an open marker on the top
    row; the bar marks the worst completed run).

    Parameters
    ----------
    results : sequence
        Ranked controller results, each with ``label``, ``values`` (error per point [m], ``inf``
        where the run stopped), ``worst`` [m] and ``source`` ("tuned" or "defaults").
    n_points : int
        Points of the sample (for the title).
    path : str or Path, optional
    title : str, optional
    """
    results = list(results)
    if not results:
        raise ValueError("results is empty")
    fig, ax = new_figure(path=path, figsize=(8.0, 4.6))
    finite = np.concatenate([np.asarray(r.values)[np.isfinite(r.values)] for r in results])
    top = float(finite.max()) * 3 if finite.size else 1.0
    rng = np.random.default_rng(0)  # the jitter only: the same figure every time
    for i, r in enumerate(results):
        v = np.asarray(r.values, dtype=float)
        x = i + rng.uniform(-0.18, 0.18, v.size)
        c = _color(r.label, i)
        done = np.isfinite(v)
        marker = "o" if r.source == "tuned" else "s"
        ax.scatter(x[done], v[done], s=14, color=c, alpha=0.75, marker=marker)
        ax.scatter(x[~done], np.full((~done).sum(), top), s=22, facecolors="none", edgecolors=c, marker="v")
        if np.isfinite(r.worst):
            ax.hlines(r.worst, i - 0.3, i + 0.3, color="k", lw=1.2)
    ax.set_yscale("log")
    ax.set_xticks(range(len(results)), [r.label for r in results], fontsize=8)
    ax.set_xlabel("controller (ranked best first) [-]")
    ax.set_ylabel("steady max |e| (final 5 s) [m]")
    ax.grid(True, axis="y", which="both", alpha=0.3)
    handles = [Line2D([], [], color="k", lw=1.2), Line2D([], [], ls="", marker="v", mfc="none", mec="k")]
    ax.legend(handles, ["worst completed run", "stopped early (drawn on the top row)"], fontsize=8, loc="lower right")
    fig.suptitle(title or f"fair baselines on the envelope sample ({n_points} points)")
    return save_figure(fig, path)


def plot_tuning_convergence(histories: dict, path=None, *, title: str | None = None) -> Figure:
    """Tuning histories: the best objective found against the evaluations spent, per controller.

    Parameters
    ----------
    histories : dict
        controller display name -> sequence of (evaluations, best objective [m], ...).
    path : str or Path, optional
    title : str, optional
    """
    rows = {k: np.array([h[:2] for h in v], dtype=float) for k, v in histories.items() if len(v)}
    if not rows:
        raise ValueError("histories is empty")
    fig, ax = new_figure(path=path, figsize=(7.0, 4.0))
    for i, (name, h) in enumerate(rows.items()):
        ax.semilogy(h[:, 0], h[:, 1], color=_color(name, i), label=name, lw=1.5)
    ax.set_xlabel("objective evaluations [-]")
    ax.set_ylabel("best objective so far [m]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle(title or "tuning convergence")
    return save_figure(fig, path)
