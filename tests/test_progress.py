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
    one, two = tmp_path / "one", tmp_path / "two"
    assert figures.render(_jobs(), one, workers=1) == figures.render(_jobs(), two, workers=2, progress=True)
    for k in range(3):
        assert (one / f"pid_{k}.png").read_bytes() == (two / f"pid_{k}.png").read_bytes()
    assert capsys.readouterr().err.splitlines() == [f"figure {k + 1}/3: pid_{k}.png" for k in range(3)]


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
