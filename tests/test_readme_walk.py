"""Every command line of README.md, in order, in a fresh-clone-like copy of the repository; then the
shipped studies must be byte-identical (issue 30: "the shipped studies are byte-identical after
running every README line in order"), and so must the active calibration.

The walker reads README.md's code blocks (fenced, or indented by four spaces), joins lines
continued with a backslash, drops comments, and keeps every line that starts with `fin-designer`,
`python` or `.venv/bin/...`. Each one is run (`fin-designer` as `python -m fin_designer`, `python`
as this interpreter) with FIN_DESIGNER_ROOT set to the copy, or matched by one rule of SKIP (never
run here, with the reason) or LONG (minutes each: run only when FIN_DESIGNER_README_ALL=1). A
command line that matches no rule and is not run is impossible: a new README line is run or given
a reason. Text around the commands may change freely.
"""

from __future__ import annotations

import hashlib
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ("studies/paper", "studies/graded", "studies/taper")

#: Lines never run by this test: (pattern searched in the command line, why).
SKIP = (
    (r"-m venv", "creates a virtual environment and installs the package: this test already runs in one"),
    (r"^fin-designer pipeline --paper", "the paper's scale, 2.0 M swims: hours"),
    (r"^(\.venv/bin/)?python3? benchmarks/", "a benchmark: minutes of timing on an otherwise idle machine"),
    (r"thick\.csv|my-robot\.toml", "placeholders for your own thicker specimens and robot profile"),
    (r"--designs in\.csv", "a placeholder for your own table of designs"),
)
#: Lines that take minutes each under load: run only with FIN_DESIGNER_README_ALL=1.
LONG = (
    (r"^fin-designer pipeline( |$)", "a whole pipeline: 1.5 min on 2 idle cores, several under load"),
)
#: A line's time limit, s (a hang fails the test instead of stopping the suite).
LINE_TIMEOUT_S = 900


def _blocks(text: str) -> list[list[str]]:
    """The code blocks of a Markdown text, each a list of its lines."""
    blocks, current, fenced, prev_blank = [], None, False, True
    for line in text.splitlines():
        if line.lstrip().startswith("```"):
            if fenced:
                blocks.append(current)
                current, fenced = None, False
            else:
                if current is not None:
                    blocks.append(current)
                current, fenced = [], True
            continue
        if fenced:
            current.append(line)
            continue
        indented = line.startswith("    ") and line.strip()
        if indented and (current is not None or prev_blank):
            if current is None:
                current = []
            current.append(line)
        elif line.strip() and current is not None:
            blocks.append(current)
            current = None
        prev_blank = not line.strip()
    if current is not None:
        blocks.append(current)
    return blocks


def readme_commands(text: str) -> list[str]:
    """The command lines of ``text``'s code blocks, in order (continuations joined, comments cut)."""
    commands = []
    for block in _blocks(text):
        joined, buf = [], ""
        for line in block:
            s = line.strip()
            if s.endswith("\\"):
                buf += s[:-1] + " "
                continue
            joined.append(buf + s)
            buf = ""
        if buf:
            joined.append(buf)
        for line in joined:
            try:
                words = shlex.split(line, comments=True)
            except ValueError:
                continue
            if words and re.match(r"^(fin-designer|python3?|\.venv/bin/\S+)$", words[0]):
                commands.append(shlex.join(words))
    return commands


def _rule(command: str, rules) -> str | None:
    return next((why for pattern, why in rules if re.search(pattern, command)), None)


def _argv(command: str) -> list[str]:
    words = shlex.split(command)
    head = words[0].split("/")[-1]
    if head == "fin-designer":
        return [sys.executable, "-m", "fin_designer", *words[1:]]
    if head.startswith("python"):
        return [sys.executable, *words[1:]]
    raise AssertionError(f"no rule runs {command!r}")


def _copy_repository(dest: Path) -> None:
    """The files a fresh clone has (git's list; without git: the data directories and scripts)."""
    try:
        names = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True,
                               timeout=60).stdout.decode().split("\0")
    except (OSError, subprocess.SubprocessError):
        names = [p.relative_to(ROOT).as_posix() for d in ("materials", "profiles", "calibration", "data", "studies",
                                                          "scripts", "exports") for p in (ROOT / d).rglob("*")
                 if p.is_file() and "study.sqlite" not in p.name]
    for name in filter(None, names):
        src = ROOT / name
        if name.startswith(("fin_designer/", "tests/")) or not src.is_file():
            continue  # the package comes from PYTHONPATH, as an installed one would
        (dest / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dest / name)


def _tree(root: Path) -> dict[str, str]:
    return {p.relative_to(root).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def test_the_walker_reads_blocks_continuations_and_comments():
    text = ("Intro `fin-designer not-a-block`\n\n    fin-designer simulate --a 1 \\\n        --b 2   # note\n"
            "    .venv/bin/python x.py\n\ntext\n\n```bash\npython3 -m venv .venv && .venv/bin/fin-designer pipeline\n"
            "echo hi\n```\n\n- a list\n  fin-designer not-code\n")
    assert readme_commands(text) == ["fin-designer simulate --a 1 --b 2", ".venv/bin/python x.py",
                                     "python3 -m venv .venv '&&' .venv/bin/fin-designer pipeline"]


def test_every_readme_line_has_a_rule_or_runs():
    commands = readme_commands((ROOT / "README.md").read_text(encoding="utf-8"))
    assert len(commands) > 20
    for c in commands:
        if _rule(c, SKIP) is None and _rule(c, LONG) is None:
            _argv(c)  # runnable as written: fin-designer or python


@pytest.mark.slow
def test_every_readme_line_in_order_leaves_the_shipped_studies_byte_identical(tmp_path):
    root = tmp_path / "clone"
    root.mkdir()
    _copy_repository(root)
    shipped = {d: _tree(root / d) for d in SHIPPED}  # as git has them (a local study.sqlite is not copied)
    active = (root / "calibration" / "calibration.toml").read_bytes()
    env = {k: v for k, v in os.environ.items() if k != "FIN_DESIGNER_LATEST_SOLUTIONS"}
    env.update(FIN_DESIGNER_ROOT=str(root), MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join(filter(None, (str(ROOT), env.get("PYTHONPATH")))))
    run_all = os.environ.get("FIN_DESIGNER_README_ALL") == "1"
    ran, skipped = [], []
    for command in readme_commands((ROOT / "README.md").read_text(encoding="utf-8")):
        why = _rule(command, SKIP) or (None if run_all else _rule(command, LONG))
        if why is not None:
            skipped.append((command, why))
            continue
        proc = subprocess.run(_argv(command), cwd=root, env=env, capture_output=True, text=True,
                              timeout=LINE_TIMEOUT_S, stdin=subprocess.DEVNULL)
        assert proc.returncode == 0, f"README line failed: {command}\n{proc.stderr[-2000:]}"
        ran.append(command)
    assert len(ran) > 15, ran
    for d in SHIPPED:
        assert _tree(root / d) == shipped[d], f"{d} changed after the README's lines ran"
    # `calibrate data/loadcell.csv` keeps it; the other calibrate lines write their --out files
    assert (root / "calibration" / "calibration.toml").read_bytes() == active
    print(f"ran {len(ran)} README lines; skipped {len(skipped)}:\n" + "\n".join(f"  {c}: {w}" for c, w in skipped))
