"""Comparing a shipped file with what a fresh run writes, at a stated tolerance (never bit for bit:
the last digits of a fit, an exp or a sum depend on the machine's BLAS, libm and SIMD width)."""

from __future__ import annotations

import re

_NUMBER = re.compile(r"^[+-]?(\d+)(?:\.(\d*))?$")


def assert_same_table(got: str, want: str) -> None:
    """A CSV text with numbers printed to a fixed number of decimals (the synthetic examples):
    comment lines, labels, integers and the number of decimals exactly, each number within one unit of its
    last printed digit (a last-bit difference can move a value across a rounding boundary)."""
    got_lines, want_lines = got.splitlines(), want.splitlines()
    assert len(got_lines) == len(want_lines)
    for i, (g, w) in enumerate(zip(got_lines, want_lines), 1):
        if w.startswith("#") or g.startswith("#"):
            assert g == w, f"line {i}"
            continue
        gc, wc = g.split(","), w.split(",")
        assert len(gc) == len(wc), f"line {i}"
        for a, b in zip(gc, wc):
            ma, mb = _NUMBER.match(a), _NUMBER.match(b)
            if ma is None or mb is None or mb.group(2) is None:  # a label or an integer (a replicate)
                assert a == b, f"line {i}: {a!r} != {b!r}"
                continue
            decimals = len(mb.group(2) or "")
            assert len(ma.group(2) or "") == decimals, f"line {i}: {a!r} != {b!r}"
            assert abs(float(a) - float(b)) <= 1.0001 * 10.0 ** -decimals, f"line {i}: {a!r} != {b!r}"
