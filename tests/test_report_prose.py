"""The report's prose is computed from its records (hydroservo.report.markdown / findings).

The Markdown module formats: it imports no numerical or simulation code, and its section
renderers work on records built here by hand. A changed record changes the generated
conclusion; the valve and delay sections of a produced report carry the numbers of its records.
"""

from __future__ import annotations

import ast
import json
import math
import re
from dataclasses import fields, replace
from pathlib import Path

import pytest

from hydroservo import report
from hydroservo.report import findings, markdown
from hydroservo.experiments.studies import reproduction as studies
from hydroservo.experiments.studies.reproduction import DelayRecord, MainRecord, Studies, ValveRecord

CASES, CONTROLLERS = studies.CASES, studies.CONTROLLERS
COMPUTING_MODULES = {"numpy", "scipy", "numba", "matplotlib", "hydroservo.simulation.batch", "hydroservo.simulation.single",
                     "hydroservo.outcomes.metrics", "hydroservo.linear.loop", "hydroservo.simulation.execute", "hydroservo.simulation.kernel",
                     "hydroservo.simulation.groups", "hydroservo.simulation.streaming", "hydroservo.simulation.noise"}


def _m(err, tv=1.0, status="ok", t_stop=1.0):
    done = status == "ok"
    return {"completed": done, "status": status, "t_stop": t_stop, "steady_max_abs_error": err if done else None,
            "steady_u_total_variation_per_s": tv, "max_abs_error": err}


def _studies(**records) -> Studies:
    """A Studies with only the given records (everything else empty)."""
    blank = {f.name: () if f.type in ("tuple",) else None for f in fields(Studies)}
    blank.update(n_runs=0, batch_calls=(), duration_scale=1.0)
    blank.update(records)
    return Studies(**blank)


def _valve_set(scale_fofa: float = 20.0):
    """Synthetic ideal-valve and servo-valve records: FOFA's error × scale_fofa at 1 ms, the
    others × 1.5; FOFA's chattering × 3; PID stops on p2p at 1 ms."""
    main, valve = [], []
    for i, c in enumerate(CONTROLLERS):
        for j, case in enumerate(CASES):
            base = 10.0 ** (-(6 - i)) * (1 + j)
            main.append(MainRecord(case, c, "default", _m(base, 2.0)))
            valve.append(ValveRecord(case, c, 0.0, _m(base, 2.0)))
            if c == "pid" and case == "p2p":
                valve.append(ValveRecord(case, c, 1e-3, _m(None, 0.0, "pressure_limit", 0.25)))
            else:
                k = scale_fofa if c == "fofa" else 1.5
                valve.append(ValveRecord(case, c, 1e-3, _m(base * k, 6.0 if c == "fofa" else 2.0)))
    return tuple(main), tuple(valve)


def _delay_set(fofa_factor: float = 12.0):
    out = []
    for c in CONTROLLERS:
        for case in CASES:
            out.append(DelayRecord(case, c, 0, _m(1e-6)))
            out.append(DelayRecord(case, c, 1, _m(1e-6 * (fofa_factor if c == "fofa" else 1.01))))
    return tuple(out)


# --------------------------------------------------------------------------- formatting only


def _module_name(path: Path) -> str:
    """The dotted name of a module file under src/ (hydroservo/report/sections/cells.py -> hydroservo.report.sections.cells)."""
    parts = path.with_suffix("").parts
    parts = parts[parts.index("hydroservo"):]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """Every module a file imports (relative imports resolved, imports inside functions included)."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")[:len(package.split(".")) - node.level + 1] if node.level else []
            mod = ".".join(base + ([node.module] if node.module else []))
            out.add(mod)
            out |= {f"{mod}.{a.name}" for a in node.names}  # `from . import x` imports module x
    return out


#: The modules that word the report: the document's assembly and its section renderers.
PROSE_FILES = [Path(markdown.__file__), *sorted(Path(markdown.__file__).with_name("sections").glob("*.py"))]


@pytest.mark.parametrize("path", PROSE_FILES, ids=lambda p: p.name)
def test_prose_modules_import_no_numerical_or_simulation_code(path):
    imported = _imports(path)
    bad = {m for m in imported if any(m == c or m.startswith(c + ".") for c in COMPUTING_MODULES)}
    assert not bad, bad


def test_markdown_reads_records_and_findings():
    imported = _imports(Path(markdown.__file__))
    assert imported & {"hydroservo.experiments.studies.records", "hydroservo.report.findings"}  # it reads records
    assert any(m.startswith("hydroservo.report.sections.") for m in imported)  # and assembles the sections


def test_studies_import_nothing_from_the_report_plotting_or_cli():
    """A study returns records; findings, prose and figures are the report's (no import cycle)."""
    files = sorted(Path(studies.__file__).parent.glob("*.py"))
    assert len(files) >= 6
    for path in files:
        bad = {m for m in _imports(path)
               if any(m == p or m.startswith(p + ".") for p in ("hydroservo.report", "hydroservo.plotting",
                                                               "hydroservo.cli"))}
        assert not bad, (path.name, bad)


def test_importing_the_studies_loads_no_report_module():
    import subprocess
    import sys

    code = ("import sys; import hydroservo.experiments.studies.reproduction, hydroservo.experiments.studies.robustness, "
            "hydroservo.experiments.studies.fairness; "
            "print(sorted(m for m in sys.modules if m.startswith(('hydroservo.report', 'hydroservo.plotting', "
            "'hydroservo.cli'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def test_valve_section_formats_given_records():
    main, valve = _valve_set()
    st = _studies(main=main, valve=valve)
    v = findings.valve(st)
    text = markdown.valve_section(st, v)
    assert text.startswith("### Servo-valve spool lag")
    table = [ln for ln in text.splitlines() if ln.startswith("| FOFA | sine2")]
    assert len(table) == 1
    fofa = st.valve_of("sine2", "fofa", 1e-3).metrics["steady_max_abs_error"]
    assert markdown.format_value(fofa) in table[0]
    assert "×20 and chattering ×3" in text  # FOFA at 1 ms against τv = 0
    assert "×1.5" in text and "1 of 3 cases stopped (p2p: |P_L| → Ps at 0.25 s)" in text
    assert "exactly, in every run" in text  # τv = 0 equals the ideal valve here
    assert "grows most for FOFA" not in text  # PID stopped at 1 ms: no τv where every run completed
    assert "At no τv > 0 did every run complete." in text


def test_a_changed_valve_record_changes_the_conclusion():
    main, valve = _valve_set(scale_fofa=20.0)
    st = _studies(main=main, valve=valve)
    before = markdown.valve_sentence(findings.valve(st))
    main2, valve2 = _valve_set(scale_fofa=40.0)
    after = markdown.valve_sentence(findings.valve(_studies(main=main2, valve=valve2)))
    assert before != after
    assert "×20 and" in before and "×40 and" in after
    # one record: PID completes on p2p -> every run completes at 1 ms -> a "grows most" sentence appears
    fixed = tuple(replace(r, metrics=_m(3e-4, 2.0)) if (r.controller, r.case, r.tau_v) == ("pid", "p2p", 1e-3)
                  else r for r in valve)
    text = markdown.valve_sentence(findings.valve(_studies(main=main, valve=fixed)))
    assert "the chattering grows most for FOFA (×3)" in text


def test_delay_sentence_is_computed_from_the_records():
    d12 = markdown.delay_sentence(findings.delay(_studies(delay=_delay_set(12.0))))
    d30 = markdown.delay_sentence(findings.delay(_studies(delay=_delay_set(30.0))))
    assert "FOFA ×12 on sine1" in d12 and "FOFA ×30 on sine1" in d30
    assert "The largest cost is FOFA's on sine1 (×12)" in d12
    text = markdown.delay_section(_studies(delay=_delay_set(12.0)), findings.delay(_studies(delay=_delay_set(12.0))))
    assert text.startswith("### Computation delay") and "| FOFA | p2p | 1.00e-06 | 1.20e-05 |" in text


def test_missing_values_print_without_their_unit():
    from hydroservo.report.sections import cells

    nan = float("nan")
    assert markdown.fmt_m(None) == markdown.fmt_m(nan) == markdown.with_unit(math.inf, "V/s") == "n/a"
    assert markdown.fmt_m(1.234e-5) == "1.23e-05 m" and markdown.with_unit(2.5, "V/s", ".3g") == "2.5 V/s"
    assert cells.span((nan, nan), unit="V/s") == cells.factor((nan, 1.0)) == "n/a"
    assert cells.span((1.0, 2.0), unit="V/s") == "1 to 2 V/s" and cells.factor((1.5, 1.5)) == "×1.5"
    level = findings.ValveLevel(1e-3, 3, 3, (nan, nan), (nan, nan), (nan, nan), ())
    v = findings.ValveFinding((findings.ValveControllerFinding("fofa", (nan, nan), (level,), True),), 0.0, None, None)
    text = markdown.valve_sentence(v)
    assert "n/a" in text and "n/a V" not in text and "×n/a" not in text


@pytest.mark.parametrize("scanned, default_worst, expected", [
    (False, None, "the default ω0 = 40 rad/s is not one of the scanned bandwidths"),
    (True, None, "the default ω0 = 40 rad/s does not complete every case"),
    (True, 2e-6, "the default ω0 = 40 rad/s gives 2.00e-06 m")])
def test_omega_sentence_says_why_the_default_has_no_value(scanned, default_worst, expected):
    from types import SimpleNamespace

    from hydroservo.report.sections.studies import omega_text

    o = findings.OmegaFinding(0.0, 100.0, 1e-6, default_worst, False, (), scanned)
    text = omega_text(_studies(omega0_default=40.0), SimpleNamespace(omega=(o,)))
    assert expected in text and "n/a" not in text


@pytest.mark.parametrize("side, rs", [("below", (0.2, 0.5)), ("above", (1.5, 3.0)), ("both", (0.5, 2.0))])
def test_agreement_wording_follows_the_ratios(side, rs):
    a = findings.AgreementFinding(2.0, 3, 14, (("fofa", rs[0], rs[1], side),), 6)
    text = markdown.agreement_text(a)
    assert f"{rs[0]:.3g} to {rs[1]:.3g}" in text and markdown._SIDE[side] in text
    assert "3 of the 14 quoted numbers" in text and "6 of the 14" in text


# --------------------------------------------------------------------------- the produced report


@pytest.fixture(scope="module")
def produced(produced_report):
    """(REPORT.md's text, metrics.json) of the session's shortened report (conftest.py)."""
    return produced_report.text, produced_report.data


def _section(text: str, title: str) -> str:
    return text.split(f"### {title}\n", 1)[1].split("\n### ", 1)[0].split("\n## ", 1)[0]


def test_valve_and_delay_sections_carry_the_records_numbers(produced):
    text, data = produced
    valve = _section(text, "Servo-valve spool lag")
    taus = sorted({r["tau_v"] for r in data["valve_study"]})
    assert taus == list(studies.VALVE_TAUS)
    assert {(r["case"], r["controller"]) for r in data["valve_study"]} == {(a, b) for a in CASES for b in CONTROLLERS}
    rows = {tuple(c.strip() for c in ln.split("|")[1:3]): [c.strip() for c in ln.split("|")[1:-1]]
            for ln in valve.splitlines() if ln.startswith("| ") and ln.split("|")[2].strip() in CASES}
    for r in data["valve_study"]:
        cells = rows[(studies.display(r["controller"]), r["case"])]
        i = 3 + 2 * taus.index(r["tau_v"])
        if r["status"] == "ok":
            assert cells[i] == markdown.format_value(r["steady_max_abs_error"])
            assert cells[i + 1] == markdown.format_value(r["steady_u_total_variation_per_s"])
        else:
            assert "stopped" in cells[i] and cells[i + 1] == "✗"
    assert "What the spool lag does" in valve and "figures/valve_study.png" in valve
    delay = _section(text, "Computation delay")
    assert "One sample of delay multiplies the steady max |e| by" in delay
    for r in data["delay_study"]:
        if r["status"] == "ok":
            assert markdown.format_value(r["steady_max_abs_error"]) in delay
    d0 = {(r["case"], r["controller"]): r for r in data["delay_study"] if r["delay_samples"] == 0}
    d1 = {(r["case"], r["controller"]): r for r in data["delay_study"] if r["delay_samples"] == 1}
    r0, r1 = d0[("sine2", "fofa")], d1[("sine2", "fofa")]
    if r0["status"] == r1["status"] == "ok":
        assert f"×{r1['steady_max_abs_error'] / r0['steady_max_abs_error']:.3g} on sine2" in delay


def test_every_run_went_through_a_batch(produced):
    _, data = produced
    assert sum(c["n_runs"] for c in data["batch_calls"]) == len(data["runs"])
    assert {c["keep"] for c in data["batch_calls"]} == {"series", "metrics"}
    series = {r["group"] for r in data["runs"] if r["series_kept"]}
    assert series == {"main", "discretisation"}


@pytest.mark.parametrize("path", PROSE_FILES, ids=lambda p: p.name)
def test_sentences_with_numbers_are_not_typed_in(path):
    """The prose modules' literal strings hold no measured number: every digit in a sentence
    of them is a section number, an equation, a unit name or a formatted field."""
    src = path.read_text(encoding="utf-8")
    tree = ast.parse(src)
    literals = [n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str)]
    measured = re.compile(r"\d\.\d+e[-+]?\d+|\d+(\.\d+)? ?%|\b\d\.\d{2,}\b")
    assert not [s for s in literals if measured.search(s)]


def _margins_record(meets: bool):
    from hydroservo.experiments.studies.records import LoopMarginsRecord, LoopMarginsRow

    def r(c, d):
        if meets:
            return LoopMarginsRow(c, d, 3.0, 0.0, 3.0, 9.54, 45.0, 45.0, 1.4, 0.99, True, False, True)
        return LoopMarginsRow(c, d, 0.5, 0.5, 1.5, 3.52, 7.0, -90.0, 12.0, 0.999, True, True, False)

    return LoopMarginsRecord(5e-4, 6.0, 30.0, tuple(r(c, d) for c in ("pid", "pidff") for d in (0, 1)))


def test_margins_sentence_is_worded_from_the_record():
    from hydroservo.report.sections.margins import margins_section, margins_sentence

    bad, good = _margins_record(False), _margins_record(True)
    s = margins_sentence(bad, "pid")
    assert "conditionally stable (GM 0.5 < 1" in s and "PM 7°" in s and "does not meet 6 dB / 30°" in s
    s = margins_sentence(good, "pid")
    assert "conditionally" not in s and "stable with GM 9.5 dB, PM" in s and "it meets 6 dB / 30°" in s
    assert margins_section(good).count("| yes |") == 4 and margins_section(bad).count("| no |") == 4


def test_the_report_shows_the_default_loops_margins(produced):
    text, _ = produced
    sec = _section(text, "PID loop margins")
    assert "| PID | 0 |" in sec and "| PIDFF | 1 |" in sec
    # today's defaults come out of the selection study, held to the margins: both meet them
    assert "The default PID is stable with GM 7.1 dB, PM 31°" in sec and "The default PIDFF is stable with GM" in sec
    assert "conditionally" not in sec.split("| meets")[1].split("\n\n", 1)[1]  # the sentences (not the intro)
    assert sec.count("it meets 6 dB / 30°") == 2 and "does not meet" not in sec
