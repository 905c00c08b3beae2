"""A user-defined reference and disturbance: a smooth ramp against a load force.

Run: python3 examples/custom_reference_and_disturbance.py
"""

import numpy as np

import hydroservo as hs


def ramp(t):
    """x = 0.1·(t − (1 − e^(−2t))/2): starts at rest, then a 0.1 m/s ramp; analytic derivatives."""
    e = np.exp(-2.0 * t)
    return 0.1 * (t - (1.0 - e) / 2.0), 0.1 * (1.0 - e), 0.2 * e, -0.4 * e


load = hs.Disturbance(force=lambda t: 200.0 * np.sin(0.5 * t))  # L(t) of eq. (1) [N]
res = hs.simulate(hs.PlantParams(), hs.FOFA(), ramp, duration=5.0, disturbance=load)
m = hs.metrics(res)
print(res.message, f"max|e| = {m['max_abs_error']:.2e} m, max|P_L| = {np.abs(res.x[:, 2]).max() / 1e6:.2f} MPa")
