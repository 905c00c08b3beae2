"""Tests of the plotting package's own promises (hydroservo.plotting): how figures are made
(pyplot sees a figure only where the caller uses pyplot), the colours of runs compared in one
figure, the stopped runs of the noise study, the Γ scan's default, and the log axes of the
sweep report's maps.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from matplotlib.colors import to_hex
from matplotlib.image import imread

import hydroservo as hs
from hydroservo import plotting
from hydroservo.experiments.scenario import run_scenario

SRC = str(Path(hs.__file__).resolve().parents[1])


def _nonblank(path) -> bool:
    pixels = imread(path)
    return pixels.shape[0] > 100 and float(np.std(pixels[..., :3])) > 0.01


def _python(code: str, *args) -> subprocess.CompletedProcess:
    """``code`` in a fresh interpreter (pyplot imported there does not leak into this one)."""
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code), *map(str, args)], env=env,
                          capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def short_runs():
    return {"FOFA": run_scenario("sine1", "fofa", "default", duration=0.3),
            "FOFA printed": run_scenario("sine1", "fofa", "paper", duration=0.3),
            "PID": run_scenario("sine1", "pid", "default", duration=0.3)}


# --------------------------------------------------------------------------- how figures are made


def test_plt_savefig_after_res_plot_writes_the_figure(tmp_path):
    """A caller who uses pyplot gets pyplot's current figure from res.plot(); the Figure it
    returns saves on its own as well; a figure written to a path is not left with pyplot."""
    proc = _python("""
        import sys
        import matplotlib.pyplot as plt
        from hydroservo.experiments.scenario import run_scenario
        res = run_scenario("sine1", "fofa", "default", duration=0.05)
        fig = res.plot()
        assert plt.gcf() is fig, "res.plot() is not pyplot's current figure"
        plt.savefig(sys.argv[1])
        res.plot("control").savefig(sys.argv[2])
        n = len(plt.get_fignums())
        res.plot(path=sys.argv[3])
        assert len(plt.get_fignums()) == n, "a figure written to a path stayed open in pyplot"
        plt.close("all")
    """, tmp_path / "plt.png", tmp_path / "fig.png", tmp_path / "path.png")
    assert proc.returncode == 0, proc.stderr
    for name in ("plt.png", "fig.png", "path.png"):
        assert _nonblank(tmp_path / name), name


def test_the_package_never_imports_pyplot_and_fig_savefig_works_without_it(tmp_path):
    proc = _python("""
        import sys
        from hydroservo import plotting
        from hydroservo.experiments.scenario import run_scenario
        res = run_scenario("sine1", "fofa", "default", duration=0.05)
        fig = res.plot()
        fig.savefig(sys.argv[1])
        plotting.plot_control({"FOFA": res}, path=sys.argv[2])
        assert "matplotlib.pyplot" not in sys.modules, "the package imported pyplot"
    """, tmp_path / "a.png", tmp_path / "b.png")
    assert proc.returncode == 0, proc.stderr
    assert _nonblank(tmp_path / "a.png") and _nonblank(tmp_path / "b.png")


def test_no_pyplot_no_backend_choice_and_no_private_matplotlib_api_in_the_package():
    """Imports and attribute accesses of the package's code (its docstrings may show pyplot)."""
    root = Path(plotting.__file__).parent
    for path in sorted(root.glob("*.py")):
        text = path.read_text(encoding="utf-8")
        assert len(text.splitlines()) <= 400, path.name
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [f"{node.module}.{a.name}" for a in node.names if node.module]
            else:
                names = []
            for name in names:
                assert name.split(".")[0] != "matplotlib" or not (
                    "pyplot" in name or any(part.startswith("_") for part in name.split("."))), (path.name, name)
            if isinstance(node, ast.Attribute) and not (isinstance(node.value, ast.Name) and node.value.id == "self"):
                assert not (node.attr.startswith("_") and not node.attr.startswith("__")), (path.name, node.attr)
                assert node.attr != "use", (path.name, node.lineno)


# --------------------------------------------------------------------------- the noise study


def _noise_rows(stopped_error):
    """One case, FOFA and PID at σ = 0, 1e-7, 1e-6 m; FOFA stops at 1e-6 m with ``stopped_error``."""
    rows = []
    for label, base in (("FOFA", 1e-7), ("PID", 1e-3)):
        for sigma in (0.0, 1e-7, 1e-6):
            stopped = label == "FOFA" and sigma == 1e-6
            rows.append({"case": "sine1", "noise_std": sigma, "study_label": label,
                         "metrics": {"steady_max_abs_error": stopped_error if stopped else base * (1 + sigma / 1e-7),
                                     "status": "pressure_limit" if stopped else "ok",
                                     "t_stop": 0.4 if stopped else 1.0}})
    return rows


def _open_markers(ax, marker: str) -> list:
    return [ln for ln in ax.get_lines() if ln.get_marker() == marker and ln.get_markerfacecolor() == "none"]


@pytest.mark.parametrize("stopped_error", [float("nan"), None, 3e-6])
def test_noise_study_draws_a_marker_for_a_stopped_run(tmp_path, stopped_error):
    fig = plotting.plot_noise_study(_noise_rows(stopped_error), path=tmp_path / "noise.png")
    (ax,) = fig.axes
    (marker,) = _open_markers(ax, "v")  # the stopped run, open, with its status's marker
    assert to_hex(marker.get_color()) == to_hex(plotting.CONTROLLER_COLORS["FOFA"])
    x, y = marker.get_xdata()[0], marker.get_ydata()[0]
    assert x == 1e-6
    if stopped_error is None or not np.isfinite(stopped_error):  # no value: at the top edge of the panel
        box = ax.get_window_extent()
        px, py = marker.get_transform().transform((x, y))
        assert box.x0 < px < box.x1 and 0.9 < (py - box.y0) / box.height <= 1.0
    else:  # at the error it had
        assert y == stopped_error
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any(s.startswith("stopped") for s in labels)
    assert _nonblank(tmp_path / "noise.png")


# --------------------------------------------------------------------------- the Γ scan's default


def _gamma_rows():
    return [dict(scale=10.0 ** -k, case="sine1", noise_std=0.0, status="ok" if k else "theta1_nonpositive",
                 t_stop=0.3 if k == 0 else 1.0, steady_max_abs_error=1e-6 * (k + 1)) for k in range(7)]


def _marked(fig) -> dict:
    """label -> x of each labelled vertical line of the Γ-scan figure (the top row's texts)."""
    return {t.get_text().strip(): t.get_position()[0] for ax in fig.axes for t in ax.texts
            if t.get_text().startswith(" ")}


def _legend_texts(fig) -> list[str]:
    return [t.get_text() for leg in fig.legends for t in leg.get_texts()]


def test_gamma_scan_labels_the_default_where_it_is_on_the_scan():
    fig = plotting.plot_gamma_scan(_gamma_rows(), default_scale=1e-2, marks={"preset": 1e-4})
    assert _marked(fig) == {"project default": 1e-2, "preset": 1e-4}
    assert not any("not on the scan" in s for s in _legend_texts(fig))


@pytest.mark.parametrize("scale", [0.0, 1.6e-9, 10.0])
def test_gamma_scan_does_not_label_a_default_off_the_scan(scale):
    fig = plotting.plot_gamma_scan(_gamma_rows(), default_scale=scale)
    assert _marked(fig) == {}
    vertical = [ln for ax in fig.axes for ln in ax.get_lines()
                if len(ln.get_xdata()) == 2 and ln.get_xdata()[0] == ln.get_xdata()[1]]
    assert not vertical
    assert all(1e-7 < ax.get_xlim()[0] and ax.get_xlim()[1] < 5.0 for ax in fig.axes)  # not widened to it
    (note,) = [s for s in _legend_texts(fig) if "not on the scan" in s]
    assert note.startswith("project default: Γ = ") and ("= 0," in note if scale == 0 else "= printed ×" in note)


def test_the_report_labels_the_actual_default_gamma_of_each_controller():
    from hydroservo import registry
    from hydroservo.report.figures import _default_gamma_scale

    for ctrl in ("fofa", "lofc"):
        entry = registry.controller_entry(ctrl)
        default, printed = entry.make("default").gamma, entry.make("paper").gamma
        scale = _default_gamma_scale(ctrl)
        assert np.allclose(np.asarray(printed) * scale, default, rtol=1e-9, atol=0)
    assert _default_gamma_scale("fofa") == 0.0  # FOFA's default adapts by the composite law


# --------------------------------------------------------------------------- colours of compared runs


def _curve_colors(ax) -> list[str]:
    """Colours of the data curves of an axes (lines with more than two points), in drawing order."""
    return [to_hex(ln.get_color()) for ln in ax.get_lines() if len(ln.get_xdata()) > 2]


def test_two_runs_of_one_controller_get_two_colours(short_runs):
    runs = {"FOFA": short_runs["FOFA"], "FOFA printed": short_runs["FOFA printed"], "PID": short_runs["PID"]}
    fofa, pid = (to_hex(plotting.CONTROLLER_COLORS[k]) for k in ("FOFA", "PID"))
    fig = plotting.plot_control(runs)
    ax = fig.axes[0]  # the overview of the row of unsaturated runs
    colors = set(_curve_colors(ax))
    assert fofa in colors and len(colors) == 3 and pid in colors
    legend = {t.get_text().split(" (")[0]: to_hex(h.get_color())
              for t, h in zip(fig.legends[0].get_texts(), fig.legends[0].legend_handles)}
    assert legend["FOFA"] == fofa and legend["PID"] == pid  # the first keeps the registry's colour
    assert legend["FOFA printed"] not in {to_hex(c) for c in plotting.CONTROLLER_COLORS.values()}

    fig = plotting.plot_error_comparison(runs, scale="linear")
    colors = _curve_colors(fig.axes[0])
    assert len(set(colors)) == 3 and colors[0] == fofa and colors[2] == pid


def test_a_lone_run_keeps_its_controller_colour(short_runs):
    fig = plotting.plot_control({"FOFA printed": short_runs["FOFA printed"]})
    assert set(_curve_colors(fig.axes[0])) == {to_hex(plotting.CONTROLLER_COLORS["FOFA"])}


# --------------------------------------------------------------------------- the sweep report's maps


@pytest.fixture(scope="module")
def sweep_rows():
    """Rows of a sweep (no runs: synthetic errors): noise on a grid with 0, kt log-uniform, m uniform."""
    pd = pytest.importorskip("pandas")
    from hydroservo.experiments.sweep import LogUniform, Sweep, Uniform

    sw = Sweep(name="maps", cases=("sine2",), controllers=("fofa", "pid"),
               grid={"simulation.noise_std": [0.0, 1e-7, 1e-6, 1e-5]},
               random={"plant.kt": LogUniform(5e-8, 2e-7), "plant.m": Uniform(28.0, 52.0)}, n=6)
    rng = np.random.default_rng(0)
    rows = []
    for p in range(sw.n_points):
        f = sw.point_factors(p)
        for ctrl in sw.controllers:
            rows.append({"point": p, "case": "sine2", "seed_index": 0, "controller": ctrl, **f,
                         "status": "ok" if rng.random() > 0.2 else "position_limit",
                         "steady_max_abs_error": float(10 ** rng.uniform(-7, -4))})
    df = pd.DataFrame(rows)
    df.attrs.update(sweep_text=sw.text, source="maps.toml")
    return df


def test_sweep_maps_draw_noise_and_log_uniform_factors_on_log_axes(sweep_rows, tmp_path):
    from hydroservo.experiments.sweep import report as sr

    keys = ["simulation.noise_std", "plant.kt", "plant.m"]
    logs = sr.log_factors(sweep_rows, keys)
    assert logs == {"simulation.noise_std", "plant.kt"}
    fig = sr.plot_failure_map(sweep_rows, "simulation.noise_std", "plant.kt", tmp_path / "f.png", log=logs)
    assert all(ax.get_xscale() == "symlog" and ax.get_yscale() == "log" for ax in fig.axes)  # σ = 0 drawn
    fig = sr.plot_failure_map(sweep_rows, "plant.m", "plant.kt", tmp_path / "f2.png", log=logs)
    assert fig.axes[0].get_xscale() == "linear" and fig.axes[0].get_yscale() == "log"
    fig = sr.plot_win_map(sweep_rows, "simulation.noise_std", "plant.kt", tmp_path / "w.png", log=logs)
    (ax,) = [a for a in fig.axes if a.get_title().startswith("winner")]
    assert ax.get_xscale() == "symlog" and ax.get_yscale() == "log"
    xs = sorted({round(float(p.get_x()), 12) for p in ax.patches})
    assert xs[0] == 0.0 and len(xs) > 3  # cells equal on the log scale, from σ = 0 up
    for name in ("f.png", "f2.png", "w.png"):
        assert _nonblank(tmp_path / name)


def test_sweep_report_without_its_sweep_text_still_logs_noise(sweep_rows):
    from hydroservo.experiments.sweep import report as sr

    bare = sweep_rows.copy()
    bare.attrs = {}
    assert sr.log_factors(bare, ["simulation.noise_std", "plant.kt", "plant.m"]) == {"simulation.noise_std"}


# --------------------------------------------------------------------------- thinning long series


@pytest.mark.parametrize("n, bins", [(100_003, 500), (40_000, 2000), (7_999, 2000)])
def test_thinned_line_keeps_the_extremes_of_every_bin(n, bins):
    """:func:`hydroservo.plotting.style._thin`: per bin of samples, the thinned line has the same
    minimum and maximum as the whole one (so at figure resolution it draws the same envelope);
    the samples past the last whole bin, and a series of at most 4·bins samples, are kept as
    they are."""
    from hydroservo.plotting.style import _thin

    rng = np.random.default_rng(n)
    t = np.arange(n) * 1e-3
    y = np.cumsum(rng.standard_normal(n))
    y[n // 3] = np.nan
    tt, yy = _thin(t, y, bins=bins)
    if n <= 4 * bins:
        assert np.array_equal(tt, t) and np.array_equal(yy, y, equal_nan=True)
        return
    assert tt.size <= 2 * bins + n % bins and np.all(np.diff(tt) > 0)
    k = n // bins
    which = np.searchsorted(t, tt)
    assert np.array_equal(y[which], yy, equal_nan=True)
    for b in range(bins):
        whole, kept = y[b * k:(b + 1) * k], yy[(which >= b * k) & (which < (b + 1) * k)]
        assert np.nanmin(whole) == np.nanmin(kept) and np.nanmax(whole) == np.nanmax(kept)
    assert np.array_equal(which[which >= bins * k], np.arange(bins * k, n))


# --------------------------------------------------------------------------- the PNG writer


@pytest.mark.parametrize("alpha", [255, None])
def test_write_png_is_lossless_and_records_the_resolution(tmp_path, alpha):
    """:func:`hydroservo.plotting.style.write_png` reads back pixel for pixel (RGB for an opaque
    image, RGBA otherwise) with its dpi, as Pillow reads it."""
    from PIL import Image

    from hydroservo.plotting.style import write_png

    rgba = np.random.default_rng(1).integers(0, 256, (37, 53, 4), dtype=np.uint8)
    if alpha is not None:
        rgba[..., 3] = alpha
    write_png(tmp_path / "x.png", rgba, 120)
    with Image.open(tmp_path / "x.png") as image:
        assert image.mode == ("RGB" if alpha == 255 else "RGBA")
        assert np.array_equal(np.asarray(image.convert("RGBA")), rgba)
        assert np.allclose(image.info["dpi"], 120, atol=0.02)
