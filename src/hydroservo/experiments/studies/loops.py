"""Which compiled loops the report runs, and in which order a cold report compiles them (the first
ones here, the later ones in a second process: :func:`~.reproduction.run_studies`)."""

from __future__ import annotations

from ... import registry
from ...plants.cylinder import PlantParams
from .family import CONTROLLERS as FAMILY_CONTROLLERS
from .plan import CONTROLLERS, VALVE_TAUS, plan

__all__ = ["report_loops", "FIRST_LOOPS", "later_loops"]


def report_loops() -> set:
    """Every compiled loop the report runs, as (controller, plant model) registry names (one
    compiled loop serves a pair's series and metrics-only runs): the planned runs (:func:`plan`),
    and the robustness, fairness and family studies' runs on the paper's plant and the printed
    PID's (``tests/test_report.py`` checks this against the loops a report calls)."""
    loops = {(s.controller, registry.entry_for_plant(s.make_plant()).name) for s in plan()}
    return loops | {(c, "ideal_valve") for c in (*CONTROLLERS, *FAMILY_CONTROLLERS)}


#: The loops the report needs first (the printed PID's, then the main studies' first batches):
#: this process compiles them while :func:`later_loops` are compiled beside it.
FIRST_LOOPS = (("pid", "ideal_valve"), ("fofa", "ideal_valve"), ("lofc", "ideal_valve"))
#: The order a cold report reaches the other loops' plant models in (measured): the servo-valve
#: runs, then the family's new controllers; the second process starts from the last.
_NEED_ORDER = ("servo_valve", "ideal_valve")


def later_loops() -> list[tuple]:
    """The report's other loops (:func:`report_loops` less :data:`FIRST_LOOPS`) as (controller
    name, plant), the latest needed first, so that the second process compiles first what this
    one would reach last."""
    from ...plants.servo_valve import ServoValvePlantParams

    plants = {"ideal_valve": PlantParams(), "servo_valve": ServoValvePlantParams(tau_v=VALVE_TAUS[-1])}
    later = sorted(report_loops() - set(FIRST_LOOPS), key=lambda v: (_NEED_ORDER.index(v[1]), v[0]), reverse=True)
    return [(c, plants[model]) for c, model in later]
