"""The design report: its data re-read with an independent HTML parser, and the page opened in
headless Chromium (skipped, with the reason, where no Chromium is installed)."""

from __future__ import annotations

import csv
import json
import shutil
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote

import numpy as np
import pytest

from fin_designer.calibration import load_calibration
from fin_designer.design import GENE_NAMES
from fin_designer.report.browser import find_chromium
from fin_designer.robot import load_robot
from fin_designer.optimize.solutions import load_solutions

ROOT = Path(__file__).resolve().parent.parent


class Page(HTMLParser):
    """Collects the report's JSON payload, script tags, links, and what sits inside chosen ids."""

    def __init__(self):
        super().__init__()
        self.scripts, self.links, self.payload = [], [], None
        self._in_payload = False
        self._stack = []          # ids (or None) of the open elements
        self.points_in = {}       # element id -> <path class="point"> inside it
        self.buttons = []         # text of the buttons in #named-list
        self._button = None
        self.text_of = {}         # element id -> its text
        self._void = {"meta", "link", "br", "img", "input", "hr", "path", "rect", "line", "circle", "image",
                      "use", "stop", "polygon", "polyline", "ellipse"}

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "script":
            self.scripts.append(a)
            self._in_payload = a.get("id") == "report-data"
        if tag in ("a", "link"):
            self.links.append(a.get("href", ""))
        if tag == "path" and "point" in (a.get("class") or "").split():
            for el in self._stack:
                if el:
                    self.points_in[el] = self.points_in.get(el, 0) + 1
        if tag == "button" and "named-list" in self._stack:
            self._button = ""
        if tag not in self._void:
            self._stack.append(a.get("id"))

    def handle_startendtag(self, tag, attrs):
        self.handle_starttag(tag, attrs)
        if tag not in self._void:
            self._stack.pop()

    def handle_endtag(self, tag):
        if tag == "script":
            self._in_payload = False
        if tag == "button" and self._button is not None:
            self.buttons.append(self._button.strip())
            self._button = None
        if tag not in self._void and self._stack:
            self._stack.pop()

    def handle_data(self, data):
        if self._in_payload:
            self.payload = json.loads(data)
        if self._button is not None:
            self._button += data
        for el in self._stack:
            if el:
                self.text_of[el] = self.text_of.get(el, "") + data


def parse(text: str) -> Page:
    p = Page()
    p.feed(text)
    return p


def front_rows(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture
def paper_report(in_tmp_root, run_cli):
    out = in_tmp_root / "out" / "paper.html"
    code, stdout, stderr = run_cli("report", "studies/paper", "--out", out)
    assert code == 0, stderr
    n = len(front_rows(in_tmp_root / "studies/paper/front.csv"))
    assert str(out) in stdout and f"{n:,} designs" in stdout
    return in_tmp_root, out


def test_shipped_study_report_is_self_contained_and_holds_every_front_design(paper_report):
    root, out = paper_report
    text = out.read_text(encoding="utf-8")
    page = parse(text)
    # offline: no script or stylesheet from anywhere else, the plotly.js bundle itself inlined
    assert all("src" not in s for s in page.scripts)
    assert not [h for h in page.links if h.startswith(("http:", "https:", "//"))]
    assert "plotly.js v" in text and len(text) > 3_000_000
    rows = front_rows(root / "studies/paper/front.csv")
    d = page.payload["designs"]
    assert d["n"] == len(rows) > 100
    # every front.csv column, by name, exactly as in the file
    for col in rows[0]:
        np.testing.assert_array_equal([float(r[col]) for r in rows], np.array(d["raw"][col][:len(rows)], float))
    np.testing.assert_allclose(d["display"]["speed_cm_s"][:3], [float(r["speed_m_s"]) * 100 for r in rows[:3]])
    names = load_solutions(root / "studies/paper/solutions.toml").names()
    assert [f["name"] for f in page.payload["named"]] == names == ["Fin1", "Fin2", "Fin3", "Fin4"]
    # a named fin on the front has its own front.csv row as its card (genes equal); one taken from
    # near the front (select's tolerance) has no row there: its card is appended after the front's
    sols = load_solutions(root / "studies/paper/solutions.toml")
    for fin in page.payload["named"]:
        sol = sols.get(fin["name"])
        if sol.predicted.get("front_distance", 0.0) == 0.0:
            np.testing.assert_array_equal([float(rows[fin["index"]][g]) for g in GENE_NAMES], sol.design.to_genes())
        else:
            assert fin["index"] >= len(rows)
    assert page.payload["limit_mW"] == pytest.approx(load_robot().max_power_W * 1e3)


def test_card_layup_is_whole_layers_of_the_calibration(paper_report):
    root, out = paper_report
    c = parse(out.read_text(encoding="utf-8")).payload["designs"]["card"]
    cal = load_calibration(root / "calibration/calibration.toml")
    pitch_mm, h_mm = cal.layer_pitch_m * 1e3, 1.2
    t = np.array(c["t_inner_mm"], float)
    layers = np.array(c["core_layers"])
    np.testing.assert_allclose(t, layers * pitch_mm, rtol=1e-12)
    bottom, top = np.array(c["skin_bottom_mm"], float), np.array(c["skin_top_mm"], float)
    np.testing.assert_allclose(bottom + t + top, h_mm, rtol=1e-9)
    # equal skins for an even core, one layer apart (the thicker at the bottom) for an odd one
    np.testing.assert_allclose(bottom - top, (layers % 2) * pitch_mm, atol=1e-9)
    np.testing.assert_allclose(np.array(c["skin_mm"], float), np.minimum(bottom, top), rtol=1e-12)
    np.testing.assert_allclose(np.array(c["E_achieved_GPa"], float), cal.modulus_at(t * 1e-3) * 1e-9, rtol=1e-12)
    # every card's core is one the printer may make: whole-layer skins of at least the minimum
    allowed = {a.layers for a in cal.allowed_cores()}
    assert {int(n) for n in layers if n is not None} <= allowed
    # the tab (10 mm) is centred on the fin (the first card: the front's fastest design)
    import csv

    with open(root / "studies/paper/front.csv", newline="") as fh:
        first = next(csv.DictReader(line for line in fh if not line.startswith("#")))
    height_mm = float(first["height_m"]) * 1e3
    assert c["tab_y0_mm"][0] == pytest.approx((height_mm - 10.0) / 2, abs=1e-3) and c["fin_y0_mm"][0] == 0.0


def test_extra_and_reordered_columns_are_read_by_name(in_tmp_root, run_cli):
    study = in_tmp_root / "s"
    study.mkdir()
    rows = front_rows(in_tmp_root / "studies/paper/front.csv")[:50]
    cols = ["note_lab_power_W", "note_lab_efficiency", *reversed(list(rows[0]))]
    with open(study / "front.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, cols)
        w.writeheader()
        for r in rows:
            w.writerow({**r, "note_lab_power_W": "0.001", "note_lab_efficiency": "not measured"})
    code, _, err = run_cli("report", study, "--no-calibration")
    assert code == 0, err
    page = parse((study / "report.html").read_text(encoding="utf-8"))
    d = page.payload["designs"]
    assert d["n"] == 50 and d["columns"] == cols
    # a user's note_ columns are carried along unchecked (text reads as no number)
    assert d["raw"]["note_lab_power_W"] == [0.001] * 50 and d["raw"]["note_lab_efficiency"] == [None] * 50
    assert d["card"]["t_inner_mm"] == [None] * 50 and page.payload["named"] == []


@pytest.mark.parametrize("damage, message", [
    (lambda t: t.replace("power_W,", "watts,", 1), "lacks column(s) power_W"),
    (lambda t: t.replace("0.0,", "zero,", 1), "is not a number"),
])
def test_bad_front_csv_is_one_line_and_writes_nothing(in_tmp_root, run_cli, damage, message):
    study = in_tmp_root / "s"
    study.mkdir()
    (study / "front.csv").write_text(damage((in_tmp_root / "studies/paper/front.csv").read_text()))
    code, out, err = run_cli("report", study)
    assert code == 1 and message in err and err.count("\n") == 1 and "Traceback" not in err
    assert not list(study.glob("*.html")) and not list(study.glob(".*tmp"))


def test_missing_study_and_wrong_suffix(in_tmp_root, run_cli):
    code, _, err = run_cli("report", in_tmp_root / "nope")
    assert code == 1 and "no study directory" in err
    code, _, err = run_cli("report", "studies/paper", "--out", in_tmp_root / "r.txt")
    assert code == 1 and ".html" in err and not (in_tmp_root / "r.txt").exists()


def _fake_export(exports: Path, name: str, genes: dict):
    d = exports / name
    d.mkdir(parents=True)
    for suffix in (".3mf", "-TangoBlackPlus.stl", "-VeroWhitePlus.stl", "-build.md"):
        (d / f"{name}{suffix}").write_text("x")
    (d / f"{name}-build.json").write_text(json.dumps({"genes": {"si": genes}}))


def test_named_fins_link_their_exported_files_by_relative_path(in_tmp_root, run_cli):
    sols = load_solutions(in_tmp_root / "studies/paper/solutions.toml")
    exports = in_tmp_root / "exp"
    _fake_export(exports, "Fin1", sols.get("Fin1").design.as_dict())
    other = {**sols.get("Fin2").design.as_dict(), "length_m": 0.1}
    _fake_export(exports, "Fin2", other)
    out = in_tmp_root / "deep" / "dir" / "r.html"
    code, _, err = run_cli("report", "studies/paper", "--out", out, "--exports", exports)
    assert code == 0, err
    named = {f["name"]: f for f in parse(out.read_text(encoding="utf-8")).payload["named"]}
    hrefs = [f["href"] for f in named["Fin1"]["files"]]
    assert len(hrefs) == 5 and all(not h.startswith("/") for h in hrefs)
    assert all((out.parent / unquote(h)).resolve().is_file() for h in hrefs)
    assert named["Fin2"]["files"] == [] and "another design" in named["Fin2"]["export_note"]
    assert named["Fin3"]["files"] == [] and "not exported yet" in named["Fin3"]["export_note"]
    # issue 21: the hint is the command that exports *this* report's Fin3 (its solutions file,
    # calibration and export folder), and running it makes the card link Fin3's files
    command = ("fin-designer export --solution Fin3 --solutions studies/paper/solutions.toml "
               "--calibration calibration/calibration.toml --out exp")
    assert f"`{command}`" in named["Fin3"]["export_note"] and f"`{command.replace('Fin3', 'Fin2')}`" in \
        named["Fin2"]["export_note"]
    code, _, err = run_cli(*command.split()[1:], "--no-step")
    assert code == 0, err
    assert run_cli("report", "studies/paper", "--out", out, "--exports", exports)[0] == 0
    named = {f["name"]: f for f in parse(out.read_text(encoding="utf-8")).payload["named"]}
    assert named["Fin3"]["files"] and not named["Fin3"]["export_note"]


def test_study_store_adds_every_feasible_design_and_samples_a_large_cloud(in_tmp_root, run_cli, monkeypatch):
    from fin_designer.optimize.front import write_front_outputs
    from fin_designer.optimize.runner import run_study
    from fin_designer.optimize.testproblems import zdt1
    import fin_designer.optimize.study_files as data

    study = in_tmp_root / "z"
    run_study(study, population=12, generations=3, replicates=2, seed=5, workers=1, evaluate=zdt1, progress=False)
    front, _, _ = write_front_outputs(study)
    n_feasible = len(front.feasible_all["id"])
    code, out, err = run_cli("report", study, "--no-calibration")
    assert code == 0, err
    assert f"{n_feasible:,} of {n_feasible:,} feasible designs drawn" in out
    page = parse((study / "report.html").read_text(encoding="utf-8"))
    assert page.payload["designs"]["n"] == len(front)
    assert "studyseed5study.sqlite" in page.text_of["provenance"].replace(" ", "")  # settings from the store
    monkeypatch.setattr(data, "MAX_CLOUD", 10)
    code, out, err = run_cli("report", study, "--no-calibration", "--json")
    assert code == 0, err
    res = json.loads(out)
    assert res["feasible_total"] == n_feasible and res["feasible_drawn"] == 10
    text = (study / "report.html").read_text(encoding="utf-8")
    assert f"uniform random sample of 10" in text and f"{n_feasible:,} feasible designs" in text


chromium = pytest.mark.skipif(find_chromium() is None,
                              reason="Chromium is not installed (Debian: apt-get install chromium); "
                                     "the report's browser test needs it")


@chromium
def test_report_opens_in_headless_chromium(paper_report, tmp_path):
    from PIL import Image

    from fin_designer.report.browser import render, screenshot

    root, out = paper_report
    shown = render(out)
    assert shown.console == (), f"the page logged: {shown.console}"
    page = parse(shown.dom)
    # one drawn marker per front.csv row in Fig. 7, counted in the rendered SVG
    near = [s for s in load_solutions(root / "studies/paper/solutions.toml").solutions
            if s.predicted.get("front_distance", 0.0) > 0]  # drawn as diamonds beside the front (issue 21)
    assert page.points_in.get("fig-front") == len(front_rows(root / "studies/paper/front.csv")) + len(near)
    assert page.buttons == ["Fin1", "Fin2", "Fin3", "Fin4"]
    assert page.text_of.get("card-title") == "Fin1"              # a fin card is shown on load
    assert "printable" in page.text_of.get("card-check", "")
    assert 'data-errors="[]"' in shown.dom and 'data-ready="1"' in shown.dom
    # the address selects another card: a named fin, or a front row (1-based)
    fin3 = parse(render(out, fragment="Fin3").dom)
    v3 = load_solutions(root / "studies/paper/solutions.toml").get("Fin3").predicted["speed_m_s"] * 100
    assert fin3.text_of.get("card-title") == "Fin3" and f"{v3:.3f} cm/s" in fin3.text_of.get("card-predicted", "")
    n = len(front_rows(root / "studies/paper/front.csv"))
    row = parse(render(out, fragment=f"design-{n}").dom)
    assert row.text_of.get("card-title", "").startswith(f"front design {n} of {n}")
    png = screenshot(out, tmp_path / "shot.png")
    img = np.asarray(Image.open(png).convert("RGB"), float)
    assert img.shape[0] >= 1000 and img.shape[1] >= 1000
    assert img.std() > 20                                         # not one flat colour
    assert len(np.unique(img.reshape(-1, 3)[::7], axis=0)) > 200  # charts, text and colour scale drawn


@pytest.mark.slow
def test_pipeline_writes_the_report_last_and_prints_its_path(in_tmp_root, run_cli):
    out = in_tmp_root / "run"
    code, stdout, err = run_cli("pipeline", "--out", out, "--population", 8, "--generations", 2, "--replicates", 1,
                                "--count", 1, "--workers", 1, "--min-speed", 0, "--no-step")
    assert code == 0, err
    report = out / "report.html"
    assert f"report        {report}" in stdout
    assert json.loads((out / "summary.json").read_text())["report"] == "report.html"  # relative: no local path
    # issue 21: the title is the run's name, not the folder name "study"
    assert "<title>fin-designer report: run</title>" in report.read_text(encoding="utf-8")
    named = parse(report.read_text(encoding="utf-8")).payload["named"]
    assert [f["name"] for f in named] == ["Fin1"]
    hrefs = [f["href"] for f in named[0]["files"]]
    assert "exports/Fin1/Fin1.3mf" in hrefs and all((out / unquote(h)).is_file() for h in hrefs)
    # issue 21: the pipeline's hints reproduce the run's own fins, and a bare --solution reads them
    hints = [line.strip() for line in stdout.splitlines() if line.strip().startswith("fin-designer ")]
    assert hints == ["fin-designer simulate --solution Fin1 --solutions run/study/solutions.toml",
                     "fin-designer export --solution Fin1 --solutions run/study/solutions.toml "
                     "--calibration run/calibration.toml --out run/exports"]
    sheet = (out / "exports" / "Fin1" / "Fin1-build.json").read_bytes()
    code, stdout, err = run_cli(*hints[1].split()[1:], "--no-step")
    assert code == 0, err
    assert stdout.splitlines()[0] == "solutions: run/study/solutions.toml (given by --solutions)"
    again = json.loads((out / "exports" / "Fin1" / "Fin1-build.json").read_bytes())
    assert again["genes"] == json.loads(sheet)["genes"] and again["layup"] == json.loads(sheet)["layup"]
    code, stdout, err = run_cli("simulate", "--solution", "Fin1")
    assert stdout.splitlines()[0] == ("solutions: run/study/solutions.toml (the latest written by "
                                      "`fin-designer pipeline`; --solutions FILE for another)")


def test_a_store_with_sparse_settings_still_reports(in_tmp_root, run_cli):
    """A store from another tool or an older version may lack the bounds: fall back to Table I."""
    from fin_designer.optimize.store import StudyStore

    study = in_tmp_root / "sparse"
    study.mkdir()
    shutil.copy(in_tmp_root / "studies/paper/front.csv", study / "front.csv")
    store = StudyStore.create(study, {"settings": {"seed": 7, "problem": {"max_power_W": 1e-3}}})
    with store.conn:
        store.conn.executemany("INSERT INTO individuals (id, replicate, generation, speed_m_s, efficiency, power_W, "
                               "feasible) VALUES (?, 0, 0, ?, ?, ?, ?)",
                               [(i, 0.01 * i, 0.5, 1e-4, i % 2) for i in range(1, 31)])
    store.close()
    code, out, err = run_cli("report", study, "--no-calibration", "--json")
    assert code == 0, err
    res = json.loads(out)
    assert res["feasible_total"] == 15 and res["feasible_drawn"] == 15   # feasible = 1 rows only
    page = parse((study / "report.html").read_text(encoding="utf-8"))
    assert page.payload["limit_mW"] == pytest.approx(1.0)                # the store's limit wins


def test_fig7_draws_every_named_fin_with_its_distance_from_the_front(paper_report):
    """Issue 21 item 4: Fin3 and Fin4 of the shipped study come from near the front; Fig. 7 draws
    them (diamonds) and labels them with their distance from the front, as the PNG Fig. 7 does."""
    root, out = paper_report
    text = out.read_text(encoding="utf-8")
    sols = load_solutions(root / "studies/paper/solutions.toml")
    near = [s for s in sols.solutions if s.predicted.get("front_distance", 0.0) > 0]
    assert near, "the shipped study has named fins from near the front"
    fig = _figure(text, "fig-front")
    labels = [a["text"] for a in fig["layout"]["annotations"] if "Fin" in a.get("text", "")]
    assert len(labels) == len(sols.solutions)
    for s in sols.solutions:
        d = s.predicted.get("front_distance", 0.0)
        # a distance that rounds to 0.0 % is not said (issue 30: the label is shorter, so it fits)
        want = f"<b>{s.name}</b>" + (f" ({d:.1%} from the front)" if d and f"{d:.1%}" != "0.0%" else "")
        assert want in labels
    diamonds = [t for t in fig["data"] if t.get("name") == "named fin near the front"]
    assert len(diamonds) == 1
    xs = diamonds[0]["x"]
    xs = xs if isinstance(xs, list) else _decode(xs)
    np.testing.assert_allclose(sorted(xs), sorted(s.predicted["speed_m_s"] * 100 for s in near))
    # the 2 cm/s cut lies left of the whole front (3.5 cm/s and up): the axes fit the data and the
    # subtitle says the cut (issue 30), instead of a line that stretched the x axis down to 2
    cut = [a for a in fig["layout"]["annotations"] if "named fins only" in a.get("text", "")]
    assert not cut and not fig["layout"].get("shapes")
    assert "named fins only at >= 2 cm/s (the whole front)" in fig["layout"]["title"]["text"]
    assert fig["layout"]["xaxis"]["range"][0] > 3.0


def _decode(v):
    """plotly's typed-array encoding of a numeric array ({dtype, bdata})."""
    import base64

    return np.frombuffer(base64.b64decode(v["bdata"]), dtype=np.dtype(v["dtype"])).tolist()


def _figure(text: str, div_id: str) -> dict:
    """The Plotly figure of the chart ``div_id`` as written in the page (its newPlot call)."""
    import re

    m = re.search(r'Plotly\.newPlot\(\s*"' + re.escape(div_id) + r'",\s*(\[.*?\]),\s*(\{.*?\}),\s*\{"displaylogo"',
                  text, re.S)
    assert m, f"no Plotly.newPlot for {div_id}"
    return {"data": json.loads(m.group(1)), "layout": json.loads(m.group(2))}
