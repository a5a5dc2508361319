"""Open a report in headless Chromium: the rendered DOM, the console output and a screenshot.

Used by the tests (does the page load cleanly?) and by ``fin-designer report --screenshot``
(docs/report.png). The browser runs offline: every host name resolves to nothing, so a page that
tried to fetch anything would log an error instead of silently using the network.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from fin_designer.errors import FinDesignerError, NotFoundError
from fin_designer.fileio import atomic_write_bytes
from fin_designer.ownership import figure_kind, tag_png

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
WINDOW = (1500, 2000)
_CONSOLE = re.compile(r":CONSOLE[^\]]*\]\s*(.*)")
#: The output kind of a screenshot (fin_designer/ownership.py): the tag :func:`screenshot` adds.
SCREENSHOT = figure_kind("report-screenshot", "a report screenshot")


class BrowserError(FinDesignerError, RuntimeError):
    """Chromium could not render the page (crashed, timed out)."""


@dataclass(frozen=True)
class Rendered:
    """The DOM after the page's scripts ran, and the console messages the browser logged."""

    dom: str
    console: tuple[str, ...]


def find_chromium() -> str | None:
    """Path of a Chromium-family browser, or None ($FIN_DESIGNER_CHROMIUM overrides the search)."""
    env = os.environ.get("FIN_DESIGNER_CHROMIUM")
    if env:
        return env if shutil.which(env) else None
    return next((path for path in map(shutil.which, CANDIDATES) if path), None)


def _run(page: Path, extra: list[str], timeout_s: float, fragment: str = "") -> subprocess.CompletedProcess:
    exe = find_chromium()
    if exe is None:
        raise NotFoundError("no Chromium found; install it (Debian: apt-get install chromium) or set "
                            "FIN_DESIGNER_CHROMIUM to the browser's path")
    url = Path(page).resolve().as_uri() + (f"#{fragment}" if fragment else "")
    with tempfile.TemporaryDirectory(prefix="fin-designer-chromium-") as profile:
        cmd = [exe, "--headless", "--disable-gpu", "--no-sandbox", "--no-first-run", "--disable-extensions",
               "--hide-scrollbars", f"--user-data-dir={profile}", "--host-resolver-rules=MAP * ~NOTFOUND",
               "--enable-logging=stderr", "--v=0", "--virtual-time-budget=15000",
               f"--window-size={WINDOW[0]},{WINDOW[1]}", *extra, url]
        try:
            return subprocess.run(cmd, capture_output=True, text=True, encoding="utf-8", errors="replace",
                                  timeout=timeout_s, check=False)
        except subprocess.TimeoutExpired:
            raise BrowserError(f"Chromium did not finish rendering {page} within {timeout_s:.0f} s; "
                               "retry on a less busy machine") from None


def render(page: Path, timeout_s: float = 180.0, fragment: str = "") -> Rendered:
    """Load ``page`` from file:// (``#fragment`` appended when given), let its scripts run, return the
    serialised DOM and the console lines."""
    proc = _run(page, ["--dump-dom"], timeout_s, fragment)
    if proc.returncode != 0 or "<html" not in proc.stdout:
        raise BrowserError(f"Chromium failed on {page} (exit {proc.returncode}): {proc.stderr.strip()[-300:]}")
    console = tuple(m.group(1) for m in map(_CONSOLE.search, proc.stderr.splitlines()) if m)
    return Rendered(proc.stdout, console)


def screenshot(page: Path, png: Path, timeout_s: float = 180.0) -> Path:
    """Save a PNG of the top :data:`WINDOW` pixels of ``page``, tagged as fin-designer's own (so a
    rerun recognises it) and written atomically."""
    with tempfile.TemporaryDirectory(prefix="fin-designer-screenshot-") as tmp:
        shot = Path(tmp) / "page.png"
        proc = _run(page, [f"--screenshot={shot}"], timeout_s)
        if proc.returncode != 0 or not shot.is_file() or shot.stat().st_size == 0:
            raise BrowserError(f"Chromium could not screenshot {page} (exit {proc.returncode}): "
                               f"{proc.stderr.strip()[-300:]}")
        data = shot.read_bytes()
    Path(png).parent.mkdir(parents=True, exist_ok=True)
    return atomic_write_bytes(png, tag_png(data, SCREENSHOT))
