"""Progress for long jobs: a tqdm bar on a terminal, plain periodic lines when there is none.

Without a terminal (CI, ``nohup``, output to a log file) a bar is noise, and no output at all
looks like a hang, so long jobs print one line every :data:`EVERY_S` seconds instead.
"""

from __future__ import annotations

import sys

import time

from tqdm.auto import tqdm

#: Seconds between plain progress lines (``FIN_DESIGNER_PROGRESS_S`` overrides it).
EVERY_S = 5.0


def progress(total: int | None = None, desc: str = "", *, enabled: bool | None = None, unit: str = "it", **kw):
    """A tqdm bar on stderr. ``enabled=None`` shows it only when stderr is a terminal."""
    if enabled is None:
        enabled = sys.stderr.isatty()
    return tqdm(total=total, desc=desc, disable=not enabled, unit=unit, file=sys.stderr, dynamic_ncols=True, **kw)


class PeriodicLines:
    """Print a line on stderr at most every ``every_s`` seconds (the first one at once)."""

    def __init__(self, every_s: float | None = None, file=None):
        if every_s is None:
            from fin_designer.paths import env_seconds

            every_s = env_seconds("FIN_DESIGNER_PROGRESS_S", EVERY_S)
        self.every_s = every_s
        self.file = file if file is not None else sys.stderr
        self._last = None

    def line(self, text: str, *, final: bool = False) -> bool:
        """Print ``text`` if the interval has passed (always when ``final``); True if printed."""
        now = time.monotonic()
        if not final and self._last is not None and now - self._last < self.every_s:
            return False
        self._last = now
        print(text, file=self.file, flush=True)
        return True
