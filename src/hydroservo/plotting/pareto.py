"""The Pareto fronts of the controllers' gains (issue 14, item 5), every controller on the same axes."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from .style import CONTROLLER_COLORS, _CYCLE, new_figure, save_figure

__all__ = ["plot_pareto_fronts"]

_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "<", ">")


def _color(label: str, j: int) -> str:
    try:
        return CONTROLLER_COLORS[label]
    except KeyError:
        return _CYCLE[j % len(_CYCLE)]


def plot_pareto_fronts(fronts, path=None, *, failure_level: float = 1.0, activity_failure: float = 1e6,
                       window: float | None = None, title: str | None = None) -> Figure:
    """Every controller's front: nominal accuracy against the envelope percentile (left) and
    control activity against the same percentile (right), log axes; each knee a large star.

    Parameters
    ----------
    fronts : dict
        label -> {"nominal_error": [m], "envelope_p90": [m], "activity": [V/s], "knee": int}
        (sequences of one value per front point; ``knee`` indexes them).
    failure_level : float
        Error [m] from which a value is a failure's penalty: the band above it is shaded and named.
    activity_failure : float
        Activity [V/s] of a point whose nominal run failed (not drawn on the right; named).
    window : float, optional
        The final window [s] the metrics are taken over (named in the axis labels).
    path : str or Path, optional
    title : str, optional
    """
    fronts = dict(fronts)
    if not fronts:
        raise ValueError("fronts is empty")
    fig, (ax_a, ax_b) = new_figure(1, 2, path=path, figsize=(12.0, 6.0), sharey=True)
    all_y, all_x, all_act, missing = [], [], [], []
    for j, (label, f) in enumerate(fronts.items()):
        x = np.asarray(f["nominal_error"], dtype=float)
        y = np.asarray(f["envelope_p90"], dtype=float)
        act = np.asarray(f["activity"], dtype=float)
        if not (x.shape == y.shape == act.shape) or x.size == 0:
            raise ValueError(f"fronts[{label!r}]: nominal_error, envelope_p90 and activity of one equal, non-zero length")
        knee = int(f["knee"])
        col, mk = _color(label, j), _MARKERS[j % len(_MARKERS)]
        ax_a.scatter(x, y, s=28, color=col, marker=mk, alpha=0.8, edgecolor="none",
                     label=f"{label} ({x.size} front point{'s' if x.size != 1 else ''})")
        ax_a.scatter([x[knee]], [y[knee]], s=260, marker="*", color=col, edgecolor="k", linewidth=1.0, zorder=5)
        drawn = act < activity_failure
        if drawn.any():
            ax_b.scatter(act[drawn], y[drawn], s=28, color=col, marker=mk, alpha=0.8, edgecolor="none")
            all_act += list(act[drawn])
        else:
            missing.append(label)
        if drawn[knee]:
            ax_b.scatter([act[knee]], [y[knee]], s=260, marker="*", color=col, edgecolor="k", linewidth=1.0,
                         zorder=5)
        all_x += list(x)
        all_y += list(y)
    ax_a.scatter([], [], s=200, marker="*", color="w", edgecolor="k", label="knee point")
    lo_y, hi_y = min(all_y), max(max(all_y), failure_level * 2.2)
    for ax in (ax_a, ax_b):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylim(lo_y / 3, hi_y * 1.3)
        ax.axhspan(failure_level, hi_y * 1.3, color="0.85", zorder=0)
        ax.grid(True, which="major", alpha=0.3)
    ax_a.set_xlim(min(all_x) / 3, max(max(all_x), failure_level * 2.2) * 1.3)
    ax_a.axvspan(failure_level, max(max(all_x), failure_level * 2.2) * 1.3, color="0.92", zorder=0)
    ax_a.fill_between([], [], color="0.85", label="over 10 % of the envelope runs fail")
    ax_a.fill_between([], [], color="0.92", label="a nominal run fails")
    if all_act:
        ax_b.set_xlim(min(all_act) / 2, max(all_act) * 2)
    if missing:
        ax_b.text(0.98, 0.03, "not drawn (a nominal run fails, activity undefined): " + ", ".join(missing),
                  transform=ax_b.transAxes, fontsize=8, ha="right", va="bottom")
    w = "the final window" if window is None else f"the final {window:g} s"
    ax_a.set_xlabel(f"nominal accuracy: max |e| over {w}, worst nominal run [m]")
    ax_a.set_ylabel(f"envelope: 90th percentile of max |e| over {w} [m]")
    ax_b.set_xlabel(f"control activity: total variation of u per second, {w[4:]} [V/s]")
    ax_a.set_title("accuracy against robustness", fontsize=10)
    ax_b.set_title("control activity against robustness", fontsize=10)
    fig.legend(*ax_a.get_legend_handles_labels(), loc="outside lower center", fontsize=8, ncol=4)
    fig.suptitle(title or "Pareto fronts of the gains: every controller on the same design set")
    return save_figure(fig, path)
