"""The summary of a sweep store: tables computed from the rows, figures drawn from them, and a
Markdown summary that only formats what was computed.

* :func:`summary_table` — per case and controller: runs, infeasible, completed, diverged,
  errors, the median, 95th percentile and worst steady error (max |e| over the final window)
  of the completed runs, and the share of comparisons it wins.
* A run whose reference is infeasible for its plant (:meth:`hydroservo.Scenario.feasibility`,
  the store's ``feasible`` column) is kept apart: counted as infeasible and in nothing else, so
  no controller is blamed for it (:func:`feasibility_sentence` says how many).
* A *comparison* is one point × case × noise seed with a row for every controller of the
  sweep; the controller with the smallest steady error wins it (a run that diverged or raised
  counts as infinitely bad; a comparison no controller completes has no winner).
* :func:`write_report` — ``SUMMARY.md`` and the figures: steady-error distribution per
  controller, steady error against each factor, failure map over two factors, which controller
  wins where.
* :func:`readme_block` — the summary table and conclusion of docs/robustness.md, regenerated
  from a store by ``PYTHONPATH=src python3 scripts/update_readme_sweep.py STORE``.

The tables are computed in :mod:`.tables`, the figures drawn in :mod:`.figures`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ... import registry
from ...outcomes.results import json_safe
from .figures import log_factors, plot_error_distribution, plot_error_vs_factors, plot_failure_map, plot_win_map
from .tables import (STEADY, _display, _failed, _numeric_factors, choose_factors, infeasible, judged, summary_table,
                     winners)

__all__ = ["summary_table", "winners", "markdown_table", "conclusion", "claim_sentence", "choose_factors",
           "feasibility_sentence", "write_report", "readme_block", "STEADY", "infeasible", "judged"]

def _fmt(x, kind: str = "e") -> str:
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "—"
    return f"{100 * x:.0f} %" if kind == "%" else f"{x:.2e}"


def markdown_table(summary) -> str:
    """The summary as a Markdown table (with an ``infeasible`` column where a run is infeasible)."""
    apart = "infeasible" in summary and bool((summary["infeasible"] > 0).any())
    lines = ["| case | controller | runs |" + (" infeasible (not counted) |" if apart else "")
             + " diverged | errors | median steady \\|e\\| [m] | 95th pct [m] | worst completed [m] | best in |",
             "|---|---|---:|" + ("---:|" if apart else "") + "---:|---:|---:|---:|---:|---:|"]
    for r in summary.to_dict("records"):
        lines.append(f"| {r['case']} | {_display(r['controller'])} | {r['runs']} |"
                     + (f" {r['infeasible']} |" if apart else "") + f" {r['diverged']} | {r['errors']} "
                     f"| {_fmt(r['median'])} | {_fmt(r['p95'])} | {_fmt(r['worst'])} | {_fmt(r['best_share'], '%')} |")
    return "\n".join(lines)


def _counted(summary):
    """``summary`` with an ``infeasible`` column (0 where a table built without one has none)."""
    return summary if "infeasible" in summary else summary.assign(infeasible=0)


def feasibility_sentence(df) -> str:
    """How many runs are infeasible for their plant and kept apart, computed from the rows;
    says so when the store predates the ``feasible`` column."""
    if "feasible" not in df:
        return ("Feasibility was not recorded (a store written before the `feasible` column; `--resume` adds it): "
                "every run is counted.")
    bad = df[infeasible(df)]
    if bad.empty:
        unchecked = int(df["feasible"].isna().sum())
        return ("Every run's reference is feasible for its plant (`hs.feasibility`)"
                + (f", {unchecked} run(s) that could not be built unchecked" if unchecked else "") + ".")
    pairs = bad[["point", "case"]].drop_duplicates()
    limits = bad.drop_duplicates(["point", "case"])["infeasible_limits"].fillna("").str.split(",").explode()
    by_limit = limits[limits != ""].value_counts()
    return (f"{len(bad)} run(s) ({len(pairs)} point × case) ask more than their plant can give (`hs.feasibility`: "
            + ", ".join(f"{k} {n}" for k, n in by_limit.items()) + "): they are kept apart, not counted for or "
            "against any controller.")


def conclusion(df, summary) -> str:
    """Sentences computed from the rows: who wins most often, who diverges, how often."""
    w = winners(df)
    parts = []
    if len(w):
        shares = w["winner"].value_counts(normalize=False)
        total = len(w)
        best = shares.index[0] if len(shares) else None
        if best is not None:
            parts.append(f"Over {total} comparisons (a point × case × noise seed, every controller on the same "
                         f"plant and noise), {_display(best)} has the smallest steady error in "
                         f"{100 * shares.iloc[0] / total:.0f} % of them"
                         + "".join(f", {_display(c)} in {100 * n / total:.0f} %" for c, n in shares.iloc[1:].items())
                         + (f"; no controller completes {int(w['winner'].isna().sum())}" if w["winner"].isna().any()
                            else "") + ".")
    by_ctrl = _counted(summary).groupby("controller")[["runs", "infeasible", "diverged", "errors"]].sum()
    for ctrl in [c for c in registry.controllers() if c in by_ctrl.index]:
        r = by_ctrl.loc[ctrl]
        n = int(r["runs"] - r["infeasible"])
        if n == 0:
            parts.append(f"{_display(ctrl)} has no feasible run.")
            continue
        parts.append(f"{_display(ctrl)} does not complete {int(r['diverged'] + r['errors'])} of its "
                     f"{n} {'feasible ' if r['infeasible'] else ''}runs ({100 * (r['diverged'] + r['errors']) / n:.1f} %).")
    return " ".join(parts)


def claim_sentence(df, summary, factors) -> str:
    """What the sweep says about a robustness claim, computed: the controller that wins most
    comparisons, how often it fails against the others, and where its failures concentrate
    (median of each of ``factors`` among its failed runs, relative to the sweep's median)."""
    w = winners(df)
    if not len(w) or w["winner"].dropna().empty:
        return ""
    best = w["winner"].value_counts().index[0]
    fail = _counted(summary).groupby("controller")[["runs", "infeasible", "diverged", "errors"]].sum()
    rate = (fail["diverged"] + fail["errors"]) / (fail["runs"] - fail["infeasible"])  # of the feasible runs
    others = [c for c in rate.index if c != best]
    def versus(c) -> str:  # each comparison said as it is
        word = "more often than" if rate[best] > rate[c] else "less often than" if rate[best] < rate[c] \
            else "as often as"
        return f"{word} {_display(c)} ({100 * rate[c]:.1f} %)"

    lead = "yet it fails" if any(rate[best] > rate[c] for c in others) else "and it fails"
    text = (f"On the claim of robustness: {_display(best)} wins the most comparisons over this envelope, "
            f"{lead} to complete {100 * rate[best]:.1f} % of its runs, " + " and ".join(versus(c) for c in others) + ".")
    df = judged(df)
    g = df[(df["controller"] == best) & _failed(df)]
    num = [k for k in factors if k in _numeric_factors(df, factors)]
    if len(g) and num:
        text += (" Its failures concentrate at " + " and ".join(
            f"{k} (median {float(g[k].astype(float).median()) / float(df[k].astype(float).median()):.2f} × the "
            f"sweep's median)" for k in num) + ".")
    return text


def write_report(store, out, failure_factors=None) -> Path:
    """Write ``SUMMARY.md``, ``summary.json`` and the figures of a sweep store into ``out``."""
    from ...errors import ConfigError
    from ..store import load_sweep

    df = load_sweep(store)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    keys = json.loads(df.attrs["factor_keys"])
    if failure_factors is not None:
        for k in failure_factors:
            if k not in _numeric_factors(df, keys):
                raise ConfigError(f"--failure-factors: {k!r} is not a numeric factor of this sweep; allowed: "
                                  + ", ".join(_numeric_factors(df, keys)))
    pair = tuple(failure_factors) if failure_factors else choose_factors(df, keys)
    summary = summary_table(df)
    shown = judged(df)  # the figures show the runs a controller is judged on
    shown.attrs.update(df.attrs)
    figures = [("error_distribution.png", "Steady-error distribution per controller")]
    plot_error_distribution(shown, out / figures[0][0])
    if plot_error_vs_factors(shown, keys, out / "error_vs_factors.png"):
        figures.append(("error_vs_factors.png", "Steady error against each factor"))
    if len(pair) == 2:
        logs = log_factors(df, keys)
        plot_failure_map(shown, *pair, out / "failure_map.png", log=logs)
        plot_win_map(shown, *pair, out / "win_map.png", log=logs)
        figures += [("failure_map.png", f"Failures over {pair[0]} and {pair[1]}"),
                    ("win_map.png", f"Which controller wins where ({pair[0]} × {pair[1]})")]
    n_total = int(df.attrs.get("n_runs", len(df)))
    lines = [f"# Sweep {df.attrs.get('name')!s}", "",
             f"{len(df)} of {n_total} runs stored (hydroservo {df.attrs.get('hydroservo_version')}, sweep file "
             f"{df.attrs.get('source')}). Steady error = max |e| over the final "
             f"window of each completed run; a run that diverged or raised is counted apart.", "",
             markdown_table(summary), "", feasibility_sentence(df), "", conclusion(df, summary), "",
             claim_sentence(df, summary, pair), ""]
    for name, caption in figures:
        lines += [f"## {caption}", "", f"![{caption}]({name})", ""]
    lines += ["## Sweep file", "", "```toml", df.attrs.get("sweep_text", "").rstrip(), "```", ""]
    path = out / "SUMMARY.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    (out / "summary.json").write_text(json.dumps(
        {"factors": list(pair), "summary": summary.replace({np.nan: None}).to_dict("records")}, indent=1) + "\n",
        encoding="utf-8")
    return path


def fingerprint(base: dict) -> str:
    """A short hash of a sweep's base fields (``Sweep.base_fields``, as a store's meta ``base``
    records them): equal fingerprints, the same plant and controllers."""
    import hashlib

    text = json.dumps(json_safe(base), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:12]


def readme_block(store, figure: str | None = None) -> str:
    """The README's sweep section body: table, computed conclusion and a figure link."""
    from ..store import load_sweep

    df = load_sweep(store)
    summary = summary_table(df)
    pair = choose_factors(df, json.loads(df.attrs["factor_keys"]))
    base = df.attrs.get("base")
    ran = ("" if base is None else
           f"; controllers and plant fingerprint `{fingerprint(json.loads(base))}` (`Sweep.base_fields`)")
    text = [f"Sweep `{df.attrs.get('name')}` ({len(df)} runs, hydroservo {df.attrs.get('hydroservo_version')}"
            f"{ran}):", "",
            markdown_table(summary), "", feasibility_sentence(df), "", conclusion(df, summary), "",
            claim_sentence(df, summary, pair)]
    if figure:
        text += ["", f"![steady-error distribution]({figure})"]
    return "\n".join(text) + "\n"
