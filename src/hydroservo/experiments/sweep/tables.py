"""The tables of a sweep summary, computed from the stored rows: per case and controller the
runs, completions and steady-error percentiles (:func:`summary_table`), who wins each comparison
(:func:`winners`), and which two factors a map is drawn over (:func:`choose_factors`).

A run whose reference is infeasible for its plant (``feasible = 0``,
:meth:`hydroservo.Scenario.feasibility`) is kept apart: it is counted in ``infeasible``, and in
nothing else: not as a completion, a divergence or an error, not in the percentiles, not in any
comparison. :func:`judged` is the rows that are judged.
"""

from __future__ import annotations

import numpy as np

from ... import registry
from ...status import Status

__all__ = ["STEADY", "summary_table", "winners", "choose_factors", "infeasible", "judged"]

#: The metric the summary ranks by.
STEADY = "steady_max_abs_error"
_KEYS = ("point", "case", "seed_index")


def infeasible(df):
    """Boolean Series: the rows whose reference is infeasible for their plant (none in a store
    written before the ``feasible`` column, where the check was not made)."""
    import pandas as pd

    if "feasible" not in df:
        return pd.Series(False, index=df.index)
    return pd.to_numeric(df["feasible"], errors="coerce") == 0


def judged(df):
    """The rows a controller is judged on: every row but the infeasible ones."""
    return df[~infeasible(df)]


def _failed(df):
    return df["status"] != Status.OK.value


def _score(df):
    """Steady error, +inf where the run did not complete (or has no steady figure)."""
    s = df[STEADY].astype(float).copy()
    s[_failed(df) | s.isna()] = np.inf
    return s


def winners(df):
    """One row per comparison (point, case, seed_index) in which every controller has a row:
    the winning controller (None if none completed) and the factor values. A comparison whose
    reference is infeasible (for every controller alike: the plant is the point's) is none."""
    import pandas as pd

    n_ctrl = df["controller"].nunique()
    df = judged(df)
    d = df.assign(_score=_score(df))
    counts = d.groupby(list(_KEYS))["controller"].transform("size")
    d = d[counts == n_ctrl]
    if d.empty:
        return pd.DataFrame(columns=[*_KEYS, "winner"])
    idx = d.groupby(list(_KEYS))["_score"].idxmin()
    best = d.loc[idx]
    out = best.drop(columns=["_score"]).rename(columns={"controller": "winner"})
    out.loc[~np.isfinite(best["_score"].to_numpy()), "winner"] = None
    return out.reset_index(drop=True)


def summary_table(df):
    """Per (case, controller): runs, infeasible (kept apart), ok, diverged, errors (of the
    feasible runs: ok + diverged + errors = runs − infeasible), median / p95 / worst steady
    error of the completed feasible runs, and best share (comparisons won / comparisons)."""
    import pandas as pd

    w = winners(df)
    rows = []
    order = [c for c in registry.controllers() if c in set(df["controller"])]
    for case in [c for c in ("sine1", "sine2", "p2p") if c in set(df["case"])] + \
            sorted(set(df["case"]) - {"sine1", "sine2", "p2p"}):
        wc = w[w["case"] == case]
        for ctrl in order:
            g_all = df[(df["case"] == case) & (df["controller"] == ctrl)]
            if g_all.empty:
                continue
            g = judged(g_all)
            ok = g[~_failed(g)][STEADY].astype(float).dropna()
            rows.append({
                "case": case, "controller": ctrl, "runs": len(g_all), "infeasible": len(g_all) - len(g),
                "ok": int((~_failed(g)).sum()),
                "diverged": int((_failed(g) & (g["status"] != "error")).sum()),
                "errors": int((g["status"] == "error").sum()),
                "median": float(ok.median()) if len(ok) else np.nan,
                "p95": float(ok.quantile(0.95)) if len(ok) else np.nan,
                "worst": float(ok.max()) if len(ok) else np.nan,
                "best_share": float((wc["winner"] == ctrl).mean()) if len(wc) else np.nan,
            })
    return pd.DataFrame(rows)


def _display(name: str) -> str:
    entry = registry.controllers().get(name)
    return entry.display if entry else name


def _numeric_factors(df, keys) -> list[str]:
    import pandas as pd

    out = []
    for k in keys:
        col = pd.to_numeric(df[k], errors="coerce") if k in df else None
        if col is not None and col.notna().all() and col.nunique() > 1:
            out.append(k)
    return out


def choose_factors(df, keys) -> tuple[str, ...]:
    """The two numeric factors that best separate failed from completed runs (largest
    Kolmogorov-Smirnov statistic between the two groups, infeasible runs left out); the first
    two if none failed."""
    from scipy.stats import ks_2samp

    num = _numeric_factors(df, keys)
    df = judged(df)
    fail = _failed(df).to_numpy()
    if len(num) <= 2 or fail.all() or not fail.any():
        return tuple(num[:2])
    stat = {k: ks_2samp(df[k][fail].astype(float), df[k][~fail].astype(float)).statistic for k in num}
    return tuple(sorted(num, key=lambda k: -stat[k])[:2])
