"""How well a closed-loop run excites the parameters θ of eq. (9): :func:`regressor_excitation`."""

from __future__ import annotations

import numpy as np

from .. import _validate as v
from ..errors import ParameterError

__all__ = ["regressor_excitation"]


def regressor_excitation(result, window: float = 10.0) -> dict:
    """How well a closed-loop run excites the parameters θ of eq. (9): persistency of excitation.

    Along any run the plant enforces θᵀΦ = ẋ3 − d (eq. 9), so the three terms θ_i·Φ_i nearly
    cancel whenever jerk and disturbance are small: the regressor is close to collinear along θ
    itself, and the common *scale* of θ is hardly identifiable, whatever the adaptation law.

    Parameters
    ----------
    result : SimulationResult
        A FOFA or LOFC run (it logs Φ, see :attr:`SimulationResult.regressor`).
    window : float
        Final time window [s] over which Φ is taken.

    Returns
    -------
    dict
        ``condition_number`` of the Gram matrix of Ψ = (θ1Φ1, θ2Φ2, θ3Φ3) (true θ), its
        ``weakest_direction`` (unit eigenvector of the smallest eigenvalue, in these scaled
        coordinates) and that direction's ``cos_to_theta_scale`` (|cosine| to (1, 1, 1)/√3, the
        direction that scales all of θ together), and ``r2_phi1_on_phi23``: the R² of Φ1
        regressed on Φ2, Φ3, with the fitted ``coefficients`` beside ``(θ2/θ1, θ3/θ1)``.
    """
    phi = result.regressor
    if phi is None:
        raise ParameterError("result", result.controller, "a FOFA or LOFC run (PID has no regressor)")
    window = v.positive("window", window)
    m = result.t >= result.t[-1] - window
    if m.sum() < 10:
        raise ParameterError("window", window, "a window holding at least 10 samples of the run")
    theta = np.asarray(result.plant.theta)
    psi = phi[m] * theta
    gram = psi.T @ psi / psi.shape[0]
    eigval, eigvec = np.linalg.eigh(gram)
    weakest = eigvec[:, 0] * np.sign(eigvec[:, 0].sum() or 1.0)
    a, b = phi[m][:, 1:], phi[m][:, 0]
    coef, *_ = np.linalg.lstsq(a, b, rcond=None)
    resid = b - a @ coef
    return {
        "condition_number": float(eigval[-1] / eigval[0]),
        "weakest_direction": [float(x) for x in weakest],
        "cos_to_theta_scale": float(abs(weakest.sum()) / np.sqrt(3.0)),
        "r2_phi1_on_phi23": float(1.0 - resid.var() / b.var()),
        "coefficients": [float(c) for c in coef],
        "theta_ratios": [float(-theta[1] / theta[0]), float(-theta[2] / theta[0])],
        "window": window,
    }
