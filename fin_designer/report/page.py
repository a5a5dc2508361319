"""The report page: one HTML string with the plotly.js bundle, the charts and the card script inlined.

Charts are written by Plotly's own HTML writer (``plotly.io.to_html``; the first one inlines the
plotly.js bundle, ``include_plotlyjs=True``). The only hand-written JavaScript is :data:`SCRIPT`:
it fills a design's card when a front point or a named fin is clicked, drawing the card's two
small charts with the same Plotly library. A first script records any console error or
uncaught exception into ``#report-status`` so a headless browser can check the page.
"""

from __future__ import annotations

import html
import json

CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 0 auto; max-width: 1500px;
       padding: 0 18px 40px; color: #222; }
h1 { font-size: 1.5em; margin: 16px 0 4px; } h2 { font-size: 1.2em; margin: 26px 0 6px;
       border-bottom: 1px solid #ddd; padding-bottom: 3px; }
.sub { color: #555; margin: 0 0 10px; } .note { color: #555; font-size: 0.9em; }
.row { display: grid; gap: 16px; grid-template-columns: minmax(0, 1fr) minmax(0, 1fr); }
.row.top { grid-template-columns: minmax(0, 1fr) 500px; } .col { min-width: 0; }
@media (max-width: 1000px) { .row, .row.top { grid-template-columns: minmax(0, 1fr); } }
.card { min-width: 0; border: 1px solid #ccc; border-radius: 6px; padding: 10px 14px; background: #fafafa; }
.card h3 { margin: 4px 0 6px; }
table { border-collapse: collapse; font-size: 0.9em; } td, th { border-bottom: 1px solid #e4e4e4;
       padding: 3px 8px; text-align: left; vertical-align: top; } th { background: #f0f0f0; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
#named-list { list-style: none; padding: 0; margin: 0 0 8px; display: flex; gap: 6px; flex-wrap: wrap; }
#named-list button { font: inherit; padding: 3px 10px; border: 1px solid #888; border-radius: 4px;
       background: white; cursor: pointer; } #named-list button.active { background: #ffe9a8; }
.badge { display: inline-block; padding: 1px 8px; border-radius: 10px; font-weight: 600; }
.yes { background: #c8f0c8; } .warn { background: #ffe3a0; } .no { background: #f6b6b6; }
.bar { height: 10px; background: #ddd; border-radius: 5px; width: 160px; display: inline-block; vertical-align: middle; }
.bar > span { display: block; height: 100%; background: #2a7; border-radius: 5px; }
"""

#: Runs before anything else: records console errors and uncaught exceptions for the page check.
GUARD = """
window.__reportErrors = [];
(function () {
  var orig = console.error;
  console.error = function () { window.__reportErrors.push(Array.prototype.join.call(arguments, " "));
                                 return orig.apply(console, arguments); };
  window.addEventListener("error", function (e) { window.__reportErrors.push(String(e.message || e)); });
  window.addEventListener("unhandledrejection", function (e) { window.__reportErrors.push(String(e.reason)); });
})();
"""

SCRIPT = r"""
(function () {
  var R = JSON.parse(document.getElementById("report-data").textContent);
  var D = R.designs, C = D.card;
  function fmt(v, d) { return (v === null || v === undefined) ? "-" : Number(v).toFixed(d); }
  function esc(s) { return String(s).replace(/[&<>"]/g, function (c) {
    return {"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;"}[c]; }); }
  function rows(list) { return list.map(function (r) {
    return "<tr><td>" + r[0] + "</td><td class='num'>" + r[1] + "</td></tr>"; }).join(""); }
  function namedAt(i) { return R.named.filter(function (f) { return f.index === i; })[0]; }  // the named fin of row i

  function planform(i) {
    var L = D.display.length_cm[i] * 10, d = D.display.height_cm[i] * 10, m = R.mount;
    var x0 = m ? m.tab_length_mm : 0, y0 = C.fin_y0_mm[i];
    var P = C.fin_outline_mm && C.fin_outline_mm[i];  // a planform's outline, else the L x d rectangle
    var traces = [{x: P ? P[0].concat([P[0][0]]) : [x0, x0 + L, x0 + L, x0, x0],
                   y: P ? P[1].concat([P[1][0]]) : [y0, y0, y0 + d, y0 + d, y0], fill: "toself",
                   mode: "lines", name: P ? "fin planform (skin/core/skin)" : "fin L x d (skin/core/skin)",
                   line: {color: "#333"},
                   fillcolor: "rgba(40,40,40,0.55)", hoverinfo: "name"}];
    var shapes = [];
    if (m) {
      var ty = C.tab_y0_mm[i], w = m.tab_width_mm;
      traces.push({x: [0, x0, x0, 0, 0], y: [ty, ty, ty + w, ty + w, ty], fill: "toself", mode: "lines",
                   name: "mount tab (" + R.core_material + ")", line: {color: "#777"}, fillcolor: "rgba(235,235,225,1)",
                   hoverinfo: "name"});
      var r = m.hole_diameter_mm / 2, yc = ty + w / 2;
      m.hole_x_mm.forEach(function (hx) {
        shapes.push({type: "circle", xref: "x", yref: "y", x0: hx - r, x1: hx + r, y0: yc - r, y1: yc + r,
                     line: {color: "#777"}, fillcolor: "white"}); });
    }
    Plotly.react("card-planform", traces, {
      title: {text: "planform to scale (mm)", font: {size: 13}}, height: 250, margin: {l: 45, r: 10, t: 30, b: 35},
      xaxis: {title: {text: "x (mm)"}, zeroline: false}, shapes: shapes, showlegend: true,
      yaxis: {title: {text: "y (mm)"}, scaleanchor: "x", scaleratio: 1, zeroline: false},
      legend: {orientation: "h", y: -0.35, font: {size: 10}}, template: "plotly_white"}, {displayModeBar: false});
  }

  function steppedSection(el, i) {
    // a graded fin: the side section along the length, each segment's skin / core / skin
    var l = C.segment_length_mm[i], h = C.skin_bottom_mm[i] + C.t_inner_mm[i] + C.skin_top_mm[i];
    var data = [];
    C.segment_core_layers[i].forEach(function (cl, k) {
      var x0 = k * l, x1 = (k + 1) * l, s = C.segment_skin_bottom_mm[i][k], t = C.segment_t_inner_mm[i][k];
      [[0, s, "#444", "skin"], [s, s + t, "#eeeedd", "core " + cl + " layers"], [s + t, h, "#444", "skin"]].forEach(
        function (b) {
          data.push({x: [x0, x1, x1, x0, x0], y: [b[0], b[0], b[1], b[1], b[0]], fill: "toself", mode: "lines",
                     line: {color: "#333", width: 1}, fillcolor: b[2], hoverinfo: "text",
                     text: "segment " + (k + 1) + ": " + b[3] + ", z " + fmt(b[0], 3) + "-" + fmt(b[1], 3) + " mm"});
        });
    });
    Plotly.react(el, data, {height: 170, margin: {l: 55, r: 10, t: 30, b: 35}, showlegend: false,
      title: {text: "graded: side section along the fin (z stretched), cores " +
              C.segment_core_layers[i].join("/") + " layers", font: {size: 13}},
      xaxis: {title: {text: "x from the fin root (mm)"}, range: [0, l * C.segment_core_layers[i].length]},
      yaxis: {title: {text: "z (mm)"}, range: [0, h]}, template: "plotly_white"}, {displayModeBar: false});
  }

  function section(i) {
    var el = document.getElementById("card-section");
    if (C.t_inner_mm[i] === null) { Plotly.purge(el); el.innerHTML = "<p class='note'>no layup: " +
      esc(D.check_messages[D.check_idx[i][0]]) + "</p>"; return; }
    if (C.segment_core_layers && C.segment_core_layers[i]) { return steppedSection(el, i); }
    var s = C.skin_bottom_mm[i], u = C.skin_top_mm[i], t = C.t_inner_mm[i], cl = C.core_layers[i];
    var sl = s / R.layer_pitch_mm, ul = u / R.layer_pitch_mm;
    function bar(name, h, base, color, label) {
      return {type: "bar", orientation: "h", y: ["laminate"], x: [h], base: [base], name: name,
              marker: {color: color, line: {color: "#333", width: 1}}, text: [label], textposition: "inside",
              insidetextanchor: "middle", hovertemplate: name + ": %{x:.3f} mm<extra></extra>"};
    }
    var data = [bar("skin " + R.skin_material, s, 0, "#444", fmt(s, 3) + " mm<br>" + fmt(sl, 1) + " layers"),
                bar("core " + R.core_material, t, s, "#eeeedd", fmt(t, 3) + " mm<br>" + cl + " layers"),
                bar("skin " + R.skin_material + " ", u, s + t, "#444", fmt(u, 3) + " mm" + (Math.abs(u - s) > 1e-9 ?
                    "<br>" + fmt(ul, 1) + " layers" : ""))];
    Plotly.react(el, data, {barmode: "overlay", height: 150, margin: {l: 70, r: 10, t: 30, b: 35},
      title: {text: "layup cross-section through the thickness (mm)", font: {size: 13}}, showlegend: false,
      xaxis: {title: {text: "z (mm), " + fmt(R.layer_pitch_mm * 1000, 0) + " um print layers"}, range: [0, s + t + u]},
      template: "plotly_white"}, {displayModeBar: false});
  }

  function showCard(i, label) {
    var disp = D.display, frac = disp.power_fraction[i];
    document.getElementById("card-title").textContent = label || ("front design " + (i + 1) + " of " + D.n +
      (D.ids ? " (id " + D.ids[i] + ")" : ""));
    var pred = [["speed", fmt(disp.speed_cm_s[i], 3) + " cm/s"], ["efficiency", fmt(disp.efficiency_pct[i], 2) + " %"],
      ["power", fmt(disp.power_mW[i], 4) + " mW"],
      ["power / limit", frac === null ? "no limit" : fmt(frac, 3) + " of " + fmt(R.limit_mW, 3) +
        " mW <span class='bar'><span style='width:" + Math.min(100, 100 * frac).toFixed(1) + "%'></span></span>"]];
    var fin = namedAt(i);
    if (fin && fin.robustness) { pred.push(["robustness", esc(fin.robustness)]); }
    document.getElementById("card-predicted").innerHTML = rows(pred);
    var genes = [["amplitude A", fmt(disp.amplitude_rad[i], 4) + " rad"], ["frequency F", fmt(disp.frequency_Hz[i], 4) + " Hz"],
      ["length L", fmt(disp.length_cm[i], 3) + " cm"], ["height d", fmt(disp.height_cm[i], 3) + " cm"],
      ["modulus E", fmt(disp.modulus_GPa[i], 4) + " GPa" + (C.E_achieved_GPa[i] === null ? "" :
        " (printed: " + fmt(C.E_achieved_GPa[i], 4) + ")")], ["damping zeta", fmt(disp.damping_ratio[i], 4)]];
    var segE = disp.segment_modulus_GPa ? disp.segment_modulus_GPa[i] : null;
    if (segE) {
      genes[4] = ["modulus E, root to tip", segE.map(function (v) { return fmt(v, 3); }).join(" / ") + " GPa"];
    }
    document.getElementById("card-genes").innerHTML = rows(genes);
    var v = C.printable[i];
    document.getElementById("card-check").innerHTML = "<span class='badge " + v + "'>" +
      {yes: "printable", warn: "printable, with warnings", no: "not printable"}[v] + "</span><ul>" +
      D.check_idx[i].map(function (k) { return "<li>" + esc(D.check_messages[k]) + "</li>"; }).join("") + "</ul>";
    var files = document.getElementById("card-files");
    if (fin && fin.files.length) {
      files.innerHTML = "<b>exported files</b> (" + esc(fin.export_dir) + "): " + fin.files.map(function (f) {
        return "<a href='" + encodeURI(f.href) + "'>" + esc(f.label) + "</a>"; }).join(", ");
    } else if (fin) { files.innerHTML = "<span class='note'>" + esc(fin.export_note) + "</span>"; }
    else { files.innerHTML = "<span class='note'>not a named fin: `fin-designer export --length " +
      fmt(disp.length_cm[i], 3) + " --height " + fmt(disp.height_cm[i], 3) + " --modulus " +
      fmt(disp.modulus_GPa[i], 4) + " --name Mine` prints it</span>"; }
    var all = D.columns.map(function (c) { var x = D.raw[c][i]; return [esc(c), x === null ? "nan" : String(x)]; });
    document.getElementById("card-raw").innerHTML = rows(all);
    planform(i); section(i);
    document.querySelectorAll("#named-list button").forEach(function (b) {
      b.classList.toggle("active", Number(b.dataset.index) === i); });
    var gd = document.getElementById("fig-front"), anns = (gd.layout.annotations || []).filter(function (a) {
      return a.name !== "selected"; });
    // the marker's label towards the middle of the plot, so it never sits on the axes' tick labels
    var xr = (gd.layout.xaxis || {}).range, yr = (gd.layout.yaxis || {}).range;
    var right = xr ? disp.front_x[i] > (xr[0] + xr[1]) / 2 : true, low = yr ? disp.front_y[i] < (yr[0] + yr[1]) / 2 : false;
    anns.push({name: "selected", x: disp.front_x[i], y: disp.front_y[i], text: "selected", showarrow: true,
               arrowhead: 1, ax: right ? -40 : 40, ay: low ? -30 : 30, font: {color: "#b00"}, arrowcolor: "#b00"});
    Plotly.relayout(gd, {annotations: anns});
    document.getElementById("report-status").dataset.card = String(i);
  }

  var list = document.getElementById("named-list");
  list.querySelectorAll("button").forEach(function (b) {
    b.addEventListener("click", function () { showCard(Number(b.dataset.index), b.dataset.name); }); });
  document.getElementById("fig-front").on("plotly_click", function (ev) {
    var p = ev.points[0]; if (p && p.customdata) { var i = p.customdata[0];
      var fin = namedAt(i); showCard(i, fin ? fin.name : null); } });
  // the address picks the first card: page.html#Fin3 (a named fin) or page.html#design-12 (front row 12, 1-based)
  var h = decodeURIComponent(location.hash.slice(1)), m = /^design-(\d+)$/.exec(h), hit = R.named.filter(
    function (f) { return f.name.toLowerCase() === h.toLowerCase(); })[0];
  if (hit) { showCard(hit.index, hit.name); }
  else if (m && Number(m[1]) >= 1 && Number(m[1]) <= D.n) { showCard(Number(m[1]) - 1); }
  else if (R.named.length) { showCard(R.named[0].index, R.named[0].name); } else if (D.n) { showCard(0); }
  var st = document.getElementById("report-status");
  st.dataset.frontPoints = String(document.querySelectorAll("#fig-front .scatterlayer .trace path.point").length);
  st.dataset.errors = JSON.stringify(window.__reportErrors);
  st.dataset.ready = "1";
})();
"""


def chart(fig, div_id: str, first: bool) -> str:
    """One chart as an HTML fragment; the first inlines plotly.js (no CDN, works from file://)."""
    import plotly.io as pio

    return pio.to_html(fig, full_html=False, include_plotlyjs=bool(first), div_id=div_id, default_height="auto",
                       config={"displaylogo": False, "responsive": True})


def table(headers, rows) -> str:
    """An HTML table of text cells (escaped) under a row of ``headers``."""
    head = "".join(f"<th>{html.escape(h)}</th>" for h in headers)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def page(*, title: str, subtitle: str, charts: dict[str, str], named_html: str, notes: dict[str, str],
         guideline_table: str, provenance_table: str, data: dict, compare_table: str | None = None) -> str:
    """The whole document. ``charts``: div id -> fragment from :func:`chart`; ``notes``: section
    -> an HTML paragraph saying what was sampled or is missing; ``compare_table`` (with the chart
    ``fig-compare``): the section comparing this study's front with another's."""
    compare_html = "" if compare_table is None else (
        f'<h2>Uniform and graded cores</h2>\n{charts.get("fig-compare", "")}{compare_table}'
        f'{notes.get("compare", "")}\n')
    payload = json.dumps(data, allow_nan=False, separators=(",", ":")).replace("</", "<\\/")
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="fin-designer report">
<script>{GUARD}</script><style>{CSS}</style></head>
<body>
<div id="report-status" hidden></div>
<h1>{html.escape(title)}</h1><p class="sub">{subtitle}</p>
<h2>Front and design cards</h2>
<div class="row top"><div class="col">{charts["fig-front"]}{notes.get("front", "")}</div>
<div class="card"><div><b>Named fins</b> (click one, or a point on the front):</div>{named_html}
<h3 id="card-title">-</h3>
<table id="card-predicted"></table>
<table id="card-genes"></table>
<div id="card-planform"></div><div id="card-section"></div>
<div><b>printable check</b> <span id="card-check"></span></div>
<div id="card-files"></div>
<details><summary>every front.csv column (SI)</summary><table id="card-raw"></table></details></div></div>
<div class="row"><div class="col">{charts["fig-feasible"]}</div><div class="col">{charts["fig-power"]}</div></div>
{notes.get("cloud", "")}
<h2>Design guidelines (Figs. 9 and 10) against the paper</h2>
<div class="row"><div class="col">{charts["fig-9"]}</div><div class="col">{charts["fig-10"]}</div></div>
{guideline_table}{notes.get("guidelines", "")}
{compare_html}<h2>Printer calibration (Fig. 6)</h2>
{charts.get("fig-6", "")}{notes.get("calibration", "")}
<h2>Provenance</h2>
<div id="provenance">{provenance_table}{notes.get("provenance", "")}</div>
<script type="application/json" id="report-data">{payload}</script>
<script>{SCRIPT}</script>
</body></html>
"""
