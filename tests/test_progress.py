"""Progress of ``hydroservo reproduce`` on stderr, and the figures drawn in worker processes.

The session's report (conftest.py's ``produced_report``) is made with ``--quiet``: it must
print nothing on stderr. The progress lines themselves are checked on the figure renderer
(:func:`hydroservo.report.figures.render`) with tiny jobs.
"""

from __future__ import annotations

import numpy as np

from hydroservo import plotting
from hydroservo.report import figures

DTS = np.geomspace(1e-5, 1e-3, 5)


def _jobs(n: int = 3) -> list:
    return [(f"pid_{k}.png", "plot_pid_stability", (DTS, {"a": DTS * (k + 1)}), {"title": f"job {k}"})
            for k in range(n)]


def test_render_prints_a_line_per_figure(tmp_path, capsys):
    names = figures.render(_jobs(), tmp_path, workers=1, progress=True)
    assert names == ["pid_0.png", "pid_1.png", "pid_2.png"]
    err = capsys.readouterr().err.splitlines()
    assert err == [f"figure {k + 1}/3: pid_{k}.png" for k in range(3)]


def test_render_quiet_prints_nothing(tmp_path, capsys):
    figures.render(_jobs(), tmp_path, workers=1, progress=False)
    out = capsys.readouterr()
    assert out.err == "" and out.out == ""


def test_render_in_processes_writes_the_same_files(tmp_path, capsys):
    """Two processes (this one and a forked one) share the jobs: the same files, and one line
    per figure, numbered in the order they are finished (which process finishes first varies)."""
    one, two = tmp_path / "one", tmp_path / "two"
    assert figures.render(_jobs(), one, workers=1) == figures.render(_jobs(), two, workers=2, progress=True)
    for k in range(3):
        assert (one / f"pid_{k}.png").read_bytes() == (two / f"pid_{k}.png").read_bytes()
    err = capsys.readouterr().err.splitlines()
    assert [line.split(": ")[0] for line in err] == [f"figure {k + 1}/3" for k in range(3)]
    assert sorted(line.split(": ")[1] for line in err) == [f"pid_{k}.png" for k in range(3)]


def test_a_drawing_started_early_draws_the_late_jobs_here_and_returns_every_name(tmp_path, capsys):
    """What the report does: the runs' figures handed to a forked process first, then the whole
    list; every file is written once, the names come back in the order of the whole list, and
    the lines count the figures known so far."""
    early, late = _jobs(4), [("late.png", "plot_pid_stability", (DTS, {"b": DTS}), {"title": "late"})]
    with figures.Drawing(tmp_path, workers=2, progress=True) as drawing:
        drawing.start(early)
        names = drawing.finish(late + early)
    assert names == ["late.png"] + [f"pid_{k}.png" for k in range(4)]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names)
    err = capsys.readouterr().err.splitlines()
    assert sorted(line.split(": ")[1] for line in err) == sorted(names)
    assert [int(line.split()[1].split("/")[0]) for line in err] == [1, 2, 3, 4, 5]
    assert all(line.split()[1].rstrip(":").split("/")[1] in ("4", "5") for line in err)


def test_a_failing_figure_in_a_forked_process_is_raised_here(tmp_path):
    bad = [("bad.png", "plot_pid_stability", (DTS, {"a": DTS[:2]}), {})]  # sweep and dts of different lengths
    with figures.Drawing(tmp_path, workers=2) as drawing:
        drawing.start(bad + _jobs(2))
        try:
            drawing.finish(bad + _jobs(2))
        except Exception as err:  # noqa: BLE001 - whatever the plotting function raises
            assert "bad" not in str(type(err))
        else:
            raise AssertionError("the failing figure was not reported")


def test_wrapped_plotting_functions_are_drawn_here(tmp_path, monkeypatch):
    """A caller that wraps a plotting function sees every figure, whatever ``workers`` says."""
    seen = []
    original = plotting.plot_pid_stability

    def wrapper(*args, **kwargs):
        seen.append(kwargs["path"].name)
        return original(*args, **kwargs)

    monkeypatch.setattr(plotting, "plot_pid_stability", wrapper)
    assert figures.default_workers() == 1
    figures.render(_jobs(), tmp_path, workers=2)
    assert seen == ["pid_0.png", "pid_1.png", "pid_2.png"]


def test_quiet_report_prints_nothing_on_stderr(produced_report):
    assert produced_report.stderr == ""


def test_workers_take_the_costliest_figures_first():
    jobs = [("a.png", "plot_tracking", (), {}), ("b.png", "plot_observer", (), {}), ("c.png", "plot_other", (), {}),
            ("d.png", "plot_observer", (), {})]
    assert figures.draw_order(jobs) == [1, 3, 0, 2]


def test_the_shared_mathtext_cache_draws_the_same_pixels_and_parses_each_string_once(tmp_path):
    from matplotlib.mathtext import MathTextParser

    from hydroservo.report.drawing import shared_mathtext_cache

    plain = [(tmp_path / f"plain_{k}.png") for k in range(2)]
    shared = [(tmp_path / f"shared_{k}.png") for k in range(2)]
    before = MathTextParser.__dict__["_parse_cached"]
    for path in plain:
        plotting.plot_pid_stability(DTS, {"a": DTS}, path=path, title=r"$\tau_v$ and $10^{-5}$")
    with shared_mathtext_cache():
        for path in shared:
            plotting.plot_pid_stability(DTS, {"a": DTS}, path=path, title=r"$\tau_v$ and $10^{-5}$")
        info = MathTextParser._parse_cached.cache_info()
    assert MathTextParser.__dict__["_parse_cached"] is before  # restored
    assert info.misses > 0 and info.hits >= info.misses  # the second figure parsed nothing again
    for a, b in zip(plain, shared):
        assert a.read_bytes() == b.read_bytes()


def test_a_drawn_figure_is_freed_at_once_and_the_collector_left_as_it_was(tmp_path):
    """:func:`hydroservo.report.drawing._draw_job` draws with the cyclic collector off and then
    collects the youngest generation: the figure (held in reference cycles) is gone when it
    returns, and the collector is on again, or still off where the caller had turned it off."""
    import gc
    import weakref

    from hydroservo.report import drawing

    made = []
    original = plotting.plot_pid_stability

    def keep(*args, **kwargs):
        fig = original(*args, **kwargs)
        made.append(weakref.ref(fig))
        return fig

    plotting.plot_pid_stability = keep
    try:
        for enabled in (True, False):
            (gc.enable if enabled else gc.disable)()
            drawing._draw_job(_jobs(1)[0], tmp_path)
            assert gc.isenabled() is enabled
            assert made[-1]() is None
    finally:
        plotting.plot_pid_stability = original
        gc.enable()
