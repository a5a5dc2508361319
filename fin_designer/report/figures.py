"""The report's interactive charts (Plotly figures; display units: cm/s, %, mW, cm, GPa, mm).

Every chart is drawn as SVG (no WebGL), so the page renders the same in any browser, including
headless ones without a GPU. Figure numbers are the paper's (Clark et al. 2014).
"""

from __future__ import annotations

import numpy as np
import plotly.graph_objects as go

from fin_designer.design import DISPLAY_UNITS, GENE_NAMES
from fin_designer.genome import Layout
from fin_designer.optimize.figures import first_clear, fitted_range, label_side
from fin_designer.simulate.evaluate import metric_label, shown
from fin_designer.stiffness import gene_axes

TEMPLATE = "plotly_white"
#: The layout most charts share: the white template and the margins around the plot.
PLAIN = dict(template=TEMPLATE, margin=dict(l=60, r=20, t=50, b=50))
_E = DISPLAY_UNITS["modulus_Pa"]
FRONT_COLOR = "#d62728"
CLOUD_COLOR = "rgba(120,120,120,0.35)"

HOVER = ("<b>design %{customdata[0]}</b><br>speed %{customdata[10]:.3f} cm/s, efficiency %{customdata[9]:.2f} %<br>"
         "{objectives}power %{customdata[7]:.4f} mW = %{customdata[8]:.3f} of the limit<br>"
         "A %{customdata[1]:.4f} rad, F %{customdata[2]:.4f} Hz<br>"
         "L %{customdata[3]:.3f} cm, d %{customdata[4]:.3f} cm<br>"
         "E %{customdata[5]:.4f} GPa, zeta %{customdata[6]:.4f}<extra>front</extra>")


def hover_data(front: dict, limit_W: float | None) -> np.ndarray:
    """customdata rows for the front: index, six genes in display units, power mW, fraction, eff %,
    speed cm/s."""
    n = len(front["speed_m_s"])
    genes = [front[g] * DISPLAY_UNITS[g].factor for g in GENE_NAMES]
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


#: Height of plotly's toolbar (the modebar, top right of every chart), px: titles start below it.
TOOLBAR_PX = 34
#: Height of one title line, px (plotly's default title font is 17 px).
TITLE_LINE_PX = 24


def _finish(fig, title: str, lines: int = 1, **layout):
    """Set the chart's ``title`` (of ``lines`` lines) and ``layout``; the title at the left, below
    the band the toolbar takes at the top of the chart, and the plot area below the title, so the
    toolbar never covers the title."""
    fig.update_layout(title=title, **layout)
    top = TOOLBAR_PX + lines * TITLE_LINE_PX + 10
    margin = fig.layout.margin.to_plotly_json() if fig.layout.margin else {}
    fig.update_layout(title=dict(x=0.0, xref="container", xanchor="left", y=1.0, yref="container", yanchor="top",
                                 pad=dict(t=TOOLBAR_PX, l=12)),
                      margin={**margin, "t": max(int(margin.get("t") or 0), top)},
                      modebar=dict(orientation="h"))
    return fig


#: The plot area Fig. 7's labels are placed for, px: its height, and the narrowest and widest
#: widths the page gives it (the chart is responsive); a label has to be clear at both widths.
FRONT_PLOT_PX = {"height": 400, "widths": (420, 1000)}
LABEL_CHAR_PX, LABEL_HEIGHT_PX = 7.2, 22.0


def label_box_px(x, y, ax, ay, text, xr, yr, width):
    """The (x0, y0, x1, y1) pixel box of an arrow annotation's label at data (x, y) with arrow
    tail offset (ax, ay) px (plotly: y grows downwards), in a plot area ``width`` x
    FRONT_PLOT_PX["height"] with ranges ``xr``, ``yr``: the label is centred on the tail."""
    import re

    h = FRONT_PLOT_PX["height"]
    px = (x - xr[0]) / (xr[1] - xr[0]) * width + ax
    py = (yr[1] - y) / (yr[1] - yr[0]) * h + ay
    w = LABEL_CHAR_PX * len(re.sub(r"<[^>]+>", "", text)) + 8
    return px - w / 2, py - LABEL_HEIGHT_PX / 2, px + w / 2, py + LABEL_HEIGHT_PX / 2


def marker_px(x, y, xr, yr, width):
    h = FRONT_PLOT_PX["height"]
    return (np.asarray(x) - xr[0]) / (xr[1] - xr[0]) * width, (yr[1] - np.asarray(y)) / (yr[1] - yr[0]) * h


def _place_front_labels(points, labels, prefer, markers, radius, xr, yr):
    """Arrow offsets (ax, ay) px for each label: the first of eight directions around its point
    (nearest ``prefer``, (x, y) signs with y up) and three distances whose box, at every width of
    FRONT_PLOT_PX, covers no marker (``markers`` data (m, 2), ``radius`` px) and no earlier label."""
    placed, out = [], []
    for (x, y), text, side in zip(points, labels, prefer):
        x0, _, x1, _ = label_box_px(0.0, 0.0, 0.0, 0.0, text, (0.0, 1.0), (0.0, 1.0), 1.0)
        w_half = (x1 - x0) / 2

        def offset(gap, sx, sy):
            return sx * (w_half + gap), -sy * (LABEL_HEIGHT_PX / 2 + gap)

        def cost(gap, sx, sy):
            bad = 0
            for width in FRONT_PLOT_PX["widths"]:
                x0, y0, x1, y1 = label_box_px(x, y, *offset(gap, sx, sy), text, xr, yr, width)
                mx, my = marker_px(markers[:, 0], markers[:, 1], xr, yr, width)
                bad += int(np.sum((mx + radius > x0) & (mx - radius < x1) & (my + radius > y0) & (my - radius < y1)))
                bad += sum(not (x1 <= b[0] or b[2] <= x0 or y1 <= b[1] or b[3] <= y0) for b in placed if b[4] == width)
                bad += 100 * int(x0 < 0 or y0 < 0 or y1 > FRONT_PLOT_PX["height"] or x1 > width)
            return bad

        # gaps: px between the point and the nearest edge of its label
        gap, (sx, sy) = first_clear(side, (14.0, 40.0, 80.0, 130.0), cost)
        ax, ay = offset(gap, sx, sy)
        for width in FRONT_PLOT_PX["widths"]:
            placed.append((*label_box_px(x, y, ax, ay, text, xr, yr, width), width))
        out.append((float(ax), float(ay)))
    return out


def fig_front(front: dict, named: dict[str, int], limit_W: float | None, min_speed_m_s: float | None,
              objectives=None, n_front: int | None = None, distance: dict[str, float] | None = None):
    """Fig. 7: the combined front in the study's first two ``objectives`` (registered names;
    default speed and efficiency), one marker per front.csv row, colour = power / limit, every
    named fin as a labelled arrow and, with speed on the x axis, the minimum-speed cut dashed.

    ``front`` may hold, after its first ``n_front`` rows (the front), the rows of named fins taken
    from near the front (select's tolerance); they are drawn as diamonds, and each label of a fin
    off the front says its ``distance`` from it (a fraction, select's front_distance)."""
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
    xr, yr = fitted_range(x_all), fitted_range(y_all)
    if named and xr is not None and yr is not None:
        texts, points, prefer = [], [], []
        for name, i in named.items():
            d = distance.get(name, 0.0)
            # a distance that rounds to 0.0 % is not said: the fin is on the front as drawn
            texts.append(f"<b>{name}</b>" + ("" if (i < n and not d) or f"{d:.1%}" == "0.0%"
                                             else f" ({d:.1%} from the front)"))
            points.append((x_all[i], y_all[i]))
            prefer.append(label_side(xo, yo, i < n and not d))
        named_rows = list(named.values())
        markers = np.column_stack([np.r_[x, x_all[named_rows]], np.r_[y, y_all[named_rows]]])
        radius = np.r_[np.full(len(x), 4.0), np.full(len(named_rows), 7.0)]
        for text, (px, py), (ax, ay) in zip(texts, points, _place_front_labels(points, texts, prefer, markers,
                                                                                radius, xr, yr)):
            fig.add_annotation(x=px, y=py, text=text, showarrow=True, arrowhead=2, ax=ax, ay=ay,
                               bgcolor="white", bordercolor="black", borderwidth=1)
    cut_note = ""
    if min_speed_m_s and xo.field == "speed_m_s":
        cut = min_speed_m_s * xo.scale
        if xr is None or xr[0] <= cut <= xr[1]:
            fig.add_vline(x=cut, line=dict(dash="dash", color="black", width=1))
            # the cut's label above the plot, so it never sits on the y axis' tick labels
            fig.add_annotation(x=cut, y=1.0, yref="paper", yanchor="bottom", xanchor="left",
                               showarrow=False, text=f"named fins only at >= {cut:g} {xo.unit}")
        else:  # off the axes, which fit the data: said in the subtitle
            cut_note = f"; named fins only at >= {cut:g} {xo.unit}" + (
                " (the whole front)" if cut < xr[0] else " (above the whole front)")
    limit = f", power limit {shown('power_W', limit_W):.3g} mW" if limit_W else ""
    xaxis, yaxis = dict(title=dict(text=xo.label)), dict(title=dict(text=yo.label))
    if xr is not None and yr is not None:  # the axes fit the data
        xaxis["range"], yaxis["range"] = xr, yr
    return _finish(fig, f"Fig. 7: combined Pareto front ({len(x)} designs{limit})<br><sup>click a point for its "
                        f"card; diamonds: named fins from near the front{cut_note}</sup>", lines=2,
                   template=TEMPLATE, margin=dict(l=60, r=60, t=100, b=50), height=640, hovermode="closest",
                   legend=dict(orientation="h", y=-0.2), xaxis=xaxis, yaxis=yaxis)


def _cloud_and_front(front: dict, cloud, key: str, cloud_name: str, hover: str):
    """The feasible designs (grey, when the study store gave them) and the front over them, ``key``
    against speed; ``hover``: the front's hover text of the y value."""
    fig = go.Figure()
    if cloud is not None:
        fig.add_trace(go.Scatter(x=shown("speed_m_s", cloud.columns["speed_m_s"]), y=shown(key, cloud.columns[key]),
                                 mode="markers", name=cloud_name, marker=dict(size=3, color=CLOUD_COLOR),
                                 hoverinfo="skip"))
    fig.add_trace(go.Scatter(x=shown("speed_m_s", front["speed_m_s"]), y=shown(key, front[key]), mode="markers",
                             name="front", marker=dict(size=4, color=FRONT_COLOR),
                             hovertemplate=f"speed %{{x:.3f}} cm/s<br>{hover}<extra>front</extra>"))
    return fig


def fig_power(front: dict, cloud, limit_W: float | None):
    """Power against speed, the power limit as a line: which designs sit at the limit."""
    fig = _cloud_and_front(front, cloud, "power_W", "feasible designs", "power %{y:.4f} mW")
    if limit_W:
        fig.add_hline(y=shown("power_W", limit_W), line=dict(dash="dash", color="black", width=1),
                      annotation_text=f"power limit {shown('power_W', limit_W):.3g} mW", annotation_position="top left")
    return _finish(fig, "Power against speed (the constraint)", **PLAIN, height=430,
                   xaxis_title=metric_label("speed_m_s"), yaxis_title=metric_label("power_W"),
                   legend=dict(orientation="h", y=-0.2))


def fig_feasible(front: dict, cloud):
    """Fig. 8: every feasible design (or a uniform sample of them) with the front on top."""
    label = None if cloud is None else (
        f"feasible designs ({len(cloud.columns['speed_m_s']):,} of {cloud.n_total:,})" if cloud.sampled
        else f"feasible designs ({cloud.n_total:,})")
    fig = _cloud_and_front(front, cloud, "efficiency", label, "efficiency %{y:.2f} %")
    return _finish(fig, "Fig. 8: all feasible designs" if cloud is not None
                   else "Fig. 8: the front only (no study.sqlite: every feasible design needs the store)", **PLAIN,
                   height=430, xaxis_title=metric_label("speed_m_s"), yaxis_title=metric_label("efficiency"),
                   hovermode="closest", legend=dict(orientation="h", y=-0.2))


def fig9_length(front: dict):
    """Fig. 9: fin length against each objective over the front."""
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
    return _finish(fig, "Fig. 9: fin length against speed and efficiency (front)", **PLAIN, height=400)


def fig10_parallel(front: dict, lower, upper, bins: int = 8):
    """Fig. 10: parallel coordinates of the front's genes scaled to [0, 1] within their bounds.

    Drawn as line traces (SVG), one per speed band of equal width, coloured slow (dark) to fast
    (yellow); each design is one polyline across the six genes.
    """
    from plotly.colors import sample_colorscale

    layout = Layout.of_names(front)  # a graded front: the root's E in the modulus axis, the tip's beside it
    genes, lo, hi, labels = gene_axes(layout, np.column_stack([front[g] for g in layout.names]), lower, upper)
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
    return _finish(fig, "Fig. 10: front genes scaled to their bounds (colour: speed band)", **PLAIN, height=400,
                   xaxis=dict(tickmode="array", tickvals=axis, ticktext=labels),
                   yaxis=dict(title="0 = lower bound, 1 = upper", range=[-0.03, 1.03]))


#: Fig. 6's fin labels: the first row's height above its marker and the step between rows, px
#: (a row is taller than one 12 px line of text).
FIG6_FIRST_ROW_PX, FIG6_ROW_PX = 28, 20


def fig6_calibration(cal, named_cores: dict[str, tuple[float, float]], core_material: str = "core"):
    """Fig. 6: specimen modulus (mean +- std) against core thickness, the fitted curve over the
    calibrated range, and the snapped core of each named fin. ``named_cores``: name -> (mm, GPa)."""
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
        fig.add_trace(go.Scatter(x=[c[0] for c in same], y=[c[1] for c in same], mode="markers",
                                 text=[", ".join(v) for v in same.values()],
                                 name="named fins (snapped core)",
                                 marker=dict(symbol="diamond", size=10, color=FRONT_COLOR),
                                 hovertemplate="%{text}: %{x:.3f} mm, %{y:.4f} GPa<extra></extra>"))
        # neighbouring cores are a layer apart (30 um): each label on a row of its own, by core
        # thickness, so no two labels share a row and none sits on another fin's marker
        for k, (core, names) in enumerate(sorted(same.items())):
            fig.add_annotation(x=core[0], y=core[1], text=", ".join(names), showarrow=True, arrowhead=0,
                               arrowwidth=1, ax=-30, ay=-(FIG6_FIRST_ROW_PX + FIG6_ROW_PX * k),
                               xanchor="right", bgcolor="white", font=dict(size=12))
    return _finish(fig, f"Fig. 6: printer calibration ({cal.total_thickness_m * 1e3:.3g} mm laminate, "
                   f"{cal.layer_pitch_m * 1e6:.0f} um layers)", **PLAIN, height=400,
                   xaxis_title=f"core ({core_material}) thickness t_inner (mm)",
                   yaxis_title="effective modulus E (GPa)", legend=dict(orientation="h", y=-0.2))


def fig_compare(fronts, labels):
    """Two (or more) studies' fronts, speed against efficiency, one trace each (the comparison of
    :mod:`fin_designer.optimize.compare`)."""
    fig = go.Figure()
    for k, (front, label) in enumerate(zip(fronts, labels)):
        order = np.argsort(front["speed_m_s"])
        fig.add_trace(go.Scatter(x=front["speed_m_s"][order] * 100, y=front["efficiency"][order] * 100,
                                 mode="lines+markers", name=label, marker=dict(size=4),
                                 hovertemplate="speed %{x:.3f} cm/s<br>efficiency %{y:.2f} %<extra></extra>"))
    return _finish(fig, "Combined fronts: uniform and graded cores", xaxis_title="speed (cm/s)",
                   yaxis_title="efficiency (%)", legend=dict(orientation="h", y=-0.2), margin=dict(t=50))
