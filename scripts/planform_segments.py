"""How coarse are the model's segments for a printed planform? Swims one straight-edged outline (the
export's: through the 5-segment centre heights, continued to the ends) on 5, 10, 20 and 40
segments, beside a rectangle's own change with the segment count.

    .venv/bin/python scripts/planform_segments.py
"""
import numpy as np, msgspec
from fin_designer.robot import load_robot
from fin_designer.simulate import swim_batch
base = load_robot()
A, F, L, E, Z = 0.2, 1.8, 0.10, 0.8e9, 0.1
for root, tip in ((0.05, 0.05), (0.03, 0.05), (0.05, 0.03)):
    out = []
    for n in (5, 10, 20, 40):
        r = msgspec.structs.replace(base, n_segments=n)
        c = (np.arange(n) + 0.5) / n
        # the straight outline through the 5-segment centres, continued to the ends: span at x/L = c
        c5 = (np.arange(5) + 0.5) / 5
        d5 = root + (tip - root) * np.arange(5) / 4
        slope = (d5[-1] - d5[0]) / (c5[-1] - c5[0])
        h = d5[0] + slope * (c - c5[0])
        res = swim_batch(np.array([[A, F, L, h.max(), E, Z]]), r, heights_m=h[None, :])
        out.append((n, res.speed_m_s[0] * 100, res.efficiency[0] * 100, res.power_W[0] * 1e3))
    print(f"root {root*100:.0f} cm tip {tip*100:.0f} cm: " + "; ".join(f"N={n}: {s:.3f} cm/s {e:.2f} % {p:.3f} mW" for n, s, e, p in out))
