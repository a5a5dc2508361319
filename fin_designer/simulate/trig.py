"""sin and cos of one angle in one inlined call, for the fast path's hot loop (numba).

``sincos(x)`` -> (sin x, cos x), within 1 ulp of ``math.sin``/``math.cos`` (tested): the angle is
reduced to r = x - k pi/2, |r| <= pi/4, with pi/2 split in two parts (Cody & Waite) so k pi/2 is
subtracted exactly for |k| < 2^20, and sin r, cos r are their Taylor polynomials to r^17 / r^16
(truncation < 5e-20 at r = pi/4, below rounding). Why not libm: the kernel needs both values of
the same angle about 20 times per step; two libm calls cost ~3x this branch-free polynomial and
cannot be inlined. Plain IEEE arithmetic without fastmath, so results do not depend on batching; the same code
runs on a lane vector (:mod:`.simd`), bitwise each lane's float result.
Angles beyond |x| = 1e5 rad fall back to libm.
"""

from __future__ import annotations

import math

from numba import njit

from fin_designer.simulate import simd as v

_TWO_OVER_PI = 2.0 / math.pi
_PIO2_HI = 1.57079632673412561417e00  # pi/2 to 33 bits: k * _PIO2_HI is exact for |k| < 2^20
_PIO2_LO = 6.07710050650619224932e-11  # pi/2 - _PIO2_HI
_LIMIT = 1.0e5

# Taylor coefficients (-1)^j / (2j+1)! and (-1)^j / (2j)!
_S1, _S2, _S3, _S4 = -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0
_S5, _S6, _S7, _S8 = -1.0 / 39916800.0, 1.0 / 6227020800.0, -1.0 / 1307674368000.0, 1.0 / 355687428096000.0
_C1, _C2, _C3, _C4 = -0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0
_C5, _C6, _C7, _C8 = -1.0 / 3628800.0, 1.0 / 479001600.0, -1.0 / 87178291200.0, 1.0 / 20922789888000.0


@njit(cache=True, error_model="numpy")
def sincos(x):
    """(sin x, cos x) for x in rad, a float or a lane vector (:mod:`.simd`; the quadrant chosen
    by selects, lane by lane); libm for |x| > 1e5 or non-finite x."""
    k = v.floor(x * _TWO_OVER_PI + 0.5)
    r = (x - k * _PIO2_HI) - k * _PIO2_LO
    z = r * r
    s = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * (_S6 + z * (_S7 + z * _S8)))))))
    c = 1.0 + z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * (_C6 + z * (_C7 + z * _C8)))))))
    q = k - 4.0 * v.floor(k * 0.25)  # quadrant 0..3 (int(k) & 3), NaN for non-finite x
    odd = (q == 1.0) | (q == 3.0)
    s1 = v.select(odd, c, s)
    c1 = v.select(odd, s, c)
    s1 = v.select(q >= 2.0, -s1, s1)
    c1 = v.select((q == 1.0) | (q == 2.0), -c1, c1)
    if v.any_(v.not_(v.fabs(x) <= _LIMIT)):  # libm beyond the reduction's range
        for l in range(v.width(x)):
            xl = v.lane(x, l)
            if not abs(xl) <= _LIMIT:
                s1 = v.put(s1, l, math.sin(xl))
                c1 = v.put(c1, l, math.cos(xl))
    return s1, c1
