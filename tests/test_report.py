"""Tests of the reproduction report (hydroservo.report) and its figures (hydroservo.plotting).

The produced report is the session's one shortened report (every duration × 0.1; the
``produced_report`` fixture of conftest.py); the properties it must have do not depend on the
duration: one table row per paper number, every linked figure a PNG, stopped runs marked as
such, table numbers equal to ``metrics(run_scenario(...))``, and the list of differing defaults
equal to the fields that actually differ.
"""

from __future__ import annotations

import re
from pathlib import Path
from dataclasses import fields

import numpy as np
import pytest
from matplotlib.figure import Figure

import hydroservo as hs
from hydroservo import FOFA, LOFC, PID, PlantParams
from hydroservo import metrics
from hydroservo import errors as hs_errors
from hydroservo import plotting
from hydroservo import report
from hydroservo.analysis.theorem1 import check_gains
from hydroservo.signals.references import reference
from hydroservo.experiments.scenario import run_scenario

SCALE = 0.1
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: A missing value followed by a unit ("n/a m", "nan V/s"): a missing value is printed alone.
MISSING_WITH_UNIT = re.compile(r"(?<![\w/])(?:n/a|nan|None) (?:m|V|s|ms|µs|rad/s|V/s|1/s|m/s|m/s³|N·s/m)(?![\w/])")


def _duration(case: str) -> float:
    return max(1, round(reference(case).default_duration * SCALE / report.DT)) * report.DT


@pytest.fixture(scope="module")
def produced(produced_report):
    """(folder, REPORT.md, its text, metrics.json) of the session's report (conftest.py)."""
    assert produced_report.scale == SCALE and produced_report.date == "2000-01-01"
    return produced_report.out, produced_report.path, produced_report.text, produced_report.data


def _table_rows(text: str) -> list[list[str]]:
    """Rows (cells) of the table in section 1 of REPORT.md, header excluded."""
    section = text.split("## 1.", 1)[1].split("\n## ", 1)[0]
    lines = [ln for ln in section.splitlines() if ln.startswith("|")]
    rows = []
    for ln in lines[2:]:
        cells = re.split(r"(?<!\\)\|", ln.strip())[1:-1]
        rows.append([c.strip().replace("\\|", "|") for c in cells])
    return rows


# --------------------------------------------------------------------------- the paper's numbers


def test_paper_quotes_are_the_numbers_of_section_4():
    expected = {
        ("sine1", "fofa", "max"): 3e-4, ("sine1", "fofa", "steady"): 2.1e-5,
        ("sine1", "lofc", "steady"): 3.5e-4, ("sine1", "pid", "about"): 4.9e-4,
        ("sine2", "fofa", "max"): 1.4e-4, ("sine2", "fofa", "steady"): 3.1e-5,
        ("sine2", "lofc", "max"): 2.43e-4, ("sine2", "lofc", "steady"): 1.02e-4,
        ("sine2", "pid", "about"): 5.28e-4,
        ("p2p", "fofa", "max"): -3.6e-5, ("p2p", "fofa", "final"): 2.9e-6,
        ("p2p", "lofc", "max"): -3.9e-4, ("p2p", "lofc", "final"): 6.7e-5,
        ("p2p", "pid", "chattering"): 4e-5,
    }
    got = {(q.case, q.controller, q.quantity): q.value for q in report.PAPER_QUOTES}
    assert got == expected
    values = report.paper_values()
    for (case, ctrl, qty), v in expected.items():
        assert values[case][ctrl][qty] == v
    assert {q.metric for q in report.PAPER_QUOTES} <= set(report.QUANTITY_METRIC.values())


def test_each_paper_quantity_maps_to_a_metric_that_measures_it():
    """What the paper's words mean, computed here from a run's e = x_d − y: "max" the largest |e|
    of the run, "steady" and "about" ("maintained at about") the largest |e| of the final 5 s,
    "final" ("stabilizes at") the same band, with |e| at the last sample beside it (issue 14: a
    band, not one sample), "chattering" half the peak-to-peak of e over the final 5 s. The
    metric each quantity maps to has that value (and the meanings differ on this run, so a
    quantity mapped to another's metric fails)."""
    r = run_scenario("sine1", "fofa", "default", duration=7.0)
    e = np.asarray(r.x_ref)[:, 0] - np.asarray(r.x)[:, 0]
    tail = e[r.t >= r.t[-1] - 5.0 + 0.5 * r.dt]
    meaning = {"max": np.max(np.abs(e)), "steady": np.max(np.abs(tail)), "about": np.max(np.abs(tail)),
               "final": np.max(np.abs(tail)), "chattering": 0.5 * (tail.max() - tail.min())}
    assert set(report.QUANTITY_METRIC) == set(meaning) == {q.quantity for q in report.PAPER_QUOTES}
    assert len({meaning[q] for q in ("max", "steady", "chattering")}) == 3
    m = metrics(r)
    assert m["final_abs_error"] == pytest.approx(abs(e[-1]), rel=1e-12)  # the single sample shown beside it
    assert m["final_abs_error"] != meaning["final"]
    for quantity, value in meaning.items():
        assert m[report.QUANTITY_METRIC[quantity]] == pytest.approx(value, rel=1e-12), quantity


# --------------------------------------------------------------------------- helpers


def test_chattering_amplitude_is_half_the_peak_to_peak_of_the_final_window():
    r = run_scenario("sine1", "pid", "default", duration=7.0)
    extra = metrics(r)
    e = r.error[r.t >= r.t[-1] - 5.0 + 0.5 * r.dt]
    assert extra["chattering_amplitude"] == pytest.approx(0.5 * (e.max() - e.min()), rel=1e-12)
    assert extra["theta1_hat_min"] is None
    k = np.argmax(np.abs(r.error))
    assert extra["peak_error"] == r.error[k]


def test_format_cell_marks_a_stopped_run_and_never_shows_its_value_bare():
    m_ok = {"completed": True, "status": "ok", "t_stop": 20.0, "max_abs_error": 1.234e-5}
    m_stop = {"completed": False, "status": "theta1_nonpositive", "t_stop": 0.344, "max_abs_error": 2.1e-6}
    assert report.format_cell(m_ok, "max_abs_error") == "1.23e-05"
    cell = report.format_cell(m_stop, "max_abs_error")
    assert cell.startswith("**stopped** at 0.344 s (θ̂1 → 0)")
    assert "(2.10e-06 over 0–0.344 s)" in cell


def test_build_table_has_one_row_per_quote_and_dashes_for_missing_runs():
    ok = {"completed": True, "status": "ok", "t_stop": 20.0}
    for metric in set(report.QUANTITY_METRIC.values()):
        ok[metric] = 1e-5
    stopped = dict(ok, completed=False, status="pressure_limit", t_stop=0.5)
    mets = {(q.case, q.controller, "default"): ok for q in report.PAPER_QUOTES}
    mets[("sine1", "fofa", "paper")] = stopped
    table = report.build_table(mets)
    lines = table.splitlines()
    assert len(lines) == 2 + len(report.PAPER_QUOTES)
    sine1_fofa = [ln for ln in lines if ln.startswith("| sine1 | FOFA")]
    assert len(sine1_fofa) == 2 and all("**stopped** at 0.5 s (\\|P_L\\| → Ps)" in ln for ln in sine1_fofa)
    assert all(ln.count(" — ") >= 1 for ln in lines[2:] if not ln.startswith("| sine1 | FOFA"))


def test_differing_fields_lists_exactly_the_fields_that_differ():
    diffs = report.defaults_differences()
    for owner, cls in (("FOFA", FOFA), ("LOFC", LOFC), ("PID", PID)):
        default, printed = cls(), cls.paper_literal()
        expected = {f.name for f in fields(cls) if getattr(default, f.name) != getattr(printed, f.name)}
        assert expected, owner
        assert {d["field"] for d in diffs if d["owner"] == owner} == expected
        for d in diffs:
            if d["owner"] == owner:
                assert d["printed"] == getattr(printed, d["field"])
                assert d["default"] == getattr(default, d["field"])
    plant = PlantParams()
    plant_diff = {k for k, v in report.PAPER_PLANT.items() if getattr(plant, k) != v}
    assert {d["field"] for d in diffs if d["owner"] == "PlantParams"} == plant_diff
    # the known ones have a reason and evidence in the report
    for key in (("FOFA", "gamma"), ("LOFC", "gamma"), ("FOFA", "theta_min"), ("FOFA", "discretisation"),
                ("PID", "kp"), ("FOFA", "adaptation"), ("FOFA", "gamma_pe"), ("FOFA", "theta0"),
                ("FOFA", "theta_max"), ("FOFA", "k1"), ("FOFA", "k2"), ("FOFA", "reach_time")):
        d = next(d for d in diffs if (d["owner"], d["field"]) == key)
        assert d["evidence"] and "docs/interpretation.md" not in d["reason"]


def test_progress_line_per_batch_on_stderr_and_metrics_equal_run_scenario(capsys):
    specs = [report.RunSpec("main", "sine2", "fofa", series=True), report.RunSpec("noise", "sine2", "pid")]
    outcomes, calls = report.studies.run_all(specs, duration_scale=0.01, progress=True)
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert lines[0].startswith("[batch 1/2] 1 runs of 0.2 s, keep=metrics ...") and lines[0].endswith("1 completed, 0 stopped")
    assert lines[1].startswith("[batch 2/2] 1 runs of 0.2 s, keep=series ...")
    assert [c.n_runs for c in calls] == [1, 1] and {c.keep for c in calls} == {"series", "metrics"}
    for o in outcomes:
        r = run_scenario(o.spec.case, o.spec.controller, duration=report.studies.duration_of("sine2", 0.01))
        expected = report.all_metrics(r)
        series_only = ("observer_rms_error", "warnings")  # these need the time series
        assert {k: v for k, v in o.metrics.items() if k not in series_only} == \
               {k: v for k, v in expected.items() if k not in series_only}
        assert (o.result is not None) == o.spec.series
    report.studies.run_all(specs[:1], duration_scale=0.01, progress=False)
    assert capsys.readouterr().err == ""


def test_duration_scale_is_checked(tmp_path):
    with pytest.raises(ValueError, match="duration_scale"):
        report.reproduce(tmp_path, progress=False, duration_scale=0)


# --------------------------------------------------------------------------- the produced report


def test_reproduce_writes_the_three_outputs(produced):
    out, path, text, data = produced
    assert path == out / "REPORT.md"
    assert text.startswith("# ")
    assert "2000-01-01" in text and report.__version__ in text
    assert "Shortened run" in text  # a shortened report says so
    assert data["duration_scale"] == SCALE
    n_main = len(report.CASES) * len(report.CONTROLLERS) * len(report.CONFIGURATIONS)
    assert sum(r["group"] == "main" for r in data["runs"]) == n_main
    assert all("metrics" in r and "status" in r["metrics"] for r in data["runs"])


def test_table_has_a_row_for_every_paper_number(produced):
    _, _, text, _ = produced
    rows = _table_rows(text)
    assert len(rows) == len(report.PAPER_QUOTES)
    for row, q in zip(rows, report.PAPER_QUOTES):
        assert row[0] == q.case and row[1] == report.DISPLAY[q.controller]
        assert float(row[3].replace("−", "-")) == q.value
        assert q.metric in row[4]


def test_stopped_cells_say_stopped_and_completed_ones_do_not(produced):
    _, _, text, data = produced
    rows = _table_rows(text)
    n_stopped = 0
    for row, entry in zip(rows, data["table"]):
        for col, conf in ((5, "paper"), (6, "default")):
            stopped = entry[f"{conf}_status"] != "ok"
            assert ("stopped" in row[col]) == stopped, (row, conf)
            n_stopped += stopped
            if not stopped:  # the band, with the paper's single sample beside a "final" number
                assert row[col].partition(" (last sample: ")[0] == report.format_value(entry[f"ours_{conf}"])
    assert n_stopped > 0  # the printed Γ stops FOFA and LOFC


def test_table_numbers_equal_metrics_of_run_scenario(produced):
    _, _, text, data = produced
    rows = _table_rows(text)
    for case, ctrl, conf in (("sine2", "fofa", "default"), ("p2p", "lofc", "default"), ("sine1", "pid", "paper")):
        r = run_scenario(case, ctrl, conf, duration=_duration(case))
        m = {**metrics(r), **metrics(r)}
        col = 5 if conf == "paper" else 6
        for row, q, entry in zip(rows, report.PAPER_QUOTES, data["table"]):
            if (q.case, q.controller) == (case, ctrl):
                assert entry[f"ours_{conf}"] == m[q.metric]  # exactly: same code path, deterministic
                band, _, sample = row[col].partition(" (last sample: ")
                assert band == report.format_value(m[q.metric])
                if q.quantity == "final":  # the band, and the paper's single sample beside it
                    assert q.metric == "steady_max_abs_error"
                    assert sample == report.format_value(m["final_abs_error"]) + ")"
        run = next(x for x in data["runs"] if x["group"] == "main" and
                   (x["case"], x["controller"], x["configuration"]) == (case, ctrl, conf))
        assert run["metrics"]["max_abs_error"] == m["max_abs_error"]
        assert run["metrics"]["status"] == r.status


def test_every_linked_figure_is_a_nonempty_png_and_every_figure_is_linked(produced):
    out, _, text, data = produced
    links = re.findall(r"!\[[^\]]*\]\((figures/[^)]+)\)", text)
    assert len(links) >= 20
    for link in links:
        p = out / link
        assert p.is_file(), link
        head = p.read_bytes()[:8]
        assert head == PNG_SIGNATURE and p.stat().st_size > 5000, link
    on_disk = {f"figures/{p.name}" for p in (out / "figures").glob("*.png")}
    assert on_disk == set(links) == {f"figures/{n}" for n in data["figures"]}


def test_defaults_section_lists_every_differing_field(produced):
    _, _, text, _ = produced
    section = text.split("## 3.", 1)[1].split("\n## ", 1)[0]
    for d in report.defaults_differences():
        assert f"| {d['owner']}.{d['field']} |" in section
    for anchor in ("Gamma scaling study", "Lower bound of theta1", "Observer discretisation", "PID gains",
                   "Parameters not printed at all"):
        assert f"### {anchor}" in section


def test_report_contains_the_theorem_check_and_pid_radius(produced):
    _, _, text, data = produced
    gr = check_gains(FOFA.paper_literal())
    assert str(gr) in text
    assert f"{gr.rho_max:.4g}" in text
    rho = data["pid_stability"]["rho_printed"]
    assert rho > 1 and f"{rho:.4g}" in text
    assert data["pid_stability"]["rho_default"] < 1
    assert 1e-7 < data["pid_stability"]["dt_limit_printed"] < report.DT


def test_gamma_scan_covers_every_factor_noise_and_case(produced):
    _, _, _, data = produced
    scan = [r for r in data["runs"] if r["group"] == "gamma_scan"]
    keys = {(r["controller"], r["base"], r["exponent"], r["noise_std"], r["case"]) for r in scan}
    assert len(keys) == len(scan) == 2 * 2 * len(report.SCAN_EXPONENTS) * 2 * len(report.CASES)
    printed = FOFA.paper_literal().gamma
    r = next(r for r in scan if r["controller"] == "fofa" and r["exponent"] == 3)
    assert r["overrides"]["gamma"] == pytest.approx([g * 1e-3 for g in printed])


# --------------------------------------------------------------------------- figures


@pytest.fixture(scope="module")
def runs():
    ok = run_scenario("sine1", "fofa", "default", duration=1.0)
    stopped = run_scenario("sine1", "fofa", "paper", duration=1.0)
    pid = run_scenario("sine1", "pid", "default", duration=1.0)
    lofc = run_scenario("sine1", "lofc", "default", duration=1.0)
    assert ok.ok and not stopped.ok
    return ok, stopped, pid, lofc


def _all_text(fig: Figure) -> str:
    return "\n".join(t.get_text() for ax in fig.axes for t in ax.texts)


def test_single_run_figures_return_a_figure_and_write_a_png(runs, tmp_path):
    ok, stopped, pid, lofc = runs
    for func in (plotting.plot_tracking, plotting.plot_parameters, plotting.plot_observer):
        path = tmp_path / f"{func.__name__}.png"
        fig = func(ok, path=path)
        assert isinstance(fig, Figure)
        assert path.read_bytes()[:8] == PNG_SIGNATURE
        assert all(ax.get_xlabel() or ax.get_ylabel() for ax in fig.axes)
    with pytest.raises(ValueError):
        plotting.plot_parameters(pid)


def test_a_stopped_run_is_marked_at_t_stop_with_its_message(runs):
    _, stopped, _, _ = runs
    for func in (plotting.plot_tracking, plotting.plot_parameters, plotting.plot_observer):
        fig = func(stopped)
        assert stopped.message in _all_text(fig).replace("\n", " ")
        xs = [ln.get_xdata()[0] for ax in fig.axes for ln in ax.get_lines()
              if len(ln.get_xdata()) == 2 and ln.get_xdata()[0] == ln.get_xdata()[1]]
        assert stopped.t_stop in xs


def test_parameter_figure_shows_true_theta(runs):
    ok, *_ = runs
    fig = plotting.plot_parameters(ok)
    for ax, th in zip(fig.axes, ok.plant.theta):
        ys = [ln.get_ydata()[0] for ln in ax.get_lines() if ln.get_linestyle() == "--"]
        assert th in ys


def test_error_comparison_draws_the_paper_lines_with_a_legend_entry(runs, tmp_path):
    ok, stopped, pid, lofc = runs
    fig = plotting.plot_error_comparison({"FOFA": ok, "LOFC": lofc, "PID": pid},
                                         {"FOFA": [("steady", 2.1e-5)], "PID": 4.9e-4},
                                         path=tmp_path / "cmp.png")
    labels = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert any(lab.startswith("paper: FOFA steady") and "2.1e-5" in lab for lab in labels)
    assert any(lab.startswith("paper: PID") for lab in labels)
    ys = {round(float(ln.get_ydata()[0]), 12) for ax in fig.axes for ln in ax.get_lines()
          if len(ln.get_ydata()) == 2 and ln.get_ydata()[0] == ln.get_ydata()[1]}
    assert {2.1e-5, 4.9e-4} <= ys
    fig2 = plotting.plot_error_comparison({"FOFA": stopped, "PID": pid})
    assert len(fig2.axes) == 2  # a zoom panel for the run that stopped early
    assert stopped.message in _all_text(fig2).replace("\n", " ")


def test_control_and_study_figures(runs, tmp_path):
    ok, _, pid, _ = runs
    fig = plotting.plot_control({"FOFA": ok, "PID": pid}, path=tmp_path / "u.png", zoom=(0.5, 0.55))
    assert len(fig.axes) == 2 and fig.axes[1].get_xlim() == (0.5, 0.55)
    rows = [dict(scale=10.0 ** -k, case="sine1", noise_std=0.0, status="ok" if k else "theta1_nonpositive",
                 t_stop=0.3 if k == 0 else 20.0, steady_max_abs_error=1e-6 * (k + 1)) for k in range(3)]
    assert isinstance(plotting.plot_gamma_scan(rows, path=tmp_path / "g.png", default_scale=1e-2), Figure)
    dts = np.logspace(-6, -3, 5)
    assert isinstance(plotting.plot_pid_stability(dts, {"a": 1.0 + dts}, path=tmp_path / "p.png"), Figure)
    assert isinstance(plotting.plot_discretisation({"FOFA taylor": ok}, path=tmp_path / "d.png"), Figure)
    for name in ("u", "g", "p", "d"):
        assert (tmp_path / f"{name}.png").read_bytes()[:8] == PNG_SIGNATURE


@pytest.mark.parametrize("kind", ["tracking", "parameters", "observer", "control"])
def test_result_plot_draws_each_kind_and_saves(kind, tmp_path):
    r = run_scenario("sine2", "fofa", "default", duration=1.0)
    path = tmp_path / f"{kind}.png"
    fig = r.plot(kind, path=path)
    assert fig.axes and path.stat().st_size > 1000


def test_result_plot_refuses_an_unknown_kind():
    r = run_scenario("sine2", "fofa", "default", duration=0.5)
    with pytest.raises(hs_errors.ParameterError, match=r"kind = 'bode'"):
        r.plot("bode")


def test_robustness_section_carries_its_study_and_figures(produced):
    out, _, text, data = produced
    section = text.split("## 5. Robustness envelope (FOFA)", 1)[1].split("\n## ", 1)[0]
    assert "`FOFA.scaled_paper_law()`" in section and "Quick run" in section  # a shortened report: quick study
    for name in report.ROBUST_FIGURES:
        assert f"(figures/{name})" in section and name in data["figures"] and (out / "figures" / name).is_file()
    # the defaults table's evidence for the chosen FOFA fields points at it, with the study's counts
    defaults = text.split("## 3.", 1)[1].split("\n### ", 1)[0]
    row = next(ln for ln in defaults.splitlines() if ln.startswith("| FOFA.adaptation |"))
    assert report.ROBUST_ANCHOR in row and "points, quick" in row


def test_gamma_scan_of_fofa_uses_the_a14_preset(produced):
    _, _, _, data = produced
    scan = [r for r in data["runs"] if r["group"] == "gamma_scan" and r["controller"] == "fofa"]
    for r in scan:
        if r["base"] == "default":
            assert r["overrides"]["adaptation"] == "paper" and r["overrides"]["k1"] == FOFA.scaled_paper_law().k1
        else:
            assert "adaptation" not in r["overrides"]


def test_the_report_shows_the_main_runs_warnings(produced):
    """The printed PID completes as a saturated limit cycle: the report says so beside its status,
    with the figure computed from the run."""
    _, _, text, data = produced
    assert "**Warnings** (`hydroservo.assess`" in text
    for case in ("sine1", "sine2", "p2p"):
        m = next(r["metrics"] for r in data["runs"]
                 if r["group"] == "main" and r["case"] == case and r["controller"] == "pid"
                 and r["configuration"] == "paper")
        assert f"| {case} | PID | paper | `u_saturated`: u saturated" in text
        assert f"in {100 * m['u_saturated_fraction']:.1f} % of the samples" in text


# --------------------------------------------------------------------------- what a newcomer reads


def test_no_missing_value_is_printed_with_a_unit(produced):
    _, _, text, data = produced
    assert not MISSING_WITH_UNIT.findall(text)
    from hydroservo.report.readme import readme_block

    assert not MISSING_WITH_UNIT.findall(readme_block(data))
    assert MISSING_WITH_UNIT.search("the default gives n/a m") and MISSING_WITH_UNIT.search("u TV n/a V/s")


def test_every_differing_default_has_a_documented_reason_and_a_section(produced):
    _, _, text, data = produced
    assert "No reason recorded" not in text
    for d in report.defaults_differences():
        assert d["evidence"], (d["owner"], d["field"])
        assert "docs/interpretation.md" not in d["reason"] and "no reason" not in d["reason"].lower(), d
    key = ("owner", "field", "reason", "evidence")
    assert [tuple(d[k] for k in key) for d in data["defaults_differences"]] == \
           [tuple(d[k] for k in key) for d in report.defaults_differences()]
    table = text.split("## 3.", 1)[1].split("\n### ", 1)[0]
    rows = [ln for ln in table.splitlines() if ln.startswith("| ") and not ln.startswith("| parameter")]
    assert len(rows) == len(report.defaults_differences())
    assert all(ln.rstrip(" |").endswith(")") and "[below](#" in ln for ln in rows)


def test_the_eso_study_scans_the_project_default(produced):
    _, _, text, data = produced
    omega0 = LOFC().omega0
    assert omega0 in {r["omega0"] for r in data["runs"] if r["group"] == "omega_scan"}
    section = text.split("### ESO bandwidth\n", 1)[1].split("\n### ", 1)[0]
    assert f"| {omega0:g} (project default) |" in section
    assert "not one of the scanned" not in section


def test_the_report_shows_the_stored_knees_and_the_figure(produced):
    """The Pareto section (issue 14.5) is the stored fronts: its knee table is generated from them."""
    from hydroservo.experiments.studies import pareto as study
    from hydroservo.report.sections.pareto import knee_table

    out, _, text, data = produced
    assert "### Pareto fronts: accuracy, robustness and control activity" in text
    section = text.split("### Pareto fronts:", 1)[1].split("\n## ", 1)[0]
    assert knee_table(study.study()) in section and "(figures/pareto_fronts.png)" in section
    assert "pareto_fronts.png" in data["figures"] and (out / "figures" / "pareto_fronts.png").is_file()
    assert [k["controller"] for k in data["pareto"]["knees"]] == list(study.CONTROLLERS)


def test_side_analyses_in_a_second_process_are_the_ones_computed_here():
    """run_studies computes the analyses that run no simulation (PID stability, loop margins, the
    printed PID's continuous-time analysis) in a forked process beside the simulations: the same
    records as computed in this process."""
    import functools

    from hydroservo.experiments.studies import fairness
    from hydroservo.experiments.studies import reproduction as rp
    from hydroservo.experiments.studies.beside import Beside

    side = Beside(functools.partial(rp.side_analyses, False))
    there, here = side.result(), rp.side_analyses(False)
    assert side.elsewhere or side.future is None
    assert there.keys() == here.keys() == {"pid", "loop_margins", "pid_continuous", "seconds"}
    for k in ("pid", "loop_margins", "pid_continuous"):
        assert there[k] == here[k], k
    runs = {"sine2": {"dt": 1e-6, "steady_max_abs_error": 1.0}}
    merged = fairness.with_simulated(here["pid_continuous"], runs)
    assert list(merged.simulated) == list(here["pid_continuous"].simulated) and merged.simulated["sine2"] == runs["sine2"]


def test_the_second_process_compiles_every_loop_the_report_needs_after_its_first(produced_report):
    """reproduction.report_loops (what a cold report's second process compiles, less the first
    loops) is the set of loops the report calls: none missed, none compiled for nothing."""
    from hydroservo import registry
    from hydroservo.experiments.studies import reproduction

    assert produced_report.loops == reproduction.report_loops()
    later = {(c, registry.entry_for_plant(p).name) for c, p in reproduction.later_loops()}
    assert later | set(reproduction.FIRST_LOOPS) == reproduction.report_loops()
    assert not later & set(reproduction.FIRST_LOOPS)


# --------------------------------------------------------------------------- your cylinder

def _esposito_with_design(tmp_path) -> Path:
    src = Path(__file__).resolve().parents[1] / "examples" / "cylinders" / "esposito_ex17_2.toml"
    path = tmp_path / "esposito.toml"
    path.write_text(src.read_text(encoding="utf-8") + "\n[design]\ntolerance = 0.3\n", encoding="utf-8")
    return path


def test_the_own_cylinder_study_runs_the_file_s_controllers_on_its_plant(tmp_path):
    """own_cylinder_study: the file's designed controllers (cfg.controller, for_plant of its
    nominal plant) on its true plant; each published-cylinder run and each family run equals
    the Scenario of that controller and reference run alone."""
    from hydroservo.config import load_config
    from hydroservo.experiments.scenario import Scenario
    from hydroservo.experiments.studies import family as fam
    from hydroservo.experiments.studies.generated_set import sized_references
    from hydroservo.experiments.studies.own import own_cylinder_study

    cfg = load_config(_esposito_with_design(tmp_path))
    rec = own_cylinder_study(cfg)
    assert rec.source == "esposito.toml" and rec.designed and rec.tolerance == 0.3
    assert {(r["controller"], r["case"]) for r in rec.cylinder} == {(c, k) for c in ("fofa", "lofc", "pid", "pidff")
                                                                    for k in ("sine2", "p2p")}
    for r in rec.cylinder:
        ref = hs.reference(r["case"], plant=cfg.plant)
        o = Scenario(cfg.plant, cfg.controller(r["controller"]), ref, seed=0, nominal=cfg.nominal).simulate()
        assert r["status"] == o.status == "ok" and r["steady_max_abs_error"] == hs.metrics(o)["steady_max_abs_error"]
    refs = fam.family()
    settings = hs.RunSettings(duration=fam.DURATION, steady_window=fam.WINDOW)
    for r in rec.family[::5]:
        o = Scenario(cfg.plant, cfg.controller(r.controller), refs[r.reference], settings, 0, nominal=cfg.nominal).simulate()
        assert r.status == o.status
        if r.status == "ok":
            assert r.steady_max_abs_error == hs.metrics(o)["steady_max_abs_error"]
    assert any(not r.feasible for r in rec.family) and all(r.feasible for r in rec.family if r.reference == "p2p 0.02 m")
    sized = {r.name: r for r in sized_references(cfg.plant)}
    assert {r.reference for r in rec.sized} == set(list(sized)[2:])  # sine2 and p2p are in the table above
    assert rec.stroke == cfg.plant.stroke
    for r in rec.sized[::7]:
        o = Scenario(cfg.plant, cfg.controller(r.controller), sized[r.reference], settings, 0,
                     nominal=cfg.nominal).simulate()
        assert r.status == o.status
        if r.status == "ok":
            assert r.steady_max_abs_error == hs.metrics(o)["steady_max_abs_error"]
    sine2 = {r["controller"]: r for r in rec.cylinder if r["case"] == "sine2"}  # the figure's runs are those runs
    assert {k: hs.metrics(v)["steady_max_abs_error"] for k, v in rec.series.items()} == \
           {k.upper(): v["steady_max_abs_error"] for k, v in sine2.items()}


def test_reproduce_with_a_config_adds_your_cylinder(tmp_path):
    """hydroservo reproduce --config FILE: the report gains 'Your cylinder: FILE' (its tables from
    the study's runs) and metrics.json its runs; a bad file is one line and exit 2, before any run."""
    import json

    from hydroservo.cli import main

    path = _esposito_with_design(tmp_path)
    out = tmp_path / "rep"
    md = report.reproduce(out, progress=False, duration_scale=0.05, date="2000-01-01", config=path)
    text = md.read_text(encoding="utf-8")
    sec = text.split("### Your cylinder: esposito.toml\n", 1)[1].split("\n### ", 1)[0]
    assert "designed for its nominal plant by `for_plant` (tolerance 0.3)" in sec
    assert "| esposito | 450, " in sec and "| p2p 0.02 m | yes |" in sec
    assert "(figures/own_sine2_error_comparison.png)" in sec and (out / "figures" / "own_sine2_error_comparison.png").is_file()
    data = json.loads((out / "metrics.json").read_text(encoding="utf-8"))["own_cylinder"]
    assert data["source"] == "esposito.toml" and len(data["runs"]) == 8 and len(data["family"]) == 4 * 22
    assert len(data["sized"]) == 4 * 11 and "of a quarter stroke (0.0625 m)" in sec
    bad = tmp_path / "bad.toml"
    bad.write_text("[plant]\nmass = 3\n", encoding="utf-8")
    assert main(["reproduce", "--config", str(bad), "--out", str(tmp_path / "never"), "--quiet"]) == 2
    assert not (tmp_path / "never").exists()
