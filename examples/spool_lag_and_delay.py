"""What the paper's ideal valve and instantaneous controller hide: a servo valve's spool lag and
one sample of computation delay, for the three controllers, in two batch calls.

Run: python3 examples/spool_lag_and_delay.py
"""

import hydroservo as hs

ctrls = [hs.FOFA(), hs.LOFC(), hs.PID()]
names = [c.name for c in ctrls]

# Spool time constants τv [s]; 0 is the paper's ideal valve. One batch: 3 controllers × 3 plants.
taus = (0.0, 5e-4, 1e-3)
plants = [hs.ServoValvePlantParams(tau_v=tau) for tau in taus for _ in ctrls]
batch = hs.simulate_batch(plants, ctrls * len(taus), "sine2", duration=10.0)
print("steady max |e| [m] on sine2 (final 5 s), by spool time constant:")
for j, tau in enumerate(taus):
    cells = []
    for i, name in enumerate(names):
        k = j * len(ctrls) + i
        e = batch.metrics["steady_max_abs_error"][k]
        cells.append(f"{name} {e:.2e}" if batch.ok[k] else f"{name} stopped ({batch.status[k]})")
    print(f"  τv = {tau * 1e3:3.1f} ms: " + ", ".join(cells))

# One sample of computation delay, on the ideal valve.
batch = hs.simulate_batch(hs.PlantParams(), ctrls * 2, "sine2", duration=10.0, delay_samples=[0] * 3 + [1] * 3)
print("with one sample of computation delay (ratio to none):")
for i, name in enumerate(names):
    e0, e1 = batch.metrics["steady_max_abs_error"][i], batch.metrics["steady_max_abs_error"][i + 3]
    print(f"  {name}: {e0:.2e} m -> {e1:.2e} m (x{e1 / e0:.1f})")
