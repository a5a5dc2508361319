"""Does the taper front's lead survive a finer model? Takes the most efficient design at or above
5.7 cm/s of each shipped front (studies/paper, a rectangle; studies/taper, an expanding planform)
and swims its printed outline (straight edges through the 5 segment-centre heights, continued to
the ends, as the export draws it) on 5, 10, 20 and 40 segments.

    .venv/bin/python scripts/taper_vs_rectangle.py
"""
import csv

import msgspec
import numpy as np

from fin_designer.robot import load_robot
from fin_designer.simulate import swim_batch

SPEED_M_S = 0.057
base = load_robot()


def best(study):
    rows = [r for r in csv.DictReader(ln for ln in open(f"studies/{study}/front.csv") if not ln.startswith("#"))]
    rows = [r for r in rows if float(r["speed_m_s"]) >= SPEED_M_S]
    r = max(rows, key=lambda r: float(r["efficiency"]))
    genes = [float(r[k]) for k in ("amplitude_rad", "frequency_Hz", "length_m", "height_m", "modulus_Pa", "damping_ratio")]
    d5 = np.array([float(r.get(f"height_{i}_m") or r["height_m"]) if i > 1 else float(r["height_m"]) for i in range(1, 6)])
    return genes, d5, float(r["speed_m_s"]), float(r["efficiency"])


for study in ("paper", "taper"):
    genes, d5, v, e = best(study)
    A, F, L, _, E, Z = genes
    print(f"{study}: A {A:.3f} rad, F {F:.3f} Hz, L {L * 100:.2f} cm, heights {', '.join(f'{h * 100:.2f}' for h in d5)} cm, "
          f"E {E * 1e-9:.3f} GPa; front.csv {v * 100:.3f} cm/s {e * 100:.2f} %")
    c5 = (np.arange(5) + 0.5) / 5
    slope = (d5[-1] - d5[0]) / (c5[-1] - c5[0])
    for n in (5, 10, 20, 40):
        c = (np.arange(n) + 0.5) / n
        h = d5 if n == 5 else d5[0] + slope * (c - c5[0])  # N = 5: the study's own heights
        res = swim_batch(np.array([[A, F, L, h[0], E, Z]]), msgspec.structs.replace(base, n_segments=n),
                         heights_m=h[None, :])
        print(f"  N={n:2d}: {res.speed_m_s[0] * 100:.3f} cm/s, {res.efficiency[0] * 100:.2f} %, "
              f"{res.power_W[0] * 1e3:.3f} mW (limit {base.max_power_W * 1e3:.2f})")
