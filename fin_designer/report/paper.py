"""The paper's design guidelines beside a study's numbers, as rows of one table.

The paper's values are those Clark, Wang, Tan & McKinley (IEEE ICES 2014) report in section IV
for their combined front (read from the paper, as the shipped study's README quotes them);
the study's come from its guidelines.json and front.csv, in display units.
"""

from __future__ import annotations

import numpy as np

SOURCE = "Clark, Wang, Tan & McKinley, IEEE ICES 2014, section IV"

#: Speed window of the paper's front, cm/s (section IV, Fig. 7).
PAPER_SPEED_CM_S = (4.8, 5.8)


def _rng(g: dict, key: str, fmt: str, unit: str = "") -> str:
    """A guideline's range (and median) in its display ``unit``; '-' when the study has none."""
    v = g.get(key)
    if not v or "min" not in v:
        return "-"
    med = f", median {v['median']:{fmt}}" if "median" in v else ""
    return f"{v['min']:{fmt}}-{v['max']:{fmt}}{med}{unit}"


def comparison_rows(guidelines: dict, front: dict) -> list[tuple[str, str, str]]:
    """(quantity, paper, this study) rows; '-' where the study's files do not hold the number."""
    g = guidelines
    speed = front["speed_m_s"] * 100
    eff = front["efficiency"] * 100
    in_window = speed >= PAPER_SPEED_CM_S[0]
    window = (f"{np.nanmin(eff[in_window]):.1f}-{np.nanmax(eff[in_window]):.1f} % ({int(in_window.sum())} designs)"
              if in_window.any() else "no front design that fast")
    ratio = g.get("length_to_height", {})
    power = g.get("power", {})
    share = next((v for k, v in power.items() if k.startswith("share_above")), None)
    rows = [
        ("front size", "-", f"{len(speed)} designs"),
        ("top speed", "5.8 cm/s", f"{speed.max():.2f} cm/s"),
        ("speed range of the front", "4.8-5.8 cm/s", f"{speed.min():.2f}-{speed.max():.2f} cm/s"),
        ("efficiency range of the front", "35-42 %", f"{np.nanmin(eff):.1f}-{np.nanmax(eff):.1f} %"),
        (f"efficiency at >= {PAPER_SPEED_CM_S[0]} cm/s", "35-42 %", window),
        ("fin length L", "6-12 cm", _rng(g, "length_cm", ".2f", " cm")),
        ("length / height", "near 3:1",
         f"mean {ratio['mean']:.2f}, median {ratio['median']:.2f}" if ratio else "-"),
        ("stiffness E", "flexible fins", _rng(g, "modulus_GPa", ".3f", " GPa")),
        ("amplitude A", "high", _rng(g, "amplitude_rad", ".3f", " rad")),
        ("frequency F", "low", _rng(g, "frequency_Hz", ".3f", " Hz")),
        ("damping", "(a coefficient, no range given)", _rng(g, "damping_ratio", ".4f")),
        ("power", "designs at the limit",
         f"median {power['fraction_of_limit_median']:.3f} of {power['max_power_mW']:.3g} mW; "
         f"{share * 100:.1f} % of the front above 95 %" if power and share is not None else "-"),
    ]
    return rows
