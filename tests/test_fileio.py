import pytest

from fin_designer.errors import DataFileError
from fin_designer.fileio import atomic_directory, atomic_write_text, read_toml, write_toml


def test_atomic_write_replaces_whole(tmp_path):
    p = tmp_path / "a" / "x.txt"
    atomic_write_text(p, "one")
    atomic_write_text(p, "two")
    assert p.read_text() == "two"
    assert [f.name for f in p.parent.iterdir()] == ["x.txt"]


def test_atomic_directory_leaves_nothing_on_failure(tmp_path):
    final = tmp_path / "out"
    with pytest.raises(RuntimeError):
        with atomic_directory(final) as d:
            (d / "half.stl").write_text("partial")
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_atomic_directory_swaps_old_for_new(tmp_path):
    final = tmp_path / "out"
    with atomic_directory(final) as d:
        (d / "a").write_text("1")
    with atomic_directory(final) as d:
        (d / "b").write_text("2")
    assert sorted(f.name for f in final.iterdir()) == ["b"]
    assert sorted(f.name for f in tmp_path.iterdir()) == ["out"]


def test_toml_round_trip_and_errors(tmp_path):
    p = write_toml(tmp_path / "c.toml", {"a": 1.5, "t": {"b": "x"}}, header="hello\nworld")
    assert p.read_text().startswith("# hello\n# world\n")
    assert read_toml(p) == {"a": 1.5, "t": {"b": "x"}}
    bad = tmp_path / "bad.toml"
    bad.write_text("a = [")
    with pytest.raises(DataFileError, match="not valid TOML"):
        read_toml(bad)
    with pytest.raises(DataFileError, match="not found"):
        read_toml(tmp_path / "missing.toml")


def test_atomic_outputs_get_ordinary_permissions(tmp_path):
    import os

    mask = os.umask(0o022)
    try:
        f = atomic_write_text(tmp_path / "f.txt", "x")
        with atomic_directory(tmp_path / "d") as d:
            atomic_write_text(d / "g.txt", "y")
        assert oct(f.stat().st_mode & 0o777) == oct(0o644)
        assert oct((tmp_path / "d").stat().st_mode & 0o777) == oct(0o755)
        assert oct((tmp_path / "d" / "g.txt").stat().st_mode & 0o777) == oct(0o644)
    finally:
        os.umask(mask)
