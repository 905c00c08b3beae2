"""Regenerate the Pareto block of docs/robustness.md from the stored fronts.

Run: PYTHONPATH=src python3 scripts/update_docs_pareto.py [--data FILE.json] [--page docs/robustness.md]

Draws docs/figures/pareto_fronts.png (:func:`hydroservo.plotting.plot_pareto_fronts`) and replaces the
text between the page's ``<!-- pareto-knees:start -->`` and ``<!-- pareto-knees:end -->`` markers with
:func:`hydroservo.report.sections.pareto.docs_block` of the stored record: nothing in that block is
typed by hand. The fronts themselves are searched by
``python3 -m hydroservo.experiments.studies.pareto --search``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from readme_block import link_from, replace_block

from hydroservo.experiments.studies import pareto
from hydroservo.report.figures import pareto_jobs, render
from hydroservo.report.sections.pareto import docs_block

ROOT = Path(__file__).resolve().parents[1]
START, END = "<!-- pareto-knees:start -->", "<!-- pareto-knees:end -->"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(pareto.FRONTS_PATH), help="the stored fronts")
    ap.add_argument("--page", default=str(ROOT / "docs" / "robustness.md"))
    args = ap.parse_args()
    rec = pareto.study(args.data)
    figdir = ROOT / "docs" / "figures"
    name = render(pareto_jobs(rec), figdir, workers=1)[0]
    replace_block(args.page, START, END, docs_block(rec, figure=link_from(args.page, figdir / name)))
    print(f"updated {args.page} and {figdir / name} from {args.data}")


if __name__ == "__main__":
    main()
