"""What every figure of :mod:`hydroservo.plotting` shares: the figure factory and the PNG writer,
the controllers' colours, and the helpers that thin, wrap and mark what is drawn.
"""

from __future__ import annotations

import re
import struct
import sys
import textwrap
import zlib
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_hex
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import NullLocator
from matplotlib.layout_engine import ConstrainedLayoutEngine
from matplotlib.transforms import blended_transform_factory
from scipy.ndimage import maximum_filter1d

from .. import registry

__all__ = ["CONTROLLER_COLORS", "DPI", "PNG_COMPRESSION", "LAYOUT_PADS", "new_figure", "save_figure", "write_png"]


#: Resolution of every figure [dots per inch].
DPI = 120


class _RegistryColors(Mapping):
    """Display name -> colour of every registered controller, read from :mod:`hydroservo.registry`
    at each look-up (so a controller registered later has its colour too)."""

    def _table(self) -> dict:
        return {e.display: e.color for e in registry.controllers().values()}

    def __getitem__(self, key):
        return self._table()[key]

    def __iter__(self):
        return iter(self._table())

    def __len__(self) -> int:
        return len(self._table())


#: One colour per controller (the registry's), shared by every figure.
CONTROLLER_COLORS = _RegistryColors()
_CYCLE = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink",
          "tab:gray", "tab:olive", "tab:cyan"]


# --------------------------------------------------------------------------- helpers


#: zlib level of the PNGs written by :func:`save_figure` (1: fast; the images are flat colour).
PNG_COMPRESSION = 1


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def write_png(path, rgba: np.ndarray, dpi: float) -> None:
    """Write the 8-bit image ``rgba`` (rows × columns × 4) as a PNG at ``path``, its resolution
    ``dpi`` recorded: RGB where every pixel is opaque, else RGBA.

    Lossless, as Pillow's writer, in half its time: Pillow tries the five PNG row filters on
    every row to keep the best, which on a figure's flat colour buys a tenth in size for most
    of the encoding time; here every row is stored unfiltered (filter type 0) and zlib-compressed
    at :data:`PNG_COMPRESSION`.
    """
    rgba = np.asarray(rgba, dtype=np.uint8)
    height, width = rgba.shape[:2]
    pixels = rgba[..., :3] if (rgba[..., 3] == 255).all() else rgba
    rows = np.zeros((height, 1 + width * pixels.shape[2]), dtype=np.uint8)  # column 0: filter type 0
    rows[:, 1:] = pixels.reshape(height, -1)
    color_type = 2 if pixels.shape[2] == 3 else 6
    per_metre = int(dpi / 0.0254 + 0.5)
    png = b"".join([
        b"\x89PNG\r\n\x1a\n",
        _png_chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, color_type, 0, 0, 0)),
        _png_chunk(b"pHYs", struct.pack(">IIB", per_metre, per_metre, 1)),
        _png_chunk(b"IDAT", zlib.compress(rows.tobytes(), PNG_COMPRESSION)),
        _png_chunk(b"IEND", b""),
    ])
    Path(path).write_bytes(png)


#: Padding of the constrained layout every figure uses [inch] (around each axes) and
#: [fraction of the figure] (between axes).
LAYOUT_PADS = dict(w_pad=0.06, h_pad=0.06, wspace=0.03, hspace=0.03)


def _pyplot():
    """:mod:`matplotlib.pyplot` if the caller has imported it, else None (this package never does)."""
    return sys.modules.get("matplotlib.pyplot")


def new_figure(nrows: int = 1, ncols: int = 1, *, path=None, figsize=(8.0, 5.0), sharex=False, sharey=False,
               squeeze=True, width_ratios=None):
    """A figure laid out by matplotlib's constrained layout, and its axes (as ``Figure.subplots``).

    Where the figure is made:

    * ``path`` given (the figure is written to a file, as the report and the CLI do): a bare
      :class:`~matplotlib.figure.Figure` on an Agg canvas, known to no one else, freed with its
      last reference.
    * ``path`` None and :mod:`matplotlib.pyplot` already imported by the caller: through
      ``pyplot.figure``, so that it is pyplot's current figure: ``plt.savefig``, ``plt.show``
      and a notebook's inline display see it, and ``plt.close`` frees it.
    * otherwise, a bare Figure as in the first case.

    Either way the figure's own ``fig.savefig`` works and draws the same picture.
    """
    engine = ConstrainedLayoutEngine(**LAYOUT_PADS)
    plt = _pyplot() if path is None else None
    if plt is not None:
        fig = plt.figure(figsize=figsize, dpi=DPI, layout=engine)
    else:
        fig = Figure(figsize=figsize, dpi=DPI, layout=engine)
        FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, sharex=sharex, sharey=sharey, squeeze=squeeze, width_ratios=width_ratios)
    return fig, axes


#: A log axis spanning more decades than this shows no minor ticks (nor minor grid lines): at that
#: span they are a dense hatch between the decades, and each one is a tick object with its label
#: for the layout engine to measure (a quarter of the drawing time of a figure of log axes).
MINOR_TICK_DECADES = 3.0


def _lighten_ticks(fig: Figure) -> None:
    """Minor ticks off on the log axes of ``fig`` that span more than :data:`MINOR_TICK_DECADES`."""
    for ax in fig.axes:
        for axis, lim in ((ax.xaxis, ax.get_xlim), (ax.yaxis, ax.get_ylim)):
            if axis.get_scale() != "log":
                continue
            lo, hi = sorted(lim())
            if lo > 0.0 and np.log10(hi / lo) > MINOR_TICK_DECADES:
                axis.set_minor_locator(NullLocator())


def save_figure(fig: Figure, path) -> Figure:
    """Write ``fig`` as a PNG at ``path`` (nothing if None) with one draw of its Agg canvas
    (a figure on another canvas is written by ``fig.savefig``); returns ``fig``. Log axes of many
    decades lose their minor ticks first (:func:`_lighten_ticks`)."""
    if path is not None:
        _lighten_ticks(fig)
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(fig.canvas, FigureCanvasAgg):
            fig.canvas.draw()
            write_png(path, np.asarray(fig.canvas.buffer_rgba()), fig.dpi)
        else:
            fig.savefig(path, format="png", dpi=fig.dpi)
    return fig


def _name(result) -> str:
    return getattr(result.controller, "name", type(result.controller).__name__)


def _ref_name(result) -> str:
    return getattr(result.reference, "name", "reference")


def _color(key: str, index: int) -> str:
    """The registry colour of the controller ``key`` names (its display name, or a label that
    starts with it), else the ``index``-th colour of the cycle."""
    colors = dict(CONTROLLER_COLORS)
    if key in colors:
        return colors[key]
    for name in sorted(colors, key=len, reverse=True):
        if key.upper().startswith(name.upper()):
            return colors[name]
    return _CYCLE[index % len(_CYCLE)]


def _distinct_colors(keys) -> dict:
    """key -> colour for runs drawn together: each key's :func:`_color`, except that a key whose
    colour an earlier key has already taken (a second run of one controller) gets the first
    colour of the cycle that no earlier key and no registered controller has."""
    reserved = {to_hex(c) for c in dict(CONTROLLER_COLORS).values()}
    out, used = {}, set()
    for i, key in enumerate(keys):
        c = _color(key, i)
        if to_hex(c) in used:
            free = [x for x in _CYCLE if to_hex(x) not in used]
            c = next((x for x in free if to_hex(x) not in reserved), free[0] if free else _CYCLE[i % len(_CYCLE)])
        used.add(to_hex(c))
        out[key] = c
    return out


def _default_title(result, what: str) -> str:
    return f"{_name(result)} on {_ref_name(result)}: {what}"


def _stopped(result) -> bool:
    return result.status != "ok"


def _xlim(result) -> tuple[float, float]:
    """Full duration, or a window around the stop when the run ended in its first half."""
    if _stopped(result) and result.t_stop < 0.5 * result.duration:
        return 0.0, max(1.25 * result.t_stop, 20 * result.dt)
    return 0.0, result.duration


def _mark_stop(ax, result, color="tab:red", prefix: str = "", text: bool = True, slot: int = 0,
               xmax: float | None = None) -> None:
    """Vertical line at ``t_stop`` and the run's message (for a run that stopped early).

    The message is written to the right of the line, or to its left when the line is in the
    right part of an axis that ends at ``xmax``.
    """
    if not _stopped(result) or (xmax is not None and result.t_stop > xmax):
        return
    ax.axvline(result.t_stop, color=color, ls="-.", lw=1.2)
    if text:
        msg = _wrap(f"{prefix}{result.message}", 48)
        trans = blended_transform_factory(ax.transData, ax.transAxes)
        right = xmax is not None and result.t_stop > 0.55 * xmax
        ax.text(result.t_stop, 0.96 - 0.3 * slot, msg, transform=trans, fontsize=6.5, va="top",
                ha="right" if right else "left", color=color,
                bbox=dict(boxstyle="round,pad=0.25", fc="white", ec=color, alpha=0.85))


#: Phrases that must not be split over lines: "t = 0.3440 s", "x = 3", "0.5 ms".
_UNBREAKABLE = re.compile(r"\S+ = \S+(?: (?:s|ms|µs|m|V|Pa|rad/s)\b)?|\d\S* (?:s|ms|µs|m|V|Pa|rad/s)\b")
_GLUE = "\x00"


def _wrap(text: str, width: int) -> str:
    """``textwrap.fill`` that keeps each :data:`_UNBREAKABLE` phrase on one line.

    Only spaces become line breaks, so ``_wrap(s, w).replace("\\n", " ") == s`` for a text
    with single spaces.
    """
    glued = _UNBREAKABLE.sub(lambda m: m.group(0).replace(" ", _GLUE), text)
    return textwrap.fill(glued, width, break_long_words=False, break_on_hyphens=False).replace(_GLUE, " ")


def _tex_number(value: float, digits: int = 2) -> str:
    """``value`` in mathtext: ``0``, ``$10^{-6}$``, ``$2.1\\times10^{-5}$``, or plain for 0.01 to 1e4."""
    if value == 0 or not np.isfinite(value):
        return f"{value:g}"
    if 1e-2 <= abs(value) < 1e4:
        return f"{value:.{digits + 2}g}"
    exp = int(np.floor(np.log10(abs(value))))
    mant = float(f"{value / 10.0 ** exp:.{digits}g}")
    if abs(mant) >= 10:
        mant, exp = mant / 10, exp + 1
    head = "" if mant == 1 else ("-" if mant == -1 else f"{mant:g}\\times")
    return f"${head}10^{{{exp}}}$"


def _thin(t: np.ndarray, y: np.ndarray, window: tuple | None = None, bins: int = 2000):
    """Samples to draw: within ``window`` (t0, t1) if given, and, when there are more than
    4·bins of them, the minimum and maximum of each of ``bins`` equal chunks in time order.
    At figure resolution this draws the same picture as every sample, much faster."""
    t, y = np.asarray(t), np.asarray(y)
    if window is not None:
        i0 = max(int(np.searchsorted(t, window[0], side="left")) - 1, 0)
        i1 = min(int(np.searchsorted(t, window[1], side="right")) + 1, t.size)
        t, y = t[i0:i1], y[i0:i1]
    n = t.size
    if n <= 4 * bins:
        return t, y
    k = n // bins
    m = k * bins
    blocks = y[:m].reshape(bins, k)
    finite = np.where(np.isfinite(blocks), blocks, np.nan)
    with np.errstate(invalid="ignore"):
        lo = np.argmin(np.where(np.isnan(finite), np.inf, finite), axis=1)
        hi = np.argmax(np.where(np.isnan(finite), -np.inf, finite), axis=1)
    base = np.arange(bins) * k
    idx = np.sort(np.concatenate([np.stack([base + lo, base + hi], axis=1).ravel(), np.arange(m, n)]))
    return t[idx], y[idx]


def _pos(y: np.ndarray) -> np.ndarray:
    """Zeros to NaN, for a log axis."""
    return np.where(y > 0, y, np.nan)


def _envelope(values: np.ndarray, dt: float, window: float) -> np.ndarray:
    """Running maximum of ``values`` over ``window`` seconds (centred)."""
    n = max(1, int(round(window / dt)))
    if values.size == 0:
        return values
    return maximum_filter1d(values, size=min(n, values.size), mode="nearest")


def _positive_floor(values, default=1e-12) -> float:
    """The smallest finite positive value of ``values`` (an array or a list of numbers), else
    ``default``."""
    v = np.asarray(values, dtype=float).ravel()
    v = v[np.isfinite(v) & (v > 0)]
    return float(v.min()) if v.size else default


def _sci(ax, axis="y") -> None:
    ax.ticklabel_format(axis=axis, style="sci", scilimits=(-3, 4), useMathText=True)


def _auto_log(e: np.ndarray) -> bool:
    """Log |e| when the early error dwarfs the late one (orders of magnitude apart)."""
    if e.size < 8:
        return False
    a = np.abs(e)
    late = a[int(0.75 * a.size):]
    late_max = float(late.max()) if late.size else 0.0
    return late_max > 0 and float(a.max()) / late_max > 30.0


# --------------------------------------------------------------------------- outcomes of runs

#: Marker of a run's outcome in the study figures (open, except "ok").
_STATUS_MARKERS = {"ok": "o", "at_floor": "s", "theta1_nonpositive": "x", "pressure_limit": "v", "nonfinite": "P",
                   "position_limit": "D", "lost_tracking": "<"}
_STATUS_WORDS = {"ok": "completed", "at_floor": r"completed, $\hat\theta_1$ at its lower bound",
                 "theta1_nonpositive": r"stopped: $\hat\theta_1 \to 0$", "pressure_limit": r"stopped: $|P_L| \to P_s$",
                 "nonfinite": "stopped: non-finite", "position_limit": "stopped: diverged",
                 "lost_tracking": "stopped: lost tracking"}


def _outcome(status: str, at_floor=False) -> str:
    """Key of :data:`_STATUS_MARKERS`: the status, or ``"at_floor"`` for a completed run whose
    θ̂1 reached its lower bound."""
    return "at_floor" if status == "ok" and at_floor else status


#: Height of the markers of runs without a value, as a share of the axes' height.
_TOP_EDGE = 0.95


def _outcome_marker(ax, x, y, outcome: str, color) -> bool:
    """One point with the marker of ``outcome``: filled for a clean completion, open otherwise.
    A point without a value (``y`` NaN: a run that stopped before the final window) is drawn at
    the top edge of the axes, at its ``x``; returns whether it was (see :func:`_headroom`)."""
    style = dict(color=color) if outcome == "ok" else dict(color=color, mfc="none")
    edge = not np.isfinite(y)
    if edge:
        style.update(transform=blended_transform_factory(ax.transData, ax.transAxes), clip_on=False)
        y = _TOP_EDGE
    ax.plot(x, y, _STATUS_MARKERS.get(outcome, "*"), ms=5 if outcome == "ok" else 7, mew=1.4, **style)
    return edge


def _headroom(axes, share: float = 0.86) -> None:
    """Raise the top of the log y-axis that ``axes`` share so that the data fill its lower
    ``share``, and shade the band above them, where :func:`_outcome_marker` draws the runs
    without a value (so that none is read as an error of that size)."""
    lo, hi = axes[0].get_ylim()
    if not 0 < lo < hi:
        return
    axes[0].set_ylim(lo, lo * (hi / lo) ** (1.0 / share))
    for ax in axes:
        band = blended_transform_factory(ax.transAxes, ax.transAxes)
        ax.fill_between([0.0, 1.0], share + 0.02, 1.0, transform=band, color="0.9", lw=0, zorder=0)
        ax.text(0.02, 0.985, "stopped before the final window: no value", transform=band, fontsize=6.5,
                va="top", ha="left", color="0.35")


def _outcome_legend(outcomes) -> tuple[list, list]:
    """Legend handles and labels of the outcomes seen, in a fixed order."""
    order = [o for o in _STATUS_MARKERS if o in outcomes] + sorted(set(outcomes) - set(_STATUS_MARKERS))
    handles = [Line2D([], [], color="k", ls="", marker=_STATUS_MARKERS.get(o, "*"), mfc="k" if o == "ok" else "none")
               for o in order]
    return handles, [_STATUS_WORDS.get(o, o) for o in order]
