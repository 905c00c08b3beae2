"""Figures of the studies across cylinders: FOFA's observer bound on held-out cylinders."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import NullLocator

from .style import _CYCLE, _tex_number, new_figure, save_figure

__all__ = ["plot_observer_scaling"]


def plot_observer_scaling(sets: dict, path=None, *, bar: float, title: str | None = None) -> Figure:
    """Final-window error against each cylinder's hydraulic natural frequency, before and after a
    change of a ``for_plant`` rule (the observer-scaling study), one panel per set of runs (two
    panels a row).

    Parameters
    ----------
    sets : dict
        Panel title -> {rule label -> {"f_h": [Hz], "error": [m] or None where the run stopped}},
        the rule before first; a run that stopped is drawn at the top edge.
    path : str or Path, optional
        Where to write the PNG.
    bar : float
        The accuracy bar [m], drawn as a dashed line.
    title : str, optional
    """
    if not sets:
        raise ValueError("sets is empty")
    ncols = min(2, len(sets))
    nrows = -(-len(sets) // ncols)
    fig, axes = new_figure(nrows, ncols, path=path, figsize=(5.2 * ncols + 0.4, 3.6 * nrows + 0.8), sharey="row",
                           squeeze=False)
    styles = (("o", "none", _CYCLE[0]), ("x", None, _CYCLE[1]))
    top = max((e for rules in sets.values() for r in rules.values() for e in r["error"] if e is not None),
              default=bar)
    edge = top * 4.0
    for j, (name, rules) in enumerate(sets.items()):
        ax = axes[j // ncols, j % ncols]
        for k, (label, r) in enumerate(rules.items()):
            marker, face, c = styles[k % len(styles)]
            f_h = np.asarray(r["f_h"], dtype=float)
            err = np.array([np.nan if e is None else e for e in r["error"]], dtype=float)
            ax.semilogy(f_h, err, ls="none", marker=marker, ms=4, color=c, mfc=face or c, alpha=0.8, label=label)
            stopped = ~np.isfinite(err)
            if stopped.any():
                ax.semilogy(f_h[stopped], np.full(stopped.sum(), edge), ls="none", marker="^", ms=5, color=c)
        ax.axhline(bar, color="0.3", ls="--", lw=1.0)
        ax.set_xscale("log")
        lo, hi = float(np.min(f_h)), float(np.max(f_h))
        ticks = [t for t in (1, 2, 3, 5, 10, 20, 30, 50, 100) if lo / 1.3 <= t <= hi * 1.3]
        ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
        ax.xaxis.set_minor_locator(NullLocator())
        ax.set_title(name, fontsize=10)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="upper center", ncol=2, frameon=False)
        ax.set_xlabel("hydraulic natural frequency $f_h$ [Hz]")
        if j % ncols == 0:
            ax.set_ylabel("final-window max |e| [m]")
    panels = list(sets.values())
    for i in range(nrows):  # each row shares its y-axis; headroom puts the legend above the stopped runs
        low = min((e for rules in panels[i * ncols:(i + 1) * ncols] for r in rules.values() for e in r["error"]
                   if e is not None and e > 0), default=bar)
        axes[i, 0].set_ylim(min(low, bar) / 3.0, edge * 60.0)
    for j in range(len(sets), nrows * ncols):
        axes[j // ncols, j % ncols].set_visible(False)
    handles = [Line2D([], [], color="0.3", ls="--"), Line2D([], [], ls="none", marker="^", color="0.3")]
    fig.legend(handles, [f"bar {_tex_number(bar)} m", "stopped (drawn at the top)"], loc="outside lower center",
               fontsize=8, ncol=2)
    fig.suptitle(title or "the observers' rules across cylinders")
    return save_figure(fig, path)
