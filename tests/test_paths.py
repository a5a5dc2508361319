"""Where data files are found: $FIN_DESIGNER_ROOT, else the repository beside the package, else the cwd."""

from __future__ import annotations

from pathlib import Path

import pytest

from fin_designer import paths

REPO = Path(paths.__file__).resolve().parent.parent


def test_environment_variable_wins(tmp_path, monkeypatch):
    monkeypatch.setenv("FIN_DESIGNER_ROOT", str(tmp_path / "elsewhere" / ".." / "root"))
    assert paths.project_root() == (tmp_path / "root").resolve()


def test_home_in_the_environment_variable_is_expanded(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.setenv("FIN_DESIGNER_ROOT", "~/proj")
    assert paths.project_root() == (tmp_path / "proj").resolve()


def test_without_the_variable_the_repository_beside_the_package_is_the_root(tmp_path, monkeypatch):
    monkeypatch.delenv("FIN_DESIGNER_ROOT", raising=False)
    monkeypatch.chdir(tmp_path)  # the current directory must not matter while materials/ is beside the package
    assert (REPO / "materials").is_dir()
    assert paths.project_root() == REPO


def test_an_installed_package_without_data_falls_back_to_the_current_directory(tmp_path, monkeypatch):
    monkeypatch.delenv("FIN_DESIGNER_ROOT", raising=False)
    fake_pkg = tmp_path / "site-packages" / "fin_designer"
    fake_pkg.mkdir(parents=True)
    monkeypatch.setattr(paths, "__file__", str(fake_pkg / "paths.py"))
    monkeypatch.chdir(tmp_path)
    assert paths.project_root() == tmp_path


@pytest.mark.parametrize("func, relative", [
    (paths.materials_dir, "materials"),
    (paths.profiles_dir, "profiles"),
    (paths.default_calibration_path, "calibration/calibration.toml"),
    (paths.default_solutions_path, "studies/paper/solutions.toml"),
    (paths.exports_dir, "exports"),
    (paths.default_robot_path, "profiles/robot-14cm.toml"),
])
def test_every_default_location_is_under_the_root(tmp_path, monkeypatch, func, relative):
    monkeypatch.setenv("FIN_DESIGNER_ROOT", str(tmp_path))
    assert func() == tmp_path.resolve() / relative


def test_the_shipped_defaults_exist_in_the_repository(monkeypatch):
    monkeypatch.setenv("FIN_DESIGNER_ROOT", str(REPO))
    for path in (paths.default_robot_path(), paths.default_calibration_path(), paths.default_solutions_path(),
                 paths.materials_dir() / "connex350.toml"):
        assert path.is_file(), path
