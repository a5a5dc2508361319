"""Plots of one swim (matplotlib, imported only when a plot is asked for)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fin_designer.errors import InputError
from fin_designer.fileio import atomic_write_bytes
from fin_designer.ownership import Outputs, figure_kind, figure_metadata
from fin_designer.simulate.result import SwimResult

#: The output kind of a swim plot (fin_designer/ownership.py): recognised by its tag.
SWIM_PLOT = figure_kind("swim-plot", "a swim plot")


def check_plot(path: str | Path, *, inputs=(), force: bool = False) -> Path:
    """Refuse a plot path that is not a .png, is an input, or holds a file fin-designer did not write."""
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise InputError(f"plot file {path} must end in .png")
    return Outputs(inputs, force).file(path, SWIM_PLOT, "--plot")


def plot_swim(result: SwimResult, path: str | Path, *, inputs=(), force: bool = False) -> Path:
    """Draw trajectory, heading, joint angles and servo and fin power vs time into a PNG, atomically.

    ``result`` must carry a series (``swim(..., series=True)``). Axes in cm, deg, mW, s.
    ``inputs``/``force``: see :class:`fin_designer.ownership.Outputs` (:func:`check_plot` checks first).
    """
    path = check_plot(path, inputs=inputs, force=force)
    import io

    import matplotlib.pyplot as plt

    fig = draw_swim(result)
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=110, metadata=figure_metadata(SWIM_PLOT))
    finally:
        plt.close(fig)
    return atomic_write_bytes(path, buf.getvalue())  # an OSError arrives as one ExportError line


def draw_swim(result: SwimResult):
    """The figure :func:`plot_swim` writes (matplotlib, Agg; the caller closes it)."""
    if result.series is None:
        raise InputError("this swim has no time series; run swim(..., series=True) before plotting")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = result.series
    fig, ax = plt.subplots(2, 2, figsize=(11, 7), constrained_layout=True)
    ax[0, 0].plot(s.x_m * 100, s.y_m * 100)
    ax[0, 0].set(xlabel="x (cm)", ylabel="y (cm)", title="centre-of-mass trajectory")
    # equal scales by widening the data limits, not by shrinking the box: a path along y would
    # otherwise squeeze the x axis to a sliver with its tick labels on top of each other
    ax[0, 0].set_aspect("equal", adjustable="datalim")
    ax[0, 1].plot(s.t_s, np.degrees(s.psi_rad))
    ax[0, 1].set(xlabel="t (s)", ylabel="heading psi (deg)", title="heading")
    for k in range(s.q_rad.shape[1]):
        ax[1, 0].plot(s.t_s, np.degrees(s.q_rad[:, k]), label=f"q{k + 1}")
    ax[1, 0].set(xlabel="t (s)", ylabel="joint angle (deg)", title="joint bending angles")
    ax[1, 0].legend(fontsize="small", ncol=s.q_rad.shape[1])
    ax[1, 1].plot(s.t_s, s.shaft_power_W * 1e3, label="servo shaft power tau dtheta0/dt")
    ax[1, 1].plot(s.t_s, s.power_W * 1e3, lw=0.8, label="fin's rate of working (frame of C)")
    ax[1, 1].axhline(0.0, color="0.5", lw=0.5)
    ax[1, 1].axvspan(result.settings.duration_s - result.settings.window_s, result.settings.duration_s,
                     alpha=0.1, label="evaluation window")
    ax[1, 1].set(xlabel="t (s)", ylabel="power (mW)", title="servo and fin power (servo pays the positive part)")
    ax[1, 1].legend(fontsize="small")
    d = result.design
    state = "valid" if result.valid else f"INVALID: {result.failure}"
    fig.suptitle(f"A {d.amplitude_rad:.3g} rad, F {d.frequency_Hz:.3g} Hz, L {d.length_m * 100:.3g} cm, "
                 f"d {d.height_m * 100:.3g} cm, E {d.modulus_Pa * 1e-9:.3g} GPa, zeta {d.damping_ratio:.3g}: "
                 f"{result.speed_m_s * 100:.3g} cm/s, efficiency {result.efficiency:.3g} ({state})")
    return fig
