"""Regenerate the README's headline block ("What the reproduction finds") from a report.

Run: PYTHONPATH=src python3 scripts/update_readme_report.py [RESULTS_DIR]   (default: results)

RESULTS_DIR is the output of ``hydroservo reproduce --out RESULTS_DIR``. The script copies its
sine-2 error-comparison figure to docs/figures/ and replaces the text between the README's
``<!-- report-summary:start -->`` and ``<!-- report-summary:end -->`` markers with
:func:`hydroservo.report.readme.readme_block` of its ``metrics.json``. Nothing in that block is
typed by hand.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

from readme_block import replace_block

from hydroservo.report.readme import END, START, readme_block

ROOT = Path(__file__).resolve().parents[1]
FIGURE = "default_sine2_error_comparison.png"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", nargs="?", default=str(ROOT / "results"))
    ap.add_argument("--readme", default=str(ROOT / "README.md"))
    args = ap.parse_args()
    results = Path(args.results)
    data = json.loads((results / "metrics.json").read_text(encoding="utf-8"))
    figure = ROOT / "docs" / "figures" / FIGURE
    figure.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(results / "figures" / FIGURE, figure)
    block = readme_block(data, figure=str(figure.relative_to(ROOT)))
    replace_block(args.readme, START, END, block)
    print(f"updated {args.readme} from {results / 'metrics.json'}")


if __name__ == "__main__":
    main()
