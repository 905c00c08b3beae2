"""FOFA on the paper's case 2, with its baselines: the API in twenty lines.

Run: python3 examples/quickstart.py
"""

import hydroservo as hs

plant = hs.PlantParams()  # Section 4 values, B = 100 N·s/m
print("true θ of eq. (10):", plant.theta)

for ctrl in (hs.FOFA(), hs.LOFC(), hs.PID(), hs.FOFA.paper_literal()):
    res = hs.simulate(plant, ctrl, hs.reference("sine2"), duration=20.0, dt=5e-4, seed=0)
    m = hs.metrics(res)
    steady = "n/a (stopped)" if m["steady_max_abs_error"] is None else f"{m['steady_max_abs_error']:.2e} m"
    print(f"{ctrl.name:5s} {res.message:<60.60s} max|e| = {m['max_abs_error']:.2e} m, steady = {steady}")

res = hs.simulate(plant, hs.FOFA(), "sine2")
res.plot("tracking", path="fofa_sine2_tracking.png")
res.to_csv("fofa_sine2.csv")
print("wrote fofa_sine2_tracking.png and fofa_sine2.csv")
