"""Rewrite one marker-delimited block of README.md: the one helper the README generators share
(``scripts/update_readme_report.py``, ``scripts/update_readme_sweep.py``)."""

from __future__ import annotations

from pathlib import Path


def replace_block(readme, start: str, end: str, block: str) -> None:
    """Replace what lies between the markers ``start`` and ``end`` in ``readme`` by ``block``."""
    path = Path(readme)
    text = path.read_text(encoding="utf-8")
    if text.count(start) != 1 or text.count(end) != 1 or text.index(start) > text.index(end):
        raise SystemExit(f"{path}: expected one {start} … {end} block, in that order")
    head, rest = text.split(start, 1)
    _, tail = rest.split(end, 1)
    path.write_text(f"{head}{start}\n{block.rstrip()}\n{end}{tail}", encoding="utf-8")
