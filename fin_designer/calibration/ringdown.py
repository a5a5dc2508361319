"""Cantilever ring-down tests: a strict CSV reader and the damped-oscillation fit of each record.

A specimen (the same coupons as the load-cell test) is clamped, deflected at the tip and released;
a displacement sensor samples the tip, x(t). One row per sample; ``#`` lines are comments; blank
lines are skipped. Columns (any order, unit in every numeric name)::

    specimen, t_inner_mm, replicate, length_mm, width_mm, thickness_mm, t_s, tip_displacement_mm

The specimen's free length, width and measured thickness are on every row and equal within a
record (one ``replicate`` of one ``specimen``), as in the load-cell CSV, whose unit and column
rules hold (time in s, ms or us).

Per record (:func:`fit_record`, whose docstring gives the steps; docs/calibration.md, "Fitting
one record", the choices)::

    x(t) = exp(-a (t - t0)) (C cos(w_d (t - t0)) + S sin(w_d (t - t0))) + x0
    a = zeta w_n,  w_d = w_n sqrt(1 - zeta^2)   =>  w_n = sqrt(a^2 + w_d^2), zeta = a / w_n

by nonlinear least squares (analytic Jacobian, then :func:`_polish`), with the log-decrement
zeta, delta / sqrt(4 pi^2 + delta^2), reported beside it as a cross-check. The natural frequency
gives a dynamic modulus (first cantilever mode, :func:`dynamic_modulus_Pa`). Per specimen
(:func:`summarize`): mean and sample std of the records' damping ratios and frequencies, the
dynamic modulus beside the static Eq. 7 one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from fin_designer.calibration.loadcell import Coupon, per_specimen, read_groups, sample_sd, specimen_format
from fin_designer.calibration.model import DampingSpecimen
from fin_designer.csvunits import LENGTH_UNITS
from fin_designer.errors import CalibrationError, DataFileError
from fin_designer.quantities import factors

TIME_UNITS = factors("s", "ms", "us")
#: quantity -> (unit table, canonical column name); longest prefix wins ("tip_displacement" before "t"),
#: and "t" with a unit holding "_" ("t_iner_mm") is a misspelt column, not a time with an odd unit
CANONICAL, _parse_header = specimen_format({"tip_displacement": (LENGTH_UNITS, "tip_displacement_mm"),
                                            "t": (TIME_UNITS, "t_s")}, order=("t", "tip_displacement"), short=("t",))

BETA1_L = 1.8751040687119611  # first root of cos(x) cosh(x) = -1 (clamped-free beam)
MIN_CYCLES = 3  # cycles above the noise, after the first, a record must keep
NOISE_FACTOR = 3.0  # the fit window ends where the envelope falls to this many noise sds
MIN_SAMPLES_PER_CYCLE = 4.0
MIN_PROMINENCE = 6.0  # spectral peak / median below this: no oscillation, only noise (white noise: ~3)
LOGDEC_NOISE_FACTOR = 10.0  # the log-decrement cross-check uses peaks above this many noise sds


@dataclass(frozen=True, eq=False)
class Record(Coupon):
    """One ring-down record of one specimen, SI. ``rows`` are the file lines of its samples."""

    t_s: np.ndarray
    x_m: np.ndarray
    rows: tuple[int, ...]
    path: str = ""


def read_ringdown(path: str | Path) -> tuple[Record, ...]:
    """Read and validate a ring-down CSV; records in order of first appearance.

    Checks: numbers finite; length, width, thickness > 0; 0 <= t_inner <= thickness; one t_inner
    per specimen; one length/width/thickness per record; time strictly increasing within a record;
    >= 20 samples per record. Whether a record oscillates enough is checked by :func:`fit_record`.
    """
    path = Path(path)
    groups = read_groups(path, "ring-down CSV", CANONICAL, _parse_header, "add one row per displacement sample",
                         series=("t", "tip_displacement"), increasing=("t",), group="record",
                         meaning="one record is one specimen",
                         disorder=lambda key, rec: f"time does not increase within record {rec['replicate']!r} of "
                                                   f"specimen {rec['specimen']!r}; list each record's samples in time "
                                                   "order, without repeats")
    out = []
    for (specimen, replicate), g in groups.items():
        if len(g["rows"]) < 20:
            raise DataFileError(path, f"record {replicate!r} of specimen {specimen!r} has {len(g['rows'])} samples; "
                                      f"a ring-down fit needs >= 20 (sample at >= 10 per cycle for >= 5 cycles)",
                                row=g["rows"][0])
        out.append(Record(specimen=specimen, replicate=replicate, t_inner_m=g["t_inner"],
                          length_m=g["dims"]["length"], width_m=g["dims"]["width"], thickness_m=g["dims"]["thickness"],
                          t_s=np.array(g["t"]), x_m=np.array(g["tip_displacement"]), rows=tuple(g["rows"]),
                          path=str(path)))
    return tuple(out)


# ---------------------------------------------------------------------------------------------
# the fit of one record


@dataclass(frozen=True)
class RecordFit:
    """The damped-oscillation fit of one record (SI).

    zeta : damping ratio (fraction of critical) of the least-squares fit.
    damped_frequency_Hz, natural_frequency_Hz : w_d / 2 pi and w_n / 2 pi.
    zeta_logdec : the logarithmic-decrement estimate over the same window (cross-check).
    r2, rms_residual_m : goodness of fit over the window; noise_m : the residual sd.
    amplitude_m : X at the window start; offset_m : x0.
    window_s : (start, end) of the fitted window; cycles : cycles in it; n_samples : samples in it.
    modulus_Pa : the dynamic modulus (:func:`dynamic_modulus_Pa`), when the density is known.
    """

    specimen: str
    replicate: str
    first_row: int
    zeta: float
    damped_frequency_Hz: float
    natural_frequency_Hz: float
    zeta_logdec: float
    r2: float
    rms_residual_m: float
    amplitude_m: float
    offset_m: float
    window_s: tuple[float, float]
    cycles: float
    n_samples: int
    modulus_Pa: float = math.nan


def _crossings(t, y):
    """Times where y changes sign (linear interpolation between samples)."""
    s = np.signbit(y)
    i = np.nonzero(s[1:] != s[:-1])[0]
    return t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])


def _half_cycle_peaks(t, y, cross):
    """Largest |y| between successive crossings, refined by a parabola through the 3 samples around it."""
    times, amps = [], []
    for lo, hi in zip(cross[:-1], cross[1:]):
        idx = np.nonzero((t > lo) & (t < hi))[0]
        if idx.size == 0:
            continue
        k = idx[np.argmax(np.abs(y[idx]))]
        a = abs(y[k])
        tk = t[k]
        if 0 < k < t.size - 1 and np.isclose(t[k + 1] - t[k], t[k] - t[k - 1], rtol=1e-3):
            ym, y0, yp = np.abs(y[k - 1:k + 2])
            den = ym - 2 * y0 + yp
            if den < 0:
                u = 0.5 * (ym - yp) / den
                a = y0 - 0.25 * (ym - yp) * u
                tk = t[k] + u * (t[k + 1] - t[k])
        times.append(tk)
        amps.append(a)
    return np.array(times), np.array(amps)


def _logdec_zeta(t, y, half, *, floor: float = 0.0, floor_relative: float = 0.0) -> float:
    """zeta from the logarithmic decrement of y's half-cycle peaks above ``floor`` and above
    ``floor_relative`` x the largest (NaN with fewer than 3). Crossings closer than half a
    half-period to the last kept one are noise chatter near zero and dropped."""
    kept = []
    for c in _crossings(t, y):
        if not kept or c - kept[-1] > 0.5 * half:
            kept.append(c)
    tp, ap = _half_cycle_peaks(t, y, np.array(kept))
    keep = ap > max(floor, floor_relative * ap.max(initial=0.0))
    if keep.sum() < 3:
        return math.nan
    slope, _ = np.polyfit(tp[keep], np.log(ap[keep]), 1)
    return float(zeta_from_decrement(-slope * 2 * half))


def zeta_from_decrement(delta):
    """zeta = delta / sqrt(4 pi^2 + delta^2) for a logarithmic decrement delta per cycle (exact, viscous)."""
    delta = np.asarray(delta, float)
    return delta / np.sqrt(4 * np.pi**2 + delta**2)


def _model(p, tau):
    a, wd, C, S, x0 = p
    e = np.exp(-a * tau)
    return e * (C * np.cos(wd * tau) + S * np.sin(wd * tau)) + x0


def _jacobian(p, tau):
    """d _model / d (a, w_d, C, S, x0), analytic: a finite-difference Jacobian (step ~1e-8) turns
    the last-bit differences of one machine's exp/cos from another's into 1e-8 differences of the
    derivative, and the fitted zeta into 1e-10 ones, where the analytic one keeps them at round-off."""
    a, wd, C, S, _ = p
    e = np.exp(-a * tau)
    c, s = np.cos(wd * tau), np.sin(wd * tau)
    osc = C * c + S * s
    return np.column_stack([-tau * e * osc, tau * e * (S * c - C * s), e * c, e * s, np.ones_like(tau)])


def _lsq(tau, x, a0, wd0):
    e = np.exp(-a0 * tau)  # the start: the best C, S, x0 for a0, wd0 (linear least squares)
    A = np.column_stack([e * np.cos(wd0 * tau), e * np.sin(wd0 * tau), np.ones_like(tau)])
    (C, S, x0), *_ = np.linalg.lstsq(A, x, rcond=None)
    scale = max(float(np.max(np.abs(x - np.median(x)))), 1e-12)
    p0 = np.array([a0, wd0, C / scale, S / scale, x0 / scale])
    res = least_squares(lambda p: _model(p, tau) - x / scale, p0, jac=lambda p: _jacobian(p, tau),
                        bounds=([0, 0.2 * wd0, -np.inf, -np.inf, -np.inf], [np.inf, 5 * wd0, np.inf, np.inf, np.inf]),
                        x_scale="jac", method="trf")
    p = _polish(res.x, tau, x / scale, (0.0, 0.2 * wd0), (math.inf, 5 * wd0))
    p[2:] *= scale
    return p, _model(p, tau) - x


def _polish(p, tau, y, lower, upper, steps: int = 6):
    """Gauss-Newton steps from least_squares' answer to the minimum itself. least_squares stops
    when a step changes the cost by < 1e-8 relative, where the parameters can still be 1e-10 off;
    a last-bit difference of another machine's exp/cos moves that stop, so zeta moved by 1e-10
    from machine to machine. At the minimum the answer is the same to round-off everywhere. The
    cost cannot judge these steps (a 1e-10 error changes it by 1e-20): a step is taken while it
    stays inside the bounds of (a, w_d) and does not raise the cost beyond round-off, until it is
    round-off itself."""
    cost = float(np.sum((_model(p, tau) - y) ** 2))
    for _ in range(steps):
        step, *_ = np.linalg.lstsq(_jacobian(p, tau), y - _model(p, tau), rcond=None)
        q = p + step
        if not (lower[0] <= q[0] <= upper[0] and lower[1] <= q[1] <= upper[1]):
            break
        c = float(np.sum((_model(q, tau) - y) ** 2))
        if not c <= cost * (1 + 1e-12):
            break
        p, cost = q, min(c, cost)
        if np.all(np.abs(step) <= 1e-15 * np.maximum(np.abs(p), 1e-300)):
            break
    return p.copy()


def _fft_frequency(t, y) -> tuple[float, float]:
    """Angular frequency of the spectral peak of y(t) (resampled onto a uniform grid, zero-padded) and its
    prominence: peak amplitude / median amplitude of the spectrum. No taper: a free decay is already
    concentrated at the record's start, where a taper would weigh it down. Peaks below 2 cycles per
    record (the offset's leakage) are not considered."""
    n = t.size
    grid = np.linspace(t[0], t[-1], n)
    u = np.interp(grid, t, y)
    u = u - u.mean()
    nfft = 1 << int(math.ceil(math.log2(8 * n)))
    spec = np.abs(np.fft.rfft(u, nfft))
    freqs = np.fft.rfftfreq(nfft, d=(grid[1] - grid[0]))
    lo = int(np.searchsorted(freqs, 2.0 / (t[-1] - t[0])))
    k = lo + int(np.argmax(spec[lo:]))
    return 2 * np.pi * float(freqs[k]), float(spec[k] / max(np.median(spec[lo:]), 1e-300))


def fit_record(rec: Record) -> RecordFit:
    """Fit one record as a viscously damped first mode; :class:`CalibrationError` when it cannot.

    Steps: the spectral peak gives the damped frequency's start; the first cycle after the first
    sample is dropped (release transient); the log decrement of the peaks above 5 % of the largest
    gives zeta's start; a least-squares fit over the rest gives the noise (residual sd); the
    window is cut where the fitted envelope X exp(-a tau) reaches NOISE_FACTOR x noise and the fit
    is repeated on it until the cut settles.
    """
    t, x = rec.t_s, rec.x_m
    where = f"{rec.path}, row {rec.rows[0]}: record {rec.replicate!r} of specimen {rec.specimen!r}"
    if float(np.ptp(x)) == 0.0:
        raise CalibrationError(f"{where}: the tip displacement is constant (flat record); check the sensor and "
                               f"that the specimen was released")
    wd0, prominence = _fft_frequency(t, x)
    if prominence < MIN_PROMINENCE:
        raise CalibrationError(f"{where}: no oscillation stands out of the noise (spectral peak {prominence:.1f} x the "
                               f"median); check the sensor and that the specimen was released")
    dt = float(np.median(np.diff(t)))
    per_cycle = 2 * np.pi / wd0 / dt
    if per_cycle < MIN_SAMPLES_PER_CYCLE:
        raise CalibrationError(f"{where}: {per_cycle:.1f} samples per cycle; sample at >= 10 per cycle "
                               f"({10 * wd0 / (2 * np.pi):.0f} Hz or faster)")
    half = np.pi / wd0
    start = t[0] + 2 * half  # the first cycle: the release transient
    window = t >= start
    if t[-1] - start < MIN_CYCLES * 2 * half:
        raise CalibrationError(f"{where}: only {(t[-1] - t[0]) / (2 * half):.1f} oscillation cycles; a ring-down fit "
                               f"needs the first cycle plus >= {MIN_CYCLES} more (record longer)")
    tau_all = t - start
    zeta0 = _logdec_zeta(t[window], x[window] - np.median(x[window]), half, floor_relative=0.05)
    if not (math.isfinite(zeta0) and 0 < zeta0 < 0.9):
        zeta0 = 0.02
    a0 = zeta0 * wd0 / math.sqrt(1 - zeta0**2)
    end, fitted_end = t[-1], None
    for _ in range(5):
        sel = window & (t <= end)
        if sel.sum() < 8:
            break
        p, r = _lsq(tau_all[sel], x[sel], a0, wd0)
        fitted_end = end
        a, wd, C, S, x0 = p
        noise = float(np.sqrt(np.mean(r**2)))
        X = math.hypot(C, S)
        new_end = start if X <= NOISE_FACTOR * noise else (
            t[-1] if a <= 0 else min(t[-1], start + math.log(X / (NOISE_FACTOR * noise)) / a))
        if math.isclose(new_end, end, rel_tol=1e-3):
            break
        end, a0, wd0 = new_end, a, wd
    cycles = 0.0 if fitted_end is None else (min(end, fitted_end) - start) * wd / (2 * np.pi)
    if fitted_end is None or cycles < MIN_CYCLES or X <= NOISE_FACTOR * noise:
        noise_text = f" ({noise * 1e3:.3g} mm)" if fitted_end is not None else ""
        raise CalibrationError(f"{where}: only {max(cycles, 0):.1f} cycles above the noise{noise_text} after the first; "
                               f"a ring-down fit needs >= {MIN_CYCLES} (deflect further or use a quieter sensor)")
    if not math.isclose(fitted_end, end, rel_tol=1e-3):
        sel = window & (t <= end)
        p, r = _lsq(tau_all[sel], x[sel], a, wd)
        a, wd, C, S, x0 = p
        X = math.hypot(C, S)
    xs, rms = x[sel], float(np.sqrt(np.mean(r**2)))
    ss_res = float(np.sum(r**2))
    ss_tot = float(np.sum((xs - xs.mean()) ** 2))
    wn = math.hypot(a, wd)
    half = np.pi / wd
    # peaks near the noise read high (biased): only those well above it
    zeta_ld = _logdec_zeta(t[sel], xs - x0, half, floor=LOGDEC_NOISE_FACTOR * rms)
    return RecordFit(specimen=rec.specimen, replicate=rec.replicate, first_row=rec.rows[0], zeta=float(a / wn),
                     damped_frequency_Hz=float(wd / (2 * np.pi)), natural_frequency_Hz=float(wn / (2 * np.pi)),
                     zeta_logdec=zeta_ld, r2=1.0 - ss_res / ss_tot if ss_tot > 0 else 0.0,
                     rms_residual_m=rms, amplitude_m=float(X), offset_m=float(x0),
                     window_s=(float(start), float(end)), cycles=float((end - start) * wd / (2 * np.pi)),
                     n_samples=int(xs.size))


def dynamic_modulus_Pa(natural_frequency_Hz, length_m, thickness_m, density_kg_m3):
    """Young's modulus from a cantilever's first bending mode (Euler-Bernoulli).

    w_n = (beta_1 L)^2 sqrt(E I / (rho A L^4)), I = w h^3 / 12, A = w h, beta_1 L = 1.8751
    => E = 12 rho L^4 w_n^2 / ((beta_1 L)^4 h^2)  (the width cancels). Inputs Hz, m, m, kg/m^3.
    """
    wn = 2 * np.pi * np.asarray(natural_frequency_Hz, float)
    L, h = np.asarray(length_m, float), np.asarray(thickness_m, float)
    return 12.0 * np.asarray(density_kg_m3, float) * L**4 * wn**2 / (BETA1_L**4 * h**2)


def natural_frequency_Hz(modulus_Pa, length_m, thickness_m, density_kg_m3):
    """The forward form of :func:`dynamic_modulus_Pa`: first-mode natural frequency, Hz."""
    E, L, h = (np.asarray(v, float) for v in (modulus_Pa, length_m, thickness_m))
    wn = BETA1_L**2 / L**2 * np.sqrt(E * h**2 / (12.0 * np.asarray(density_kg_m3, float)))
    return wn / (2 * np.pi)


def laminate_density_kg_m3(t_inner_m, thickness_m, core_density_kg_m3, skin_density_kg_m3):
    """Mean density of the skin/core/skin laminate: (rho_c t_i + rho_s (h - t_i)) / h."""
    ti, h = np.asarray(t_inner_m, float), np.asarray(thickness_m, float)
    return (core_density_kg_m3 * ti + skin_density_kg_m3 * (h - ti)) / h


def summarize(records, fits, static_E_Pa: dict[str, float], densities: dict[tuple[str, str], float]):
    """Per-specimen means of the record fits (order of first appearance).

    records, fits : matching sequences of :class:`Record` and :class:`RecordFit` (with modulus_Pa).
    static_E_Pa : specimen -> the load-cell (Eq. 7) mean modulus, NaN when not tested there.
    densities : (specimen, replicate) -> laminate density used for the record.
    """
    out = []
    for name, idx in per_specimen(fits).items():
        z = np.array([fits[i].zeta for i in idx])
        E = np.array([fits[i].modulus_Pa for i in idx])
        out.append(DampingSpecimen(
            specimen=name, t_inner_m=records[idx[0]].t_inner_m,
            thickness_m=float(np.mean([records[i].thickness_m for i in idx])),
            density_kg_m3=float(np.mean([densities[(fits[i].specimen, fits[i].replicate)] for i in idx])),
            zeta=float(z.mean()), zeta_std=sample_sd(z), zeta_logdec=float(np.mean([fits[i].zeta_logdec for i in idx])),
            damped_frequency_Hz=float(np.mean([fits[i].damped_frequency_Hz for i in idx])),
            natural_frequency_Hz=float(np.mean([fits[i].natural_frequency_Hz for i in idx])),
            E_dynamic_Pa=float(E.mean()), E_dynamic_std_Pa=sample_sd(E), E_static_Pa=float(static_E_Pa.get(name, math.nan)),
            records=len(idx), r2_min=float(min(fits[i].r2 for i in idx))))
    return tuple(out)
