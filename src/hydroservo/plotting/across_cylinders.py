"""Figures of the studies across cylinders: FOFA's observer bound on held-out cylinders."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import NullLocator

from .style import _CYCLE, _tex_number, new_figure, save_figure

__all__ = ["plot_observer_scaling"]


def plot_observer_scaling(sets: dict, path=None, *, bar: float, title: str | None = None) -> Figure:
    """FOFA's final-window error against each cylinder's hydraulic natural frequency, before and after
    a change of ``for_plant``'s rule (the observer-scaling study), one panel per set of runs.

    Parameters
    ----------
    sets : dict
        Panel title -> {rule label -> {"f_h": [Hz], "error": [m] or None where the run stopped}},
        the runs of each rule in the same order; a run that stopped is drawn at the top edge.
    path : str or Path, optional
        Where to write the PNG.
    bar : float
        The accuracy bar [m], drawn as a dashed line.
    title : str, optional
    """
    if not sets:
        raise ValueError("sets is empty")
    fig, axes = new_figure(1, len(sets), path=path, figsize=(4.6 * len(sets) + 0.6, 4.2), sharey=True, squeeze=False)
    markers = ("o", "x", "s", "+")
    labels: list = []
    top = max((e for rules in sets.values() for r in rules.values() for e in r["error"] if e is not None),
              default=bar)
    edge = top * 4.0
    for j, (name, rules) in enumerate(sets.items()):
        ax = axes[0, j]
        for k, (label, r) in enumerate(rules.items()):
            if label not in labels:
                labels.append(label)
            f_h = np.asarray(r["f_h"], dtype=float)
            err = np.array([np.nan if e is None else e for e in r["error"]], dtype=float)
            c = _CYCLE[labels.index(label) % len(_CYCLE)]
            m = markers[labels.index(label) % len(markers)]
            ax.semilogy(f_h, np.where(np.isfinite(err), err, np.nan), ls="none", marker=m, ms=4, color=c,
                        mfc="none" if m in ("o", "s") else c, alpha=0.8)
            stopped = ~np.isfinite(err)
            if stopped.any():
                ax.semilogy(f_h[stopped], np.full(stopped.sum(), edge), ls="none", marker="^", ms=5, color=c)
        ax.axhline(bar, color="0.3", ls="--", lw=1.0)
        ax.set_xscale("log")
        lo, hi = float(np.min(f_h)), float(np.max(f_h))
        ticks = [t for t in (1, 2, 3, 5, 10, 20, 30, 50, 100) if lo / 1.3 <= t <= hi * 1.3]
        ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
        ax.xaxis.set_minor_locator(NullLocator())
        ax.set_xlabel("hydraulic natural frequency $f_h$ [Hz]")
        ax.set_title(name, fontsize=10)
        ax.grid(alpha=0.3, which="both")
    axes[0, 0].set_ylabel("final-window max |e| [m]")
    handles = [Line2D([], [], ls="none", marker=markers[i % len(markers)], color=_CYCLE[i % len(_CYCLE)],
                      mfc="none" if markers[i % len(markers)] in ("o", "s") else _CYCLE[i % len(_CYCLE)])
               for i in range(len(labels))]
    handles.append(Line2D([], [], color="0.3", ls="--"))
    more = [f"bar {_tex_number(bar)} m"]
    handles.append(Line2D([], [], ls="none", marker="^", color="0.3"))
    more.append("stopped (drawn at the top)")
    fig.legend(handles, labels + more, loc="outside lower center", fontsize=8, ncol=len(labels) + 2)
    fig.suptitle(title or "FOFA's observer bound across cylinders")
    return save_figure(fig, path)
