import pytest

from fin_designer.errors import DataFileError
from fin_designer.fileio import atomic_directory, atomic_write_text, first_difference, read_toml, write_toml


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


def test_write_errors_are_one_clear_export_error(tmp_path):
    import os

    from fin_designer.errors import ExportError

    d = tmp_path / "adir"
    d.mkdir()
    with pytest.raises(ExportError, match=r"it is a directory; give a file name"):
        atomic_write_text(d, "x")
    f = tmp_path / "afile"
    f.write_text("")
    with pytest.raises(ExportError, match=r"is a file, not a directory"):
        atomic_write_text(f / "x.txt", "x")
    with pytest.raises(ExportError, match=r"name too long"):
        atomic_write_text(tmp_path / ("n" * 300), "x")
    if os.geteuid() != 0:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o555)
        with pytest.raises(ExportError, match=r"not writable"):
            atomic_write_text(ro / "x.txt", "x")


def test_disk_full_names_the_file_and_the_fix(tmp_path, monkeypatch):
    import errno
    import os

    from fin_designer.errors import ExportError

    def full(*a, **k):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(ExportError, match=r"cannot write .*x\.txt: No space left on device; the disk is full"):
        atomic_write_text(tmp_path / "x.txt", "x")
    assert list(tmp_path.iterdir()) == []


def test_non_utf8_toml_is_a_data_file_error(tmp_path):
    p = tmp_path / "latin1.toml"
    p.write_bytes('name = "caf\xe9"\n'.encode("latin-1"))
    with pytest.raises(DataFileError, match=r"not UTF-8 \(at byte offset \d+\); save it as UTF-8 TOML"):
        read_toml(p, "robot profile")
    with pytest.raises(DataFileError, match=r"is a directory"):
        read_toml(tmp_path, "robot profile")


def test_stale_temporaries_of_dead_processes_are_removed(tmp_path):
    import os
    import subprocess
    import sys

    # a real process that has exited: its pid is free
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    stale_dir = tmp_path / f".Fin2.{dead}.abcd.tmp"
    stale_dir.mkdir()
    (stale_dir / "half.stl").write_text("partial")
    stale_file = tmp_path / f".Fin2.{dead}.efgh.tmp"
    stale_file.write_text("x")
    live = tmp_path / f".Fin2.{os.getppid()}.ijkl.tmp"  # a running process's: kept
    live.mkdir()
    legacy = tmp_path / ".Fin2.mnop.tmp"  # an older version's, an hour old
    legacy.mkdir()
    os.utime(legacy, (0, 0))
    other = tmp_path / f".Fin2.x.{dead}.qrst.tmp"  # another file's temporary
    other.write_text("y")
    with atomic_directory(tmp_path / "Fin2") as d:
        (d / "a").write_text("1")
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == sorted(["Fin2", live.name, other.name])


def test_first_difference_gives_floats_a_tolerance_and_nothing_else():
    """The keep-if-unchanged rule: floats within 1e-9 relative (or a round-off floor of their unit),
    everything else exactly and of the same type."""
    base = {"a_Pa": 1445445512.5458062, "n": [10, 34], "name": "three-layer", "ok": True,
            "t": {"x_m": 3e-4, "r": 2.45e-16}, "nan": float("nan")}
    same = {**base, "a_Pa": 1445445512.5458064, "t": {"x_m": 3e-4 * (1 + 1e-12), "r": 4.9e-16}}
    assert first_difference(base, base) is None and first_difference(base, same) is None
    assert first_difference({"rmse_Pa": 1.76e-7}, {"rmse_Pa": 3.1e-7}) is None  # round-off of a 1e9 Pa fit
    for key, value, where in [("a_Pa", 1445445512.5458062 * (1 + 1e-6), "a_Pa"), ("n", [10, 35], "n[1]"),
                              ("n", [10], "n: 2 items"), ("name", "three_layer", "name"), ("ok", 1, "ok"),
                              ("t", {"x_m": 3e-4 * (1 + 1e-8), "r": 2.45e-16}, "t.x_m"), ("nan", 1.0, "nan"),
                              ("t", {"x_m": 3e-4}, "t: keys ['r']"), ("n", [10.0, 34], "n[0]")]:
        found = first_difference(base, {**base, key: value})
        assert found is not None and found.startswith(where), (key, found)
    assert first_difference(float("inf"), float("inf")) is None and first_difference(float("inf"), 1e308) is not None
    assert first_difference(1.0, 1.0 + 1e-6, rel_tol=1e-5) is None and first_difference(0.0, 1e-13, abs_tol=0.0) is not None


def test_a_fifo_or_device_is_refused_as_an_input_without_waiting(tmp_path):
    import os

    from fin_designer.fileio import read_bytes

    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    with pytest.raises(DataFileError, match=r"is a named pipe \(FIFO\), not a robot profile; give a regular file"):
        read_toml(fifo, "robot profile")
    with pytest.raises(DataFileError, match=r"is a character device, not a file"):
        read_bytes("/dev/null", "file")
    p = tmp_path / "x.bin"
    p.write_bytes(b"0123456789")
    assert read_bytes(p, "file", 4) == b"0123" and read_bytes(p, "file") == b"0123456789"
