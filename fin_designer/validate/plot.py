"""Simulated against measured speed (matplotlib, imported only when a plot is asked for)."""

from __future__ import annotations

import io

import numpy as np

from fin_designer.ownership import figure_kind, figure_metadata
from fin_designer.validate.compare import Comparison

#: The output kind of the plot (fin_designer/ownership.py): recognised by its tag.
VALIDATION_PLOT = figure_kind("validation-plot", "a validation plot")


def plot_bytes(base: Comparison, fitted: Comparison | None = None) -> bytes:
    """PNG bytes: measured mean (error bars: trial sd) against simulated speed, cm/s, with y = x.

    ``fitted`` adds the same fins on the fitted profile. Rendered in memory so the caller writes
    the file atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 5.2), constrained_layout=True)
    top = 0.0
    series = [(base, "o", f"profile {base.robot.name}")]
    if fitted is not None:
        series.append((fitted, "s", f"fitted profile {fitted.robot.name}"))
    for comp, marker, label in series:
        sim = np.array([r.simulated_m_s for r in comp.rows]) * 100
        meas = np.array([r.measured_mean_m_s for r in comp.rows]) * 100
        sd = np.nan_to_num(np.array([r.measured_sd_m_s for r in comp.rows]) * 100)
        ok = np.isfinite(sim)
        ax.errorbar(sim[ok], meas[ok], yerr=sd[ok], fmt=marker, capsize=3, label=label)
        for r, x, y in zip(comp.rows, sim, meas):
            if np.isfinite(x):
                ax.annotate(r.name, (x, y), textcoords="offset points", xytext=(5, 4), fontsize="small")
        top = max(top, np.nanmax(np.concatenate([sim[ok], meas + sd])) if ok.any() else np.nanmax(meas + sd))
    top *= 1.1
    ax.plot([0, top], [0, top], "k--", lw=0.8, label="y = x")
    ax.set(xlim=(0, top), ylim=(0, top), aspect="equal", xlabel="simulated speed (cm/s)",
           ylabel="measured speed (cm/s), mean +- sd of trials")
    ax.set_title(("SYNTHETIC " if base.trials.synthetic else "") + "tank trials vs model")
    ax.legend(fontsize="small", loc="upper left")
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=110, metadata=figure_metadata(VALIDATION_PLOT))
    finally:
        plt.close(fig)
    return buf.getvalue()
