"""The report's interactive charts (Plotly figures; display units: cm/s, %, mW, cm, GPa, mm).

Every chart is drawn as SVG (no WebGL), so the page renders the same in any browser, including
headless ones without a GPU. Figure numbers are the paper's (Clark et al. 2014).
"""

from __future__ import annotations

import numpy as np

from fin_designer.design import DISPLAY_UNITS, GENE_LABELS, GENE_NAMES
from fin_designer.simulate.evaluate import metric_label, shown

TEMPLATE = "plotly_white"
_GENE_LABELS = GENE_LABELS
_DISPLAY = tuple(DISPLAY_UNITS[g].factor for g in GENE_NAMES)
_E = DISPLAY_UNITS["modulus_Pa"]
FRONT_COLOR = "#d62728"
CLOUD_COLOR = "rgba(120,120,120,0.35)"

HOVER = ("<b>design %{customdata[0]}</b><br>speed %{customdata[10]:.3f} cm/s, efficiency %{customdata[9]:.2f} %<br>"
         "{objectives}power %{customdata[7]:.4f} mW = %{customdata[8]:.3f} of the limit<br>"
         "A %{customdata[1]:.4f} rad, F %{customdata[2]:.4f} Hz<br>"
         "L %{customdata[3]:.3f} cm, d %{customdata[4]:.3f} cm<br>"
         "E %{customdata[5]:.4f} GPa, zeta %{customdata[6]:.4f}<extra>front</extra>")


def _go():
    import plotly.graph_objects as go

    return go


def hover_data(front: dict, limit_W: float | None) -> np.ndarray:
    """customdata rows for the front: index, six genes in display units, power mW, fraction, eff %,
    speed cm/s."""
    n = len(front["speed_m_s"])
    genes = [front[g] * s for g, s in zip(GENE_NAMES, _DISPLAY)]
    frac = front["power_W"] / limit_W if limit_W else np.full(n, np.nan)
    return np.column_stack([np.arange(n), *genes, shown("power_W", front["power_W"]), frac,
                            shown("efficiency", front["efficiency"]), shown("speed_m_s", front["speed_m_s"])])


def front_axes(front: dict, objectives=None):
    """The (x, y) registered objectives Fig. 7 draws: the study's first two when front.csv has
    their columns, else speed and efficiency (a study from before its objective was stored)."""
    from fin_designer.optimize.problem import DEFAULT_OBJECTIVES, objectives_of

    chosen = objectives_of(tuple(objectives or DEFAULT_OBJECTIVES)[:2])
    if not all(o.field in front for o in chosen):
        chosen = objectives_of(DEFAULT_OBJECTIVES)
    return chosen[0], chosen[1]


def _objective_layout(fig, title: str) -> None:
    fig.update_layout(template=TEMPLATE, title=title, margin=dict(l=60, r=20, t=50, b=50), height=430,
                      xaxis_title=metric_label("speed_m_s"), yaxis_title=metric_label("efficiency"), hovermode="closest",
                      legend=dict(orientation="h", y=-0.2))


def fig_front(front: dict, named: dict[str, int], limit_W: float | None, min_speed_m_s: float | None,
              objectives=None, n_front: int | None = None, distance: dict[str, float] | None = None):
    """Fig. 7: the combined front in the study's first two ``objectives`` (registered names;
    default speed and efficiency), one marker per front.csv row, colour = power / limit, every
    named fin as a labelled arrow and, with speed on the x axis, the minimum-speed cut dashed.

    ``front`` may hold, after its first ``n_front`` rows (the front), the rows of named fins taken
    from near the front (select's tolerance); they are drawn as diamonds, and each label of a fin
    off the front says its ``distance`` from it (a fraction, select's front_distance)."""
    go = _go()
    xo, yo = front_axes(front, objectives)
    n = len(front["speed_m_s"]) if n_front is None else n_front
    x_all, y_all = front[xo.field] * xo.scale, front[yo.field] * yo.scale
    cd_all = hover_data(front, limit_W)
    x, y, cd = x_all[:n], y_all[:n], cd_all[:n]
    distance = distance or {}
    extra = "".join(f"{o.display} %{{{axis}:.4g}}" + (f" {o.unit}" if o.unit else "") + "<br>"
                    for o, axis in ((xo, "x"), (yo, "y")) if o.field not in ("speed_m_s", "efficiency"))
    marker = dict(size=6, line=dict(width=0))
    if limit_W:
        marker.update(color=cd[:, 8], colorscale="Viridis", cmin=0.0, cmax=1.0,
                      colorbar=dict(title=dict(text="power /<br>limit"), thickness=12))
    else:
        marker.update(color=FRONT_COLOR)
    fig = go.Figure(go.Scatter(x=x, y=y, mode="markers", name="front", marker=marker, customdata=cd,
                               hovertemplate=HOVER.replace("{objectives}", extra)))
    near = [i for i in named.values() if i >= n]
    if near:
        fig.add_trace(go.Scatter(x=x_all[near], y=y_all[near], mode="markers", name="named fin near the front",
                                 marker=dict(symbol="diamond", size=11, color="white",
                                             line=dict(width=2, color="black")),
                                 customdata=cd_all[near],
                                 hovertemplate=HOVER.replace("{objectives}", extra).replace(
                                     "<extra>front</extra>", "<extra>near the front</extra>")))
    for k, (name, i) in enumerate(named.items()):
        d = distance.get(name, 0.0)
        text = f"<b>{name}</b>" + ("" if i < n and not d else f" ({d:.1%} from the front)")
        fig.add_annotation(x=x_all[i], y=y_all[i], text=text, showarrow=True, arrowhead=2,
                           ax=35, ay=-30 - 22 * (k % 2), bgcolor="white", bordercolor="black", borderwidth=1)
    if min_speed_m_s and xo.field == "speed_m_s":
        # the cut's label above the plot, so it never sits on the y axis' tick labels
        fig.add_vline(x=min_speed_m_s * xo.scale, line=dict(dash="dash", color="black", width=1))
        fig.add_annotation(x=min_speed_m_s * xo.scale, y=1.0, yref="paper", yanchor="bottom", xanchor="left",
                           showarrow=False, text=f"named fins only at >= {min_speed_m_s * xo.scale:g} {xo.unit}")
    limit = f", power limit {shown('power_W', limit_W):.3g} mW" if limit_W else ""
    _objective_layout(fig, f"Fig. 7: combined Pareto front ({len(x)} designs{limit})<br>"
                           "<sup>click a point for its card; diamonds: named fins from near the front</sup>")
    fig.update_layout(xaxis_title=xo.label, yaxis_title=yo.label)
    # the title left and low enough that plotly's toolbar (top right) never covers it
    fig.update_layout(height=640, title=dict(x=0.0, xanchor="left", y=0.98, yanchor="top"),
                      margin=dict(l=60, r=60, t=100, b=50), modebar=dict(orientation="v"))
    return fig


def fig_power(front: dict, cloud, limit_W: float | None):
    """Power against speed, the power limit as a line: which designs sit at the limit."""
    go = _go()
    fig = go.Figure()
    if cloud is not None:
        fig.add_trace(go.Scatter(x=shown("speed_m_s", cloud.columns["speed_m_s"]),
                                 y=shown("power_W", cloud.columns["power_W"]), mode="markers",
                                 name="feasible designs", marker=dict(size=3, color=CLOUD_COLOR), hoverinfo="skip"))
    fig.add_trace(go.Scatter(x=shown("speed_m_s", front["speed_m_s"]), y=shown("power_W", front["power_W"]),
                             mode="markers", name="front",
                             marker=dict(size=4, color=FRONT_COLOR),
                             hovertemplate="speed %{x:.3f} cm/s<br>power %{y:.4f} mW<extra>front</extra>"))
    if limit_W:
        fig.add_hline(y=shown("power_W", limit_W), line=dict(dash="dash", color="black", width=1),
                      annotation_text=f"power limit {shown('power_W', limit_W):.3g} mW", annotation_position="top left")
    fig.update_layout(template=TEMPLATE, title="Power against speed (the constraint)", height=430,
                      margin=dict(l=60, r=20, t=50, b=50), xaxis_title=metric_label("speed_m_s"),
                      yaxis_title=metric_label("power_W"),
                      legend=dict(orientation="h", y=-0.2))
    return fig


def fig_feasible(front: dict, cloud):
    """Fig. 8: every feasible design (or a uniform sample of them) with the front on top."""
    go = _go()
    fig = go.Figure()
    if cloud is not None:
        label = f"feasible designs ({len(cloud.columns['speed_m_s']):,} of {cloud.n_total:,})" if cloud.sampled \
            else f"feasible designs ({cloud.n_total:,})"
        fig.add_trace(go.Scatter(x=shown("speed_m_s", cloud.columns["speed_m_s"]),
                                 y=shown("efficiency", cloud.columns["efficiency"]),
                                 mode="markers", name=label, marker=dict(size=3, color=CLOUD_COLOR), hoverinfo="skip"))
    fig.add_trace(go.Scatter(x=shown("speed_m_s", front["speed_m_s"]), y=shown("efficiency", front["efficiency"]),
                             mode="markers", name="front",
                             marker=dict(size=4, color=FRONT_COLOR),
                             hovertemplate="speed %{x:.3f} cm/s<br>efficiency %{y:.2f} %<extra>front</extra>"))
    _objective_layout(fig, "Fig. 8: all feasible designs" if cloud is not None
                      else "Fig. 8: the front only (no study.sqlite: every feasible design needs the store)")
    return fig


def fig9_length(front: dict):
    """Fig. 9: fin length against each objective over the front."""
    go = _go()
    from plotly.subplots import make_subplots

    fig = make_subplots(rows=1, cols=2, horizontal_spacing=0.12)
    L = DISPLAY_UNITS["length_m"].show(front["length_m"])
    for col, key in enumerate(("speed_m_s", "efficiency"), 1):
        label = metric_label(key)
        fig.add_trace(go.Scatter(x=L, y=shown(key, front[key]), mode="markers", marker=dict(size=4, color="#1f77b4"),
                                 showlegend=False, hovertemplate="L %{x:.3f} cm<br>" + label + " %{y:.3f}<extra></extra>"),
                      row=1, col=col)
        fig.update_xaxes(title_text="fin length L (cm)", row=1, col=col)
        fig.update_yaxes(title_text=label, row=1, col=col)
    fig.update_layout(template=TEMPLATE, title="Fig. 9: fin length against speed and efficiency (front)",
                      height=380, margin=dict(l=60, r=20, t=50, b=50))
    return fig


def fig10_parallel(front: dict, lower, upper, bins: int = 8):
    """Fig. 10: parallel coordinates of the front's genes scaled to [0, 1] within their bounds.

    Drawn as line traces (SVG), one per speed band of equal width, coloured slow (dark) to fast
    (yellow); each design is one polyline across the six genes.
    """
    go = _go()
    from plotly.colors import sample_colorscale

    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    genes, labels = np.column_stack([front[g] for g in GENE_NAMES]), list(_GENE_LABELS)
    tips = sorted((k for k in front if k.startswith("modulus_") and k[8:-3].isdigit() and k.endswith("_Pa")),
                  key=lambda k: int(k[8:-3]))
    if tips:  # a graded front: the root's E in the modulus axis, the tip's beside it
        e = GENE_NAMES.index("modulus_Pa")
        genes = np.column_stack([genes, front[tips[-1]]])
        lo, hi = np.append(lo, lo[e]), np.append(hi, hi[e])
        labels[e] = "E root (GPa)"
        labels.append("E tip (GPa)")
    u = (genes - lo) / (hi - lo)
    speed = shown("speed_m_s", front["speed_m_s"])
    edges = np.linspace(speed.min(), speed.max(), bins + 1) if np.ptp(speed) > 0 else np.array([speed.min()] * 2)
    band = np.clip(np.searchsorted(edges, speed, side="right") - 1, 0, len(edges) - 2)
    colors = sample_colorscale("Viridis", list(np.linspace(0, 1, len(edges) - 1)))
    fig = go.Figure()
    axis = list(range(u.shape[1]))
    for b in range(len(edges) - 1):
        rows = u[band == b]
        if not len(rows):
            continue
        xs, ys = [], []
        for r in rows:
            xs += axis + [None]
            ys += r.tolist() + [None]
        fig.add_trace(go.Scatter(x=xs, y=ys, mode="lines", line=dict(width=0.8, color=colors[b]), opacity=0.6,
                                 name=f"{edges[b]:.2f}-{edges[b + 1]:.2f} cm/s ({len(rows)})", hoverinfo="skip"))
    fig.update_layout(template=TEMPLATE, title="Fig. 10: front genes scaled to their bounds (colour: speed band)",
                      height=400, margin=dict(l=60, r=20, t=50, b=50),
                      xaxis=dict(tickmode="array", tickvals=axis, ticktext=labels),
                      yaxis=dict(title="0 = lower bound, 1 = upper", range=[-0.03, 1.03]))
    return fig


def fig6_calibration(cal, named_cores: dict[str, tuple[float, float]]):
    """Fig. 6: specimen modulus (mean +- std) against core thickness, the fitted curve over the
    calibrated range, and the snapped core of each named fin. ``named_cores``: name -> (mm, GPa)."""
    go = _go()
    fig = go.Figure()
    grid = np.linspace(cal.t_inner_min_m, cal.t_inner_max_m, 200)
    fig.add_trace(go.Scatter(x=grid * 1e3, y=_E.show(np.asarray(cal.modulus_at(grid))), mode="lines",
                             name=f"{cal.kind} fit", line=dict(width=2, color="#1f77b4"),
                             hovertemplate="t_inner %{x:.3f} mm<br>E %{y:.4f} GPa<extra>fit</extra>"))
    if cal.specimens:
        fig.add_trace(go.Scatter(x=[s.t_inner_m * 1e3 for s in cal.specimens], y=[_E.show(s.E_Pa) for s in cal.specimens],
                                 error_y=dict(type="data", array=[_E.show(s.E_std_Pa) for s in cal.specimens]),
                                 mode="markers", name="specimen mean +- std", marker=dict(color="black", size=7),
                                 text=[s.specimen for s in cal.specimens],
                                 hovertemplate="%{text}: t_inner %{x:.3f} mm<br>E %{y:.4f} GPa<extra></extra>"))
    if named_cores:
        same: dict[tuple[float, float], list[str]] = {}  # fins sharing one core get one label
        for name, core in named_cores.items():
            same.setdefault(core, []).append(name)
        fig.add_trace(go.Scatter(x=[c[0] for c in same], y=[c[1] for c in same], mode="markers+text",
                                 text=[", ".join(v) for v in same.values()], textposition="top left",
                                 name="named fins (snapped core)",
                                 marker=dict(symbol="diamond", size=10, color=FRONT_COLOR),
                                 hovertemplate="%{text}: %{x:.3f} mm, %{y:.4f} GPa<extra></extra>"))
    fig.update_layout(template=TEMPLATE, title=f"Fig. 6: printer calibration ({cal.total_thickness_m * 1e3:.3g} mm "
                      f"laminate, {cal.layer_pitch_m * 1e6:.0f} um layers)", height=400,
                      margin=dict(l=60, r=20, t=50, b=50), xaxis_title="core (VeroWhitePlus) thickness t_inner (mm)",
                      yaxis_title="effective modulus E (GPa)", legend=dict(orientation="h", y=-0.2))
    return fig


def fig_compare(fronts, labels):
    """Two (or more) studies' fronts, speed against efficiency, one trace each (the comparison of
    :mod:`fin_designer.optimize.compare`)."""
    go = _go()
    fig = go.Figure()
    for k, (front, label) in enumerate(zip(fronts, labels)):
        order = np.argsort(front["speed_m_s"])
        fig.add_trace(go.Scatter(x=front["speed_m_s"][order] * 100, y=front["efficiency"][order] * 100,
                                 mode="lines+markers", name=label, marker=dict(size=4),
                                 hovertemplate="speed %{x:.3f} cm/s<br>efficiency %{y:.2f} %<extra></extra>"))
    fig.update_layout(title="Combined fronts: uniform and graded cores", xaxis_title="speed (cm/s)",
                      yaxis_title="efficiency (%)", legend=dict(orientation="h", y=-0.2), margin=dict(t=50))
    return fig
