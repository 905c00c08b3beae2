"""FOFA's observer bound across cylinders (REPORT.md, section 3, after "Other cylinders"): the design
table, the held-out table and the sentences, worded from the stored study
(:mod:`hydroservo.experiments.studies.observer_scaling`, ``observer_scaling.json``), and the data of
its figure."""

from __future__ import annotations

from .cells import fig, row, rule, status_short

__all__ = ["OBSERVER_SCALING_FIGURE", "observer_scaling_section", "observer_scaling_figure_data"]

OBSERVER_SCALING_FIGURE = "observer_scaling.png"
_SETS = {"generated": "generated cylinders (held-out seed)", "published": "published cylinders, reference family"}


def _rule(e: float) -> str:
    return "L = L_default (before)" if e == 0 else f"L = L_default·r_ω^{e:g}"


def _after(block: dict, chosen: float) -> str:
    """The held-out key of the chosen rule (the stored one besides "0.0")."""
    keys = [k for k in block["summaries"] if k != "0.0"]
    return str(chosen) if str(chosen) in keys else keys[0]


def _and(xs) -> str:
    xs = [f"{x:g}" for x in xs]
    return ", ".join(xs[:-1]) + " and " + xs[-1] if len(xs) > 1 else xs[0]


def _shares(xs) -> str:
    return _and([100 * x for x in xs]).replace(" and", " % and").replace(",", " %,") + " %"


def _g(x) -> str:
    return "—" if x is None else f"{x:.2g}"


def _design_table(data: dict) -> str:
    head = ["rule", "nominal: within 1e-5 m", "nominal: completed", "nominal: median max |e| [m]",
            "off-nominal: completed", "noisy: completed", "noisy: p90 max |e| [m]"]
    lines = [row(head), rule(len(head))]
    for e, s in ((float(k), v) for k, v in data["design"]["summaries"].items()):
        n, off, noisy = s["nominal"], s["off-nominal"], s["noisy"]
        name = _rule(e) + (" **(chosen)**" if e == data["chosen"] else "")
        lines.append(row([name, f"{n['within_bar']} of {n['runs']}", f"{n['completed']}", _g(n["median_error"]),
                          f"{off['completed']} of {off['runs']}", f"{noisy['completed']} of {noisy['runs']}",
                          _g(noisy["p90_error"])]))
    return "\n".join(lines)


def _held_out_table(data: dict) -> str:
    head = ["held-out set", "rule", "nominal: within 1e-5 m", "nominal: completed", "nominal: median max |e| [m]",
            "off-nominal: completed", "noisy: p90 max |e| [m]"]
    lines = [row(head), rule(len(head))]
    for name, block in data["held_out"].items():
        for key in ("0.0", _after(block, data["chosen"])):
            s = block["summaries"][key]
            n, off, noisy = s["nominal"], s.get("off-nominal"), s.get("noisy")
            lines.append(row([_SETS.get(name, name), _rule(float(key)), f"{n['within_bar']} of {n['runs']}",
                              f"{n['completed']}", _g(n["median_error"]),
                              "—" if off is None else f"{off['completed']} of {off['runs']}",
                              "—" if noisy is None else _g(noisy["p90_error"])]))
    return "\n".join(lines)


def _label(e: float) -> str:
    return "L of the paper's plant (before)" if e == 0 else rf"L $\times\ r_\omega^{{{e:g}}}$"


def observer_scaling_figure_data(data: dict) -> dict:
    """What :func:`hydroservo.plotting.plot_observer_scaling` draws: the nominal held-out runs of each
    set, before and after."""
    out = {}
    for name, block in data["held_out"].items():
        cases = block["cases"]
        nominal = [i for i, k in enumerate(cases["kind"]) if k == "nominal"]
        out[_SETS.get(name, name)] = {
            _label(float(key)): {"f_h": [cases["f_h"][i] for i in nominal],
                                "error": [block["runs"][key]["error"][i] for i in nominal]}
            for key in ("0.0", _after(block, data["chosen"]))}
    return out


def _worst(block: dict, key: str) -> tuple:
    """(error, reference) of the worst completed nominal run of one rule."""
    runs, cases = block["runs"][key], block["cases"]
    return max((e, r) for e, r, k in zip(runs["error"], cases["reference"], cases["kind"])
               if e is not None and k == "nominal")


def _stops(block: dict, key: str, kind: str) -> tuple:
    """(statuses, masses [kg]) of the runs of ``kind`` that did not complete under one rule."""
    runs, cases = block["runs"][key], block["cases"]
    bad = [(s, m) for s, m, k in zip(runs["status"], cases["m"], cases["kind"]) if k == kind and s != "ok"]
    return sorted({s for s, _ in bad}), [m for _, m in bad]


def observer_scaling_section(data: dict) -> str:
    """The section's Markdown."""
    e, setup = data["chosen"], data["setup"]
    d = {float(k): v for k, v in data["design"]["summaries"].items()}
    before, after = d[0.0]["nominal"], d[e]["nominal"]
    pub_block, gen_block = data["held_out"]["published"], data["held_out"]["generated"]
    pub = pub_block["summaries"]
    pub_after = pub[_after(pub_block, e)]["nominal"]
    gen_b, gen_a = gen_block["summaries"]["0.0"], gen_block["summaries"][_after(gen_block, e)]
    worst, worst_ref = _worst(pub_block, "0.0")
    larger = [x for x in d if x > e]
    trade = (all(d[x]["off-nominal"]["completed"] >= d[e]["off-nominal"]["completed"] for x in larger)
             and all(d[x]["nominal"]["within_bar"] < after["within_bar"] for x in larger))
    statuses, masses = _stops(gen_block, _after(gen_block, e), "off-nominal")
    off = ", ".join(f"{k} × {v:g}" for k, v in setup["off_nominal"].items())
    bar = f"{setup['bar']:.0e}".replace("e-0", "e-") + " m"
    prov = data["provenance"]
    text = [
        f"`FOFA.for_plant` sets the Levant observer's bound L (eq. 16) to the class default × r_ω^{e:g}, r_ω the "
        "plant's ω_h over the paper plant's (`controllers/interface.py::scaled_bound`). Before, L stayed at the "
        "paper plant's, and on references the cylinders table above never used FOFA ended "
        f"{pub['0.0']['nominal']['within_bar']} of {pub['0.0']['nominal']['runs']} feasible family references on "
        f"the published cylinders within {bar} (the worst {_g(worst)} m off, on {worst_ref}). x4 is what the model "
        "term leaves out of the third derivative; with a relative error in θ̂ it grows as θ2·ẏ, θ2 = ω_h² (eq. 10): "
        "as r_ω² for the same reference.",
        "",
        f"The power was chosen among {', '.join(f'{x:g}' for x in data['exponents'])} on a design set of "
        f"{setup['cylinders']} generated cylinders (`hydroservo.experiments.generated_cylinders`, seed "
        f"{setup['design_seed']}: {setup['m'][0]:g}-{setup['m'][1]:g} kg, f_h {setup['f_h'][0]:g}-{setup['f_h'][1]:g} "
        f"Hz), each with sine2 and p2p sized to it, sines from rest of {_shares(setup['sine_shares'])} of a quarter "
        f"stroke at {_and(setup['sine_hz'])} Hz and moves of {_shares(setup['move_shares'])} of it, on the nominal "
        f"plant, on a plant off it ({off}: θ1 × "
        f"{setup['theta1_off_nominal']:g}; the controller designed for the nominal one) and with "
        f"{setup['noise'] * 1e6:g} µm of position noise; {setup['duration']:g} s runs, the final {setup['window']:g} s "
        f"judged. The rule: fewest nominal runs that miss {bar} (or do not complete), then most off-nominal runs "
        "completed, then the noisy runs. Stored by `python -m hydroservo.experiments.studies.observer_scaling "
        f"examples/cylinders/*.toml` ({prov['date']}); `tests/test_observer_scaling.py` re-runs part of it.",
        "",
        _design_table(data),
        "",
        f"On the design set the bound of the paper's plant leaves {before['runs'] - before['within_bar']} nominal runs "
        f"above the bar or stopped, r_ω^{e:g} {after['runs'] - after['within_bar']}: {after['within_bar']} of "
        f"{after['runs']} within it."
        + (" Larger powers complete as many off-nominal runs or more, but let the discrete observer's chattering "
           "through: fewer nominal runs within the bar." if trade and larger else ""),
        "",
        f"**Held out**: the same construction on {setup['cylinders']} other generated cylinders (seed "
        f"{setup['held_out_seed']}, another noise seed), and the reference family of the section above on each "
        "published cylinder (nominal):",
        "",
        _held_out_table(data),
        "",
        f"On the published cylinders' family FOFA now ends {pub_after['within_bar']} of {pub_after['runs']} within "
        f"{bar}. The price is paid where the old bound was ample: on the generated cylinders' nominal runs the "
        f"median error rises from {_g(gen_b['nominal']['median_error'])} to {_g(gen_a['nominal']['median_error'])} m "
        "(on the sized sine2 and p2p of the table above, to the paper plant's own level), and noise passes more: "
        f"the noisy runs' p90 goes from {_g(gen_b['noisy']['p90_error'])} to {_g(gen_a['noisy']['p90_error'])} m, "
        f"where the class default on the paper's plant, at the same noise, ends sine2 and p2p at "
        f"{' and '.join(_g(x) for x in data['paper_noisy']['error'])} m. Off the nominal plant "
        f"{gen_b['off-nominal']['completed']} → {gen_a['off-nominal']['completed']} of {gen_a['off-nominal']['runs']} "
        "runs complete"
        + (f"; the other {len(masses)} stop ({', '.join(map(status_short, statuses))}) on cylinders of "
           f"{min(masses):.0f}-{max(masses):.0f} kg, "
           f"where θ̂1 starts at twice the nominal θ1 and the true one is {setup['theta1_off_nominal']:g} of it: "
           "not solved here." if masses else "."),
        "",
        fig(OBSERVER_SCALING_FIGURE, "FOFA's final-window max |e| on the held-out cylinders' nominal runs against "
            f"their hydraulic natural frequency, with L of the paper's plant (before) and scaled by r_ω^{e:g}."),
    ]
    return "\n".join(text) + "\n"
