"""Measurement noise: FOFA with and without adaptation over a few seeds.

Run: python3 examples/noise_and_seeds.py
"""

import numpy as np

import hydroservo as hs

plant = hs.PlantParams()
controllers = {"FOFA": hs.FOFA(), "FOFA, Γ = 0": hs.FOFA(gamma=(0.0, 0.0, 0.0))}
for sigma in (1e-6, 1e-5):
    for label, ctrl in controllers.items():
        errors, stops = [], []
        for seed in range(3):
            res = hs.simulate(plant, ctrl, "sine2", duration=10.0, noise_std=sigma, seed=seed)
            if res.ok:
                errors.append(hs.metrics(res)["steady_max_abs_error"])
            else:
                stops.append(f"seed {seed}: {res.status} at {res.t_stop:.2f} s")
        summary = f"median steady max|e| = {np.median(errors):.2e} m" if errors else "no run completed"
        print(f"σ = {sigma:g} m, {label:12s}: {summary}; stopped: {stops or 'none'}")
