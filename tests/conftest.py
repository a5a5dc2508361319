"""Shared fixtures. Tests mirror the package: tests/test_<module>.py per fin_designer/<module>."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(autouse=True)
def _own_latest_solutions_record(tmp_path_factory, monkeypatch):
    """Each test keeps its own record of the latest solutions file (select and pipeline write one),
    so tests never change which solutions the developer's own `simulate --solution` reads."""
    record = tmp_path_factory.mktemp("latest") / "latest-solutions.txt"
    monkeypatch.setenv("FIN_DESIGNER_LATEST_SOLUTIONS", str(record))
    return record


@pytest.fixture
def run_cli(capsys):
    """Run the CLI in-process: returns (exit_code, stdout, stderr)."""
    from fin_designer.cli import main

    def _run(*argv: str):
        code = main([str(a) for a in argv])
        out = capsys.readouterr()
        return code, out.out, out.err

    return _run


@pytest.fixture
def in_tmp_root(tmp_path, monkeypatch):
    """A scratch project root with copies of the shipped data dirs (so tests never touch the repo)."""
    import shutil

    for name in ("materials", "profiles", "calibration", "data", "studies"):
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, tmp_path / name, ignore=shutil.ignore_patterns("*.sqlite*"))
    monkeypatch.setenv("FIN_DESIGNER_ROOT", str(tmp_path))
    monkeypatch.chdir(tmp_path)
    return tmp_path


os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture
def dask_client():
    """A Dask client on an in-process LocalCluster of two one-thread workers (skips without distributed)."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        yield client


def load_script(relative: str, name: str | None = None):
    """A repository script (``benchmarks/...py``, ``scripts/...py``) imported as a module, for its tests."""
    import importlib.util

    path = ROOT / relative
    spec = importlib.util.spec_from_file_location(name or path.stem, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
