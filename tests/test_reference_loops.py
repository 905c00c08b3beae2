"""The user-style re-implementations in benchmarks/reference_loops.py agree with hs.simulate.

They are written independently of the numba kernels, so agreement to rounding checks both: the
benchmark compares like with like, and the kernels do what the equations and docstrings say.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import hydroservo as hs

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import reference_loops as rl  # noqa: E402

DT = 5e-4
# FOFA on the law-(A14) preset: the benchmark's FofaLaw re-implements (A14), not the default's
# composite law (it refuses the default: test_fofa_law_refuses_the_composite_default).
CONTROLLERS = [hs.FOFA.scaled_paper_law(), hs.LOFC(), hs.PID()]
IDS = [c.name for c in CONTROLLERS]


def _ours(ctrl, duration, disturbance="paper"):
    return hs.simulate(hs.PlantParams(), ctrl, "sine2", duration, DT, seed=0, noise_std=0.0,
                       disturbance=disturbance)


def _check(ours, theirs):
    a = rl.agreement(ours, theirs)
    assert ours.status == "ok"
    assert theirs.x.shape == ours.x.shape and theirs.u.shape == ours.u.shape
    assert a["position"] <= 1e-12, a
    assert a["u"] <= 1e-9, a
    if theirs.x_hat is not None:
        np.testing.assert_allclose(theirs.theta_hat, ours.theta_hat, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("ctrl", CONTROLLERS, ids=IDS)
def test_numpy_loop_agrees(ctrl):
    _check(_ours(ctrl, 1.0), rl.numpy_loop(ctrl, hs.PlantParams(), "sine2", 1.0, DT))


@pytest.mark.parametrize("loop", ["numpy_loop", "control_loop"])
@pytest.mark.parametrize("ctrl", CONTROLLERS, ids=IDS)
def test_agrees_to_rounding_without_disturbance(ctrl, loop):
    """With d = 0 no RK4 stage time enters; what is left are rounding differences (the kernels
    multiply by 1/m and by a precomputed 4βe/Vt, and take |x|^(3/4) and |x|^(1/2) with square
    roots), which FOFA's switching terms carry into u at the 1e-11 V level."""
    if loop == "control_loop":
        pytest.importorskip("control")
    ours = _ours(ctrl, 0.2, disturbance=None)
    theirs = getattr(rl, loop)(ctrl, hs.PlantParams(), "sine2", 0.2, DT, disturbance=None)
    assert np.max(np.abs(theirs.x[:, 0] - ours.x[:, 0])) <= 1e-15  # position [m]
    np.testing.assert_allclose(theirs.x, ours.x, rtol=1e-8, atol=1e-15)
    assert np.max(np.abs(theirs.u - ours.u)) <= 1e-10
    if theirs.x_hat is not None:
        np.testing.assert_allclose(theirs.x_hat, ours.x_hat, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(theirs.theta_hat, ours.theta_hat, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("ctrl", CONTROLLERS, ids=IDS)
def test_python_control_loop_agrees(ctrl):
    pytest.importorskip("control")
    _check(_ours(ctrl, 0.2), rl.control_loop(ctrl, hs.PlantParams(), "sine2", 0.2, DT))


def test_fofa_law_refuses_the_composite_default_and_the_implicit_sampling():
    with pytest.raises(ValueError, match="law \\(A14\\), explicitly sampled, only"):
        rl.make_law(hs.FOFA(), hs.PlantParams())
    with pytest.raises(ValueError, match="st_discretisation = 'implicit'"):
        rl.make_law(hs.FOFA.scaled_paper_law(st_discretisation="implicit"), hs.PlantParams())
