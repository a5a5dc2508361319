"""The curves a calibration fits over the core thickness t_inner, and how they are fitted
(docs/calibration.md, "The curve E(t_inner)" and "The damping curve zeta(t_inner)").

The effective modulus E(t_inner) (:class:`ModulusCurves`): each kind is a small frozen class
built from a calibration file's ``params``, with ``modulus(t_inner_m) -> E_Pa`` and its exact
inverse ``thickness(E_Pa) -> t_inner_m`` on floats or arrays (SI), both increasing over the
calibrated range (:func:`build_curve` checks the parameters).

- "three-layer": E = E_s + (E_c - E_s)(t_i/t)^3 (docs/fabrication.md), params E_skin_Pa,
  E_core_Pa, t the calibration's total thickness; non-negative least squares in (E_s, E_c) on
  *relative* residuals, because the means span ~2 decades and absolute ones would ignore the soft end.
- "linear": E = E_0 + s t_i (the paper's Fig. 6), params intercept_Pa, slope_Pa_per_m; least squares.
- "monotone": PCHIP (Fritsch-Carlson) through strictly increasing knots (t_inner_m, modulus_Pa),
  the isotonic regression of the means (pool-adjacent-violators, weighted by replicates, tied
  blocks one knot each); inverse by bracketed root finding (brentq).

The damping ratio zeta(t_inner) (:class:`DampingCurves`, :func:`damping_ratio`):

- "strain-energy": zeta = (zeta_s E_s I_s + zeta_c E_c I_c) / (E_s I_s + E_c I_c), I_c ~ t_i^3,
  I_s ~ t^3 - t_i^3, with E_s, E_c the static three-layer fit of the same calibration (the
  printer's weights, not a data sheet's); bounded least squares in (zeta_s, zeta_c), 0 <= zeta <= 1.
  params zeta_skin, zeta_core, E_skin_Pa, E_core_Pa.
- "linear": zeta = zeta_0 + s t_inner, least squares; params intercept, slope_per_m.

:meth:`Curves.fit` measures every kind: RMSE, largest residual and held-out error over interior
specimens (an interpolating kind has zero in-sample residual, so only held-out error compares
fairly); "auto" keeps the family's physical law unless a rival predicts held-out specimens
clearly better (:meth:`Curves.choose`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fin_designer.calibration.beam import three_layer_modulus_Pa, three_layer_thickness_m
from fin_designer.errors import CalibrationError, require

#: The modulus curve kinds and the keys each needs in ``params`` (SI, unit in the name).
PARAM_KEYS: dict[str, tuple[str, ...]] = {
    "three-layer": ("E_skin_Pa", "E_core_Pa"),
    "linear": ("intercept_Pa", "slope_Pa_per_m"),
    "monotone": ("t_inner_m", "modulus_Pa"),
}
KINDS = tuple(PARAM_KEYS)


def _out(value):
    """Return a Python float for scalar input, an array otherwise."""
    arr = np.asarray(value, float)
    return float(arr) if arr.ndim == 0 else arr


@dataclass(frozen=True)
class ThreeLayerCurve:
    total_thickness_m: float
    E_skin_Pa: float
    E_core_Pa: float

    def modulus(self, t_inner_m):
        return _out(three_layer_modulus_Pa(t_inner_m, self.total_thickness_m, self.E_skin_Pa, self.E_core_Pa))

    def thickness(self, modulus_Pa):
        return _out(three_layer_thickness_m(modulus_Pa, self.total_thickness_m, self.E_skin_Pa, self.E_core_Pa))


@dataclass(frozen=True)
class LinearCurve:
    intercept_Pa: float
    slope_Pa_per_m: float

    def modulus(self, t_inner_m):
        return _out(self.intercept_Pa + self.slope_Pa_per_m * np.asarray(t_inner_m, float))

    def thickness(self, modulus_Pa):
        return _out((np.asarray(modulus_Pa, float) - self.intercept_Pa) / self.slope_Pa_per_m)


class MonotoneCurve:
    """PCHIP through strictly increasing knots; outside the knots it is not defined (no extrapolation)."""

    def __init__(self, t_inner_m, modulus_Pa):
        self.t = np.asarray(t_inner_m, float)
        self.E = np.asarray(modulus_Pa, float)
        from scipy.interpolate import PchipInterpolator  # lazily: export loads three-layer calibrations only

        self._f = PchipInterpolator(self.t, self.E, extrapolate=True)

    def modulus(self, t_inner_m):
        return _out(self._f(np.asarray(t_inner_m, float)))

    def thickness(self, modulus_Pa):
        from scipy.optimize import brentq

        def one(e):
            if not self.E[0] <= e <= self.E[-1]:
                return np.nan  # caller range-checks against the printable range first
            if e == self.E[0]:
                return self.t[0]
            if e == self.E[-1]:
                return self.t[-1]
            return brentq(lambda t: float(self._f(t)) - e, self.t[0], self.t[-1], xtol=1e-15, rtol=1e-15)

        E = np.asarray(modulus_Pa, float)
        return _out(np.array([one(e) for e in E.ravel()], float).reshape(E.shape))


def checked_params(kind: str, keys: dict, params, what: str) -> dict:
    """A curve's parameters, exactly ``keys[kind]``, as finite floats (a ``monotone`` curve's as
    lists of them); one :class:`CalibrationError` otherwise (``what``: "calibration", "damping")."""
    names = keys[kind]
    require(set(params) == set(names), f"{kind} {what} params", f"exactly {', '.join(names)}", sorted(params),
            error=CalibrationError)
    try:
        out = {k: [float(v) for v in params[k]] if kind == "monotone" else float(params[k]) for k in names}
    except (TypeError, ValueError):
        out = None
    require(out is not None and all(np.all(np.isfinite(v)) for v in out.values()), f"{kind} {what} params",
            "finite numbers", dict(params), error=CalibrationError)
    return out


def build_curve(kind: str, values: dict, total_thickness_m: float):
    """The curve object of a kind of :data:`KINDS` from its parameters (:func:`checked_params`, or a
    fit's); :class:`CalibrationError` when they do not make an increasing curve."""
    if kind == "monotone":
        t, E = np.asarray(values["t_inner_m"]), np.asarray(values["modulus_Pa"])
        if t.shape != E.shape or t.size < 2 or np.any(np.diff(t) <= 0) or np.any(np.diff(E) <= 0):
            raise CalibrationError("monotone calibration needs matching lists t_inner_m and modulus_Pa of >= 2 knots, "
                                   "strictly increasing in both; re-run `fin-designer calibrate`")
        return MonotoneCurve(t, E)
    if kind == "three-layer":
        if values["E_skin_Pa"] < 0 or values["E_core_Pa"] <= values["E_skin_Pa"]:
            raise CalibrationError(
                f"three-layer calibration needs 0 <= E_skin < E_core, got E_skin {values['E_skin_Pa']:.4g} Pa, "
                f"E_core {values['E_core_Pa']:.4g} Pa; check the specimen data or use --model monotone")
        return ThreeLayerCurve(total_thickness_m, values["E_skin_Pa"], values["E_core_Pa"])
    if values["slope_Pa_per_m"] <= 0:
        raise CalibrationError("linear calibration slope is not positive (the modulus grows with t_inner); "
                               "check the specimen data or use --model three-layer")
    return LinearCurve(values["intercept_Pa"], values["slope_Pa_per_m"])


DAMPING_PARAM_KEYS = {"strain-energy": ("zeta_skin", "zeta_core", "E_skin_Pa", "E_core_Pa"),
                      "linear": ("intercept", "slope_per_m")}
DAMPING_KINDS = tuple(DAMPING_PARAM_KEYS)


def core_energy_fraction(t_inner_m, total_thickness_m, E_skin_Pa, E_core_Pa):
    """Share of the section's bending strain energy stored in the core, E_c I_c / (E_s I_s + E_c I_c)."""
    x3 = (np.asarray(t_inner_m, float) / total_thickness_m) ** 3
    return E_core_Pa * x3 / (E_skin_Pa * (1.0 - x3) + E_core_Pa * x3)


def damping_ratio(kind: str, params: dict, total_thickness_m: float, t_inner_m):
    """zeta(t_inner) of a damping curve kind (no range check), float or array."""
    t = np.asarray(t_inner_m, float)
    if kind == "strain-energy":
        w = core_energy_fraction(t, total_thickness_m, params["E_skin_Pa"], params["E_core_Pa"])
        return _out(params["zeta_skin"] * (1.0 - w) + params["zeta_core"] * w)
    return _out(params["intercept"] + params["slope_per_m"] * t)  # "linear"


# ---------------------------------------------------------------------------------------------
# fitting a family's kinds to the specimen means, and choosing one

#: auto keeps the physical law unless another kind predicts held-out specimens clearly better
#: (its held-out error below this fraction of the law's).
CLEARLY_BETTER = 0.7


@dataclass(frozen=True)
class CurveFit:
    """One candidate curve and its quality on the specimen means; ``error`` is set when it failed.

    quality : the family's measures (:attr:`Curves.QUALITY`, the keys of the file's ``[fit]``),
        NaN when the kind could not be fitted.
    """

    kind: str
    params: dict | None
    quality: dict[str, float]
    error: str = ""

    def as_dict(self) -> dict:
        return {"error": self.error} if self.error else dict(self.quality)


class Curves:
    """A family of curve kinds y(t_inner) fitted to per-specimen means: what the modulus and the
    damping curve share. A subclass names its kinds, its physical law and how it words things,
    and gives ``fit_params(kind, specimens) -> params`` (:class:`CalibrationError` if impossible),
    ``predict(kind, params, t_inner_m) -> array`` and ``grid_error(kind, values, t) -> str``, why
    the fitted curve's ``values`` over the tested cores cannot be a calibration ("" if they can)."""

    KINDS: tuple[str, ...]
    LAW: str  # the physical kind auto keeps
    OPTION: str  # the command-line option that requests a kind
    NOUN: str  # what the family's curve is called in "no ... can be fitted"
    VALUE: str  # the specimen attribute fitted
    RELATIVE: bool  # residuals relative to the value (E spans decades) or absolute (zeta)
    ERROR: str  # the in-sample error, in words
    #: the [fit] keys: RMSE of the value, (the relative RMSE,) the held-out error, the largest residual
    QUALITY: tuple[str, ...]
    FORMAT: str  # how a held-out error is shown in the reason
    OTHERS: str  # what precedes the rivals' held-out errors in the reason
    #: hold out every specimen at an interior core together (True), or each interior specimen alone
    BY_CORE: bool

    def __init__(self, total_thickness_m: float):
        self.total_thickness_m = total_thickness_m

    def _arrays(self, specimens):
        return np.array([s.t_inner_m for s in specimens]), np.array([getattr(s, self.VALUE) for s in specimens])

    def fit(self, kind: str, specimens) -> CurveFit:
        """Fit ``kind`` and measure it; failures are recorded (``error``), not raised."""
        t, y = self._arrays(specimens)
        try:
            params = self.fit_params(kind, specimens)
            why = self.grid_error(kind, self.predict(kind, params, np.linspace(t.min(), t.max(), 257)), t)
            if why:
                raise CalibrationError(why)
        except CalibrationError as exc:
            return CurveFit(kind, None, dict.fromkeys(self.QUALITY, math.nan), error=str(exc))
        r = self.predict(kind, params, t) - y
        e = r / y if self.RELATIVE else r
        rms = [float(np.sqrt(np.mean(r**2)))] + ([float(np.sqrt(np.mean(e**2)))] if self.RELATIVE else [])
        return CurveFit(kind, params, dict(zip(self.QUALITY, [*rms, self._held_out(kind, specimens, t, y),
                                                               float(np.max(np.abs(e)))])))

    def _held_out(self, kind, specimens, t, y) -> float:
        """Held-out RMS error over specimens strictly inside the t_inner span (NaN if none).

        With :attr:`BY_CORE`, each interior core thickness is left out in turn, with every
        specimen made at it, and those specimens are predicted from the fit to the rest. With one
        specimen per thickness this is leave-one-out; specimens repeated at one thickness are held
        out together (a repeat left in would make the "held-out" prediction an interpolation of
        itself). There are at most as many thicknesses as printable core layers, so the cost grows
        linearly with the specimen count.
        """
        if self.BY_CORE:
            groups = [t == level for level in np.unique(t)[1:-1]]
        else:
            groups = [np.arange(t.size) == i for i in range(t.size) if t.min() < t[i] < t.max()]
        errs = []
        for out in groups:
            try:
                params = self.fit_params(kind, [s for s, o in zip(specimens, out) if not o])
                pred = float(self.predict(kind, params, t[out][0]))
            except CalibrationError:
                return math.nan
            errs.extend((pred - y[out]) / y[out] if self.RELATIVE else pred - y[out])
        return float(np.sqrt(np.mean(np.square(errs)))) if errs else math.nan

    def fitted(self, specimens, requested: str) -> tuple[dict[str, CurveFit], str, dict]:
        """Every kind fitted to ``specimens``, the one to use (:meth:`choose`) and why, and the
        fields of the calibration it makes (curve, tested cores, specimens, the file's ``[fit]``
        table) -> (candidates, reason, fields)."""
        fits = {k: self.fit(k, specimens) for k in self.KINDS}
        kind, reason = self.choose(fits, requested)
        t = [s.t_inner_m for s in specimens]
        quality = {"chosen": kind, "reason": reason, **fits[kind].as_dict(),
                   "candidates": {k: fit.as_dict() for k, fit in fits.items()}}
        return fits, reason, {"kind": kind, "params": fits[kind].params, "total_thickness_m": self.total_thickness_m,
                              "t_inner_min_m": min(t), "t_inner_max_m": max(t), "specimens": specimens,
                              "fit_quality": quality}

    def choose(self, fits: dict[str, CurveFit], requested: str) -> tuple[str, str]:
        """The kind to use and why; ``requested`` is "auto" or one of :attr:`KINDS` (its caller checked)."""
        if requested != "auto":
            if fits[requested].error:
                raise CalibrationError(f"{self.OPTION} {requested} cannot be fitted: {fits[requested].error}")
            return requested, f"requested with {self.OPTION} {requested}"
        law, loo_key, f = self.LAW, self.QUALITY[-2], self.FORMAT
        ok = {k: fit.quality for k, fit in fits.items() if not fit.error}
        if not ok:
            raise CalibrationError(f"no {self.NOUN} can be fitted: {fits[law].error}")
        if law not in ok:
            kind = min(ok, key=lambda k: ok[k][self.QUALITY[-3]])
            return kind, f"{law} law could not be fitted ({fits[law].error}); {kind} has the lowest {self.ERROR}"
        base = ok[law][loo_key]
        if math.isnan(base):
            return law, f"physical {law} law (too few interior specimens to compare models by leave-one-out error)"
        rivals = {k: q[loo_key] for k, q in ok.items() if k != law and not math.isnan(q[loo_key])}
        best = min(rivals, key=rivals.get, default=None)
        if best is not None and rivals[best] < CLEARLY_BETTER * base:
            return best, (f"{best} predicts held-out specimens clearly better (leave-one-out {self.ERROR} "
                          f"{rivals[best]:{f}} vs {law} {base:{f}})")
        others = ", ".join(f"{k} {v:{f}}" for k, v in rivals.items())
        return law, (f"physical {law} law; leave-one-out {self.ERROR} {base:{f}} ({self.OTHERS}{others or 'n/a'})"
                     f" - no rival is clearly better")


def _spread(t, curve: str, specimens: str, hint: str = "") -> None:
    if np.unique(t).size < 2:
        raise CalibrationError(f"cannot fit a {curve} curve: all {specimens} have t_inner {t[0] * 1e3:.4g} mm; "
                               f"test specimens at >= 2 different core thicknesses{hint}")


class ModulusCurves(Curves):
    """The effective modulus E(t_inner) of a calibration of total thickness ``total_thickness_m``."""

    KINDS = KINDS
    LAW = "three-layer"
    OPTION = "--model"
    NOUN = "model"
    VALUE = "E_Pa"
    RELATIVE = True  # the means span ~2 decades
    ERROR = "relative RMSE"
    QUALITY = ("rmse_Pa", "relative_rmse", "loo_relative_rmse", "max_relative_residual")
    FORMAT = ".1%"
    OTHERS = "others: "
    BY_CORE = True

    def fit_params(self, kind: str, specimens) -> dict:
        t, E = self._arrays(specimens)
        _spread(t, "modulus", "specimens", " (about 5 spanning 0.3-1.1 mm)")
        if kind == "three-layer":
            from scipy.optimize import nnls  # lazily: loading a calibration needs no scipy.optimize

            x3 = (t / np.array([s.thickness_m for s in specimens])) ** 3
            A = np.column_stack([1.0 - x3, x3]) / E[:, None]
            (E_s, E_c), _ = nnls(A, np.ones_like(E))
            if not E_c > E_s:
                raise CalibrationError("three-layer fit gives E_core <= E_skin (modulus not rising with t_inner); "
                                       "check the data or use --model monotone")
            return {"E_skin_Pa": float(E_s), "E_core_Pa": float(E_c)}
        if kind == "linear":
            slope, intercept = np.polyfit(t, E, 1)
            return {"intercept_Pa": float(intercept), "slope_Pa_per_m": float(slope)}
        kt, kE = _isotonic(t, E, np.array([s.replicates for s in specimens], float))  # "monotone"
        if kt.size < 2:
            raise CalibrationError("monotone fit collapses to one level (modulus does not rise with t_inner); "
                                   "check the specimen data")
        return {"t_inner_m": kt.tolist(), "modulus_Pa": kE.tolist()}

    def predict(self, kind, params, t_inner_m):
        return np.asarray(build_curve(kind, params, self.total_thickness_m).modulus(t_inner_m), float)

    def grid_error(self, kind, values, t):
        if values[0] <= 0 or np.any(np.diff(values) <= 0):
            return (f"{kind} fit is not positive and rising over t_inner {t.min() * 1e3:.3g}-{t.max() * 1e3:.3g} mm "
                    f"(E({t.min() * 1e3:.3g} mm) = {values[0] / 1e9:.3g} GPa)")
        return ""


def _isotonic(t, E, n):
    """Weighted pool-adjacent-violators on E sorted by t; tied blocks merged into one knot each."""
    order = np.argsort(t, kind="stable")
    blocks = []  # [sum w*t, sum w*E, sum w]
    for i in order:
        blocks.append([n[i] * t[i], n[i] * E[i], n[i]])
        while len(blocks) > 1 and blocks[-2][1] / blocks[-2][2] >= blocks[-1][1] / blocks[-1][2]:
            b = blocks.pop()
            for j in range(3):
                blocks[-1][j] += b[j]
    return np.array([b[0] / b[2] for b in blocks]), np.array([b[1] / b[2] for b in blocks])


class DampingCurves(Curves):
    """The damping ratio zeta(t_inner); ``modulus_params``, the static three-layer fit (E_skin_Pa,
    E_core_Pa), weights the strain-energy law (``None`` when that fit failed)."""

    KINDS = DAMPING_KINDS
    LAW = "strain-energy"
    OPTION = "--damping-model"
    NOUN = "damping curve"
    VALUE = "zeta"
    RELATIVE = False
    ERROR = "RMSE"
    QUALITY = ("rmse", "loo_rmse", "max_residual")
    FORMAT = ".2e"
    OTHERS = ""
    BY_CORE = False

    def __init__(self, total_thickness_m: float, modulus_params: dict | None):
        super().__init__(total_thickness_m)
        self.modulus_params = modulus_params

    def fit_params(self, kind: str, specimens) -> dict:
        t, z = self._arrays(specimens)
        _spread(t, "damping", "ring-down specimens")
        if kind == "strain-energy":
            from scipy.optimize import lsq_linear  # lazily: loading a calibration needs no scipy.optimize

            if not self.modulus_params:
                raise CalibrationError("the strain-energy damping law needs the three-layer modulus fit (E_skin, "
                                       "E_core), which failed on this load-cell data; use --damping-model linear")
            E_s, E_c = float(self.modulus_params["E_skin_Pa"]), float(self.modulus_params["E_core_Pa"])
            w = core_energy_fraction(t, self.total_thickness_m, E_s, E_c)
            sol = lsq_linear(np.column_stack([1.0 - w, w]), z, bounds=(0.0, 1.0))
            return {"zeta_skin": float(sol.x[0]), "zeta_core": float(sol.x[1]), "E_skin_Pa": E_s, "E_core_Pa": E_c}
        slope, intercept = np.polyfit(t, z, 1)  # "linear"
        return {"intercept": float(intercept), "slope_per_m": float(slope)}

    def predict(self, kind, params, t_inner_m):
        return np.asarray(damping_ratio(kind, params, self.total_thickness_m, t_inner_m))

    def grid_error(self, kind, values, t):
        return "" if np.all(values > 0) and np.all(values < 1) else f"{kind} damping fit leaves 0 < zeta < 1 over the tested cores"
