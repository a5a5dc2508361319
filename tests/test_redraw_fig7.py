"""scripts/redraw_fig7.py: a shipped study's Fig. 7 redrawn from the files it ships, by fig7_front."""

from __future__ import annotations

import shutil

import pytest

from fin_designer.ownership import FIGURE_TAG
from tests.conftest import ROOT, load_script


@pytest.mark.parametrize("study", ["paper", "graded"])
def test_fig7_is_redrawn_from_the_shipped_files_alone(tmp_path, study):
    copy = tmp_path / study
    shutil.copytree(ROOT / "studies" / study, copy, ignore=shutil.ignore_patterns("*.sqlite*"))
    fig = copy / "figures" / "fig7_front.png"
    fig.write_bytes(b"old")
    before = {p.name: p.read_bytes() for p in copy.iterdir() if p.is_file()}
    assert load_script("scripts/redraw_fig7.py").main([str(copy)]) == 0
    data = fig.read_bytes()
    assert data.startswith(b"\x89PNG\r\n\x1a\n") and FIGURE_TAG.encode() in data
    # it writes Fig. 7 and nothing else: the study's own files are untouched
    assert {p.name: p.read_bytes() for p in copy.iterdir() if p.is_file()} == before
