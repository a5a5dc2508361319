"""No tracked source or doc file carries a merge's conflict markers (a docstring hides them from
Python, so nothing else would fail)."""

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MARKERS = ("<<<<<<< ", ">>>>>>> ", "=======\n")


def _tracked():
    out = subprocess.run(["git", "ls-files", "-z", "--", "*.py", "*.md", "*.toml", "*.csv", "*.cfg", "*.txt"],
                         cwd=ROOT, capture_output=True, check=False)
    if out.returncode != 0:  # not a git checkout (an sdist): check the package and docs instead
        return [p for d in ("fin_designer", "docs", "tests") for p in (ROOT / d).rglob("*") if p.suffix in (".py", ".md")]
    return [ROOT / n for n in out.stdout.decode().split("\0") if n]


def markers(paths) -> list[str]:
    """``file:line`` of every conflict-marker line in ``paths``."""
    found = []
    for path in paths:
        if not path.is_file():
            continue
        for i, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(True), 1):
            if line.startswith(MARKERS[:2]) or (line == MARKERS[2] and path.suffix == ".py"):
                found.append(f"{path.name}:{i}")
    return found


def test_no_conflict_markers():
    found = markers(_tracked())
    assert not found, f"merge conflict markers at {', '.join(found[:10])}"


def test_the_check_sees_a_marker(tmp_path):
    bad = tmp_path / "x.py"
    bad.write_text('"""doc\n<<<<<<< HEAD\na\n=======\nb\n>>>>>>> other\n"""\n')
    assert markers([bad]) == ["x.py:2", "x.py:4", "x.py:6"]
