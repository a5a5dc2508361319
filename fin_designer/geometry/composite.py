"""The three-layer composite of one fin: target modulus -> snapped core -> skins -> K_s.

The fin is a laminate of total thickness h (the robot's ``fin_thickness_m``, 1.2 mm): a stiff
core of thickness ``t_inner`` (the printer's rigid ``core_material``) between two soft skins (its
flexible ``skin_material``; docs/calibration.md), of ``(h - t_inner) / 2`` each, or, for an odd
core on a printer that allows it, one layer apart with the thicker one at the bottom
(docs/fabrication.md, "Odd cores"). The calibration turns the design's
effective modulus E into ``t_inner`` snapped to whole print layers and reports the modulus that
thickness actually achieves; this module adds the skins, the joint stiffness of every segment at
both moduli, and the printability warnings.

Joint stiffness (paper Eq. 6, docs/model.md section 2): ``K_s = E d h^3 / (12 l)`` in N m/rad,
i.e. E I / l of one rigid segment of length ``l = L / N`` with ``I = d h^3 / 12``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np

from fin_designer.design import DISPLAY_UNITS, FinDesign
from fin_designer.genome import MODULUS
from fin_designer.errors import CalibrationError, GeometryError
from fin_designer.robot import RobotProfile

#: A skin within this fraction of a layer of a whole layer count is that count (float noise:
#: (1.2 mm - 34 x 30 um) / 2 is a hair below 3 x 30 um).
LAYER_TOL = 1e-6


def segment_stiffness(modulus_Pa: float, height_m, thickness_m: float, length_m: float,
                      n_segments: int) -> np.ndarray:
    """Joint stiffness K_s of each of the N segments, N m/rad, shape (N,).

    ``K_s = E d h^3 / (12 l)``, ``l = L / N`` (paper Eq. 6). ``height_m``: one d (a rectangle, the
    same K_s everywhere) or a planform's N heights d_i.
    """
    seg_m = length_m / n_segments
    return np.full(n_segments, modulus_Pa * np.asarray(height_m) * thickness_m**3 / (12.0 * seg_m))


def _spans_m(design: FinDesign):
    """The design's height: one d, or a planform's segment heights (an array)."""
    return design.height_m if design.segment_heights_m is None else np.asarray(design.segment_heights_m)


@dataclass(frozen=True)
class Layup:
    """The printed laminate of one fin, SI.

    modulus_target_Pa / modulus_achieved_Pa : design E and the E of the snapped core, Pa.
    t_inner_m, core_layers, layer_pitch_m : core thickness = core_layers * layer_pitch_m, m.
    total_thickness_m, total_layers : the printed laminate, a whole number of layers, m.
    design_thickness_m : the robot's fin thickness h the simulator assumed, m (equal to the
        printed one when h is whole layers: 1.2 mm = 40 x 30 um; 1.2 mm on 27 um layers prints 44
        layers = 1.188 mm).
    skin_m : thickness of the thinner skin, m ((total_thickness_m - t_inner_m) / 2 when equal).
    skin_bottom_m, skin_top_m : the bottom (tray-side) and top skins, m; they differ by one layer
        for an odd core.
    segment_length_m, n_segments : l = L / N and N.
    stiffness_target_N_m_rad / stiffness_achieved_N_m_rad : K_s per segment, shape (N,) as tuples
        (target: target E at the design thickness; achieved: achieved E at the printed thickness).
    warnings : printability notes (thin skins), one line each.
    damping_ratio : the damping ratio the printed core will have, from the calibration's
        ring-down part (None without one); ``damping_source`` says where it came from.
    """

    modulus_target_Pa: float
    modulus_achieved_Pa: float
    relative_error: float
    t_inner_m: float
    core_layers: int
    layer_pitch_m: float
    total_thickness_m: float
    skin_m: float
    segment_length_m: float
    n_segments: int
    stiffness_target_N_m_rad: tuple[float, ...]
    stiffness_achieved_N_m_rad: tuple[float, ...]
    warnings: tuple[str, ...] = ()
    design_thickness_m: float = 0.0
    total_layers: int = 0
    damping_ratio: float | None = None
    damping_source: str = ""
    skin_bottom_m: float = 0.0
    skin_top_m: float = 0.0

    def __post_init__(self):
        if not 0 < self.t_inner_m < self.total_thickness_m:
            raise GeometryError(
                f"core thickness {self.t_inner_m * 1e3:.3f} mm must lie strictly inside the "
                f"{self.total_thickness_m * 1e3:.3f} mm fin; pick a modulus inside the printable range")
        if self.skin_m <= 0:
            raise GeometryError("the skins have no thickness; pick a lower modulus")

    @property
    def skin_layers(self) -> float:
        """The thinner skin in print layers (may be fractional when the total is not whole layers)."""
        return self.skin_m / self.layer_pitch_m

    @property
    def skin_bottom_layers(self) -> float:
        """The bottom (tray-side) skin in print layers."""
        return self.skin_bottom_m / self.layer_pitch_m

    @property
    def skin_top_layers(self) -> float:
        """The top skin in print layers."""
        return self.skin_top_m / self.layer_pitch_m

    @property
    def symmetric(self) -> bool:
        """True when the two skins are equal (within :data:`LAYER_TOL` of a layer)."""
        return abs(self.skin_bottom_m - self.skin_top_m) <= LAYER_TOL * self.layer_pitch_m

    def z_levels_m(self) -> tuple[float, float, float, float]:
        """Heights of the four layer interfaces from the tray: 0, bottom skin, + core, total (m)."""
        return (0.0, self.skin_bottom_m, self.skin_bottom_m + self.t_inner_m, self.total_thickness_m)

    def segment_layups(self) -> tuple[Layup, ...]:
        """The laminate of each of the N segments, root first (N times this one for a uniform fin)."""
        return (self,) * self.n_segments

    @staticmethod
    def prints(design: FinDesign) -> bool:
        """True when this laminate kind is the one ``design`` prints as (one core: every design)."""
        return True

    @staticmethod
    def describes(record: dict) -> bool:
        """True when :meth:`as_dict` of this kind may have written ``record`` (a build sheet's layup)."""
        return True

    @classmethod
    def from_calibration(cls, design: FinDesign, robot: RobotProfile, calibration, printer=None, part=None) -> Layup:
        """This kind's laminate of ``design`` (:func:`layup_from_calibration`; ``part`` unused)."""
        return layup_from_calibration(design, robot, calibration, printer)

    def meta_fields(self) -> dict[str, str]:
        """What the 3MF's metadata adds for this laminate beyond segment 1's (a stepped core's)."""
        return {}

    def modulus_text(self) -> str:
        """The printed modulus for a caption."""
        return f"E {self.modulus_achieved_Pa / 1e9:.3f} GPa"

    def summary_lines(self) -> list[str]:
        """What ``export`` prints about this laminate."""
        E = DISPLAY_UNITS["modulus_Pa"]
        skins = (f"skins {self.skin_m * 1e3:.3f} mm" if self.symmetric else
                 f"skins {self.skin_bottom_m * 1e3:.3f} mm (bottom) and {self.skin_top_m * 1e3:.3f} mm (top)")
        return [f"E {E.show(self.modulus_target_Pa):.3f} {E.unit} -> core {self.t_inner_m * 1e3:.3f} mm "
                f"({self.core_layers} layers) -> {E.show(self.modulus_achieved_Pa):.3f} {E.unit} "
                f"({self.relative_error * 100:+.1f} %); {skins}",
                *([f"damping ratio of the print {self.damping_ratio:.4f} (ring-down calibration of that core)"]
                  if self.damping_ratio is not None else [])]

    def card_fields(self) -> dict:
        """The report card's per-segment columns of this laminate (a stepped core's, mm)."""
        return {}

    def card_checks(self) -> list[str]:
        return []

    def as_dict(self) -> dict:
        lists = ("stiffness_target_N_m_rad", "stiffness_achieved_N_m_rad", "warnings")
        return {**asdict(self), **{k: list(getattr(self, k)) for k in lists},
                **{k: getattr(self, k) for k in ("skin_layers", "skin_bottom_layers", "skin_top_layers")}}


def make_layup(design: FinDesign, robot: RobotProfile, *, t_inner_m: float, core_layers: int,
               modulus_achieved_Pa: float, layer_pitch_m: float, min_skin_layers: int,
               total_thickness_m: float | None = None, skin_bottom_layers: int | None = None,
               printer_name: str = "") -> Layup:
    """The layup for a core already chosen (by a calibration's ``snap`` or by hand).

    ``skin_bottom_layers``: the bottom skin in whole layers, the top skin being the rest; ``None``
    splits the rest equally (half-layer skins for an odd core, which is warned about). A
    calibration's odd core (:class:`~fin_designer.calibration.CoreChoice`) passes its
    ``skin_layers_bottom``.

    The laminate is ``robot.fin_thickness_m`` (the h the simulator's K_s assumed) rounded to whole
    layers of ``layer_pitch_m`` (a warning says so when that changes it).
    ``total_thickness_m`` is the calibration's specimen thickness: within half a layer of h it is
    accepted; further off it is refused, since the calibration would describe another laminate.

    Warnings follow the printer's one rule for skins, compared in layers with a tolerance of
    :data:`LAYER_TOL` of a layer: each skin is a whole number of layers (else the skin/core
    interfaces fall between print layers) and at least ``min_skin_layers`` layers
    (``Printer.min_skin_layers``). A skin is a stack of print layers, so the printer's in-plane
    ``min_feature_m`` does not apply to its thickness.
    """
    design_h_m = robot.fin_thickness_m
    # The printer builds whole layers: the laminate is the calibration's whole number of layers
    # (the one its allowed cores assume), or without one the whole number nearest h.
    total_layers = max(round((design_h_m if total_thickness_m is None else total_thickness_m) / layer_pitch_m), 1)
    h_m = float(f"{total_layers * layer_pitch_m:.12g}")
    # A calibration records its specimens' measured thickness, which scatters around the nominal
    # one by microns; only a difference of half a print layer or more means another laminate.
    if total_thickness_m is not None and (abs(total_thickness_m - design_h_m) >= 0.5 * layer_pitch_m
                                          or abs(h_m - design_h_m) >= 0.5 * layer_pitch_m):
        raise CalibrationError(
            f"calibration is for a {total_thickness_m * 1e3:.3f} mm laminate ({total_layers} layers of "
            f"{layer_pitch_m * 1e6:.3g} um) but the robot's fin is {design_h_m * 1e3:.3f} mm thick; make one for "
            f"this fin: `fin-designer calibrate LOADCELL.csv --printer {printer_name or 'NAME'} --robot ROBOT.toml "
            f"--out CAL.toml`, then --calibration CAL.toml")
    if skin_bottom_layers is None:
        skin_bottom_m = skin_top_m = (h_m - t_inner_m) / 2.0
    else:
        if isinstance(skin_bottom_layers, bool) or not isinstance(skin_bottom_layers, int) or skin_bottom_layers < 1:
            raise GeometryError(f"the bottom skin {skin_bottom_layers!r} is not a whole number of layers >= 1; give one")
        skin_bottom_m = skin_bottom_layers * layer_pitch_m
        skin_top_m = h_m - t_inner_m - skin_bottom_m
        if skin_top_m <= 0:
            raise GeometryError(f"a {skin_bottom_layers}-layer bottom skin and a {t_inner_m * 1e3:.3f} mm core leave no "
                                f"top skin in the {h_m * 1e3:.3f} mm fin; pick a thinner core or bottom skin")
    skin_m = min(skin_bottom_m, skin_top_m)
    n = robot.n_segments
    e_target = design.modulus_Pa
    warnings = []
    if abs(h_m - design_h_m) > LAYER_TOL * layer_pitch_m:
        warnings.append(f"the robot's {design_h_m * 1e3:.3f} mm fin is not whole {layer_pitch_m * 1e6:.3g} um layers; "
                        f"it prints as {total_layers} layers = {h_m * 1e3:.3f} mm "
                        f"({(h_m - design_h_m) * 1e3:+.3f} mm, {h_m / design_h_m - 1:+.1%} from the robot's fin; "
                        f"{(h_m / design_h_m) ** 3 - 1:+.1%} in K_s, included in the achieved K_s)")
    skins = ("each skin",) if skin_bottom_layers is None else ("the bottom skin", "the top skin")
    for label, thick_m in zip(skins, (skin_bottom_m, skin_top_m)):
        skin_layers = thick_m / layer_pitch_m
        if abs(skin_layers - round(skin_layers)) > LAYER_TOL:
            warnings.append(f"{label} is {thick_m * 1e3:.3f} mm = {skin_layers:.2f} print layers, not a whole number: "
                            f"the skin/core interfaces fall between print layers; use a core that leaves two "
                            f"whole-layer skins")
    for label, thick_m in zip(skins, (skin_bottom_m, skin_top_m)):
        skin_layers = thick_m / layer_pitch_m
        if skin_layers < min_skin_layers - LAYER_TOL:
            warnings.append(f"{label} is {thick_m * 1e3:.3f} mm = {skin_layers:.1f} print layers (< the printer's "
                            f"minimum {min_skin_layers}); it may print patchy: consider a lower modulus")
    return Layup(
        modulus_target_Pa=e_target,
        modulus_achieved_Pa=float(modulus_achieved_Pa),
        relative_error=(float(modulus_achieved_Pa) - e_target) / e_target,
        t_inner_m=float(t_inner_m),
        core_layers=int(core_layers),
        layer_pitch_m=float(layer_pitch_m),
        total_thickness_m=h_m,
        skin_m=skin_m,
        skin_bottom_m=skin_bottom_m,
        skin_top_m=skin_top_m,
        segment_length_m=design.length_m / n,
        n_segments=n,
        stiffness_target_N_m_rad=tuple(
            segment_stiffness(e_target, _spans_m(design), design_h_m, design.length_m, n).tolist()),
        stiffness_achieved_N_m_rad=tuple(
            segment_stiffness(modulus_achieved_Pa, _spans_m(design), h_m, design.length_m, n).tolist()),
        warnings=tuple(warnings),
        design_thickness_m=design_h_m,
        total_layers=int(total_layers),
    )


#: Relative difference between a design's damping gene and the printed core's calibrated damping
#: above which export warns (a study with the damping calibration gives them equal).
DAMPING_TOL = 0.02


def layup_from_calibration(design: FinDesign, robot: RobotProfile, calibration, printer=None, *,
                           core=None) -> Layup:
    """The layup the calibration prints for ``design`` on ``printer``.

    ``calibration`` is a :class:`fin_designer.calibration.Calibration`; its ``snap`` picks the
    nearest allowed core (whole-layer skins of at least the printer's ``min_skin_layers``) and
    raises :class:`~fin_designer.errors.OutOfRangeError` when E is outside the calibrated range.
    ``printer``: a Printer, or ``None`` for the printer the calibration was made on. A target
    beyond the allowed cores' moduli adds a warning naming the modulus actually printed.
    ``core``: a :class:`~fin_designer.calibration.CoreChoice` already chosen (its target set to
    ``design.modulus_Pa``), instead of the snapped one.
    """
    if core is None:
        core = calibration.snap(design.modulus_Pa, printer)
    min_skin = math.ceil(calibration.min_skin_m(printer) / calibration.layer_pitch_m - LAYER_TOL)
    layup = make_layup(design, robot, t_inner_m=core.t_inner_m, core_layers=core.layers,
                       modulus_achieved_Pa=core.modulus_achieved_Pa, layer_pitch_m=calibration.layer_pitch_m,
                       min_skin_layers=min_skin, total_thickness_m=calibration.total_thickness_m,
                       skin_bottom_layers=None if getattr(core, "symmetric", True) else core.skin_layers_bottom,
                       printer_name=getattr(printer, "name", None) or calibration.printer or "")
    lo, hi = calibration.allowed_modulus_range_Pa(printer)
    if not lo * (1 - 1e-9) <= core.modulus_target_Pa <= hi * (1 + 1e-9):
        edge = "above the stiffest" if core.modulus_target_Pa > hi else "below the softest"
        layup = replace(layup, warnings=layup.warnings + (
            f"target E {core.modulus_target_Pa / 1e9:.4g} GPa is {edge} core this printer allows "
            f"({lo / 1e9:.4g}-{hi / 1e9:.4g} GPa with skins of at least {min_skin} layers); it prints at "
            f"{core.modulus_achieved_Pa / 1e9:.4g} GPa ({core.relative_error:+.1%})",))
    if getattr(calibration, "has_damping", False):
        zeta = float(calibration.damping_ratio_at(core.t_inner_m))
        layup = replace(layup, damping_ratio=zeta, damping_source=(
            f"ring-down calibration of the {core.layers}-layer core ({calibration.damping.source_path})"))
        if abs(zeta - design.damping_ratio) > DAMPING_TOL * zeta:
            layup = replace(layup, warnings=layup.warnings + (
                f"the design assumes damping ratio {design.damping_ratio:.4g}, but the printed core's measured "
                f"damping is {zeta:.4g}; its swim will differ (name fins from a study with this damping "
                f"calibration, or re-simulate with --damping {zeta:.4g})",))
    return layup


@dataclass(frozen=True)
class GradedLayup(Layup):
    """The printed laminate of a graded fin: one :class:`Layup` per segment (``steps``, root first).

    The core is a stepped body: segment i's core (``steps[i].core_layers`` whole layers) spans
    x = i l .. (i + 1) l from the fin root, between its two skins; every step is centred in the
    laminate (equal skins, or for an odd core the one-layer asymmetry of :func:`make_layup`: the
    thicker skin at the bottom; docs/fabrication.md "Graded fins"). The laminate's total thickness
    is the same everywhere.

    The inherited fields are segment 1's (the root), except ``stiffness_target_N_m_rad`` and
    ``stiffness_achieved_N_m_rad``: K_i = E_i d h^3 / (12 l) of each segment's own modulus
    (target: the design's E_i at the design thickness; achieved: the step's calibrated E_i at the
    printed thickness), and ``warnings``: every step's, each prefixed with its segment.
    """

    steps: tuple[Layup, ...] = ()

    def __post_init__(self):
        super().__post_init__()
        if len(self.steps) != self.n_segments or self.n_segments < 2:
            raise GeometryError(f"a graded layup needs one step per segment ({self.n_segments}), got {len(self.steps)}")
        if len({s.total_layers for s in self.steps}) != 1:
            raise GeometryError("every step of a graded layup must have the same total thickness")

    def segment_layups(self) -> tuple[Layup, ...]:
        return self.steps

    @staticmethod
    def prints(design):
        """A design whose modulus varies along the fin."""
        return design.layout.varies(MODULUS)

    @staticmethod
    def describes(record):
        return bool(record.get("graded"))

    @classmethod
    def from_calibration(cls, design, robot, calibration, printer=None, part=None):
        """:func:`graded_layup_from_calibration`, honouring ``part.segment_core_layers``."""
        return graded_layup_from_calibration(design, robot, calibration, printer,
                                             None if part is None else part.segment_core_layers)

    @property
    def segment_core_layers(self) -> tuple[int, ...]:
        """Each segment's core in whole print layers, root first."""
        return tuple(s.core_layers for s in self.steps)

    def meta_fields(self):
        return {"segment_core_layers": ",".join(str(n) for n in self.segment_core_layers),
                "segment_modulus_achieved_GPa": ",".join(f"{s.modulus_achieved_Pa / 1e9:.4f}" for s in self.steps)}

    def modulus_text(self):
        return "graded, E " + "/".join(f"{s.modulus_achieved_Pa / 1e9:.3f}" for s in self.steps) + " GPa"

    card_columns = ("segment_core_layers", "segment_skin_bottom_mm", "segment_t_inner_mm", "segment_length_mm")

    def summary_lines(self):
        E, steps = DISPLAY_UNITS["modulus_Pa"], self.steps
        return [f"graded: {len(steps)} steps at the segment joints; E "
                + "/".join(f"{E.show(s.modulus_target_Pa):.3f}" for s in steps) + f" {E.unit} -> cores "
                + "/".join(str(s.core_layers) for s in steps) + " layers -> E "
                + "/".join(f"{E.show(s.modulus_achieved_Pa):.3f}" for s in steps) + f" {E.unit}; thinnest skin "
                f"{min(min(s.skin_bottom_m, s.skin_top_m) for s in steps) * 1e3:.3f} mm"]

    def card_fields(self):
        return dict(zip(self.card_columns, ([s.core_layers for s in self.steps],
                                            [s.skin_bottom_m * 1e3 for s in self.steps],
                                            [s.t_inner_m * 1e3 for s in self.steps], self.segment_length_m * 1e3)))

    def card_checks(self):
        return ["graded: cores " + "/".join(str(s.core_layers) for s in self.steps) + " layers -> E "
                + "/".join(f"{s.modulus_achieved_Pa * 1e-9:.3f}" for s in self.steps) + " GPa, steps at "
                "the segment joints"]

    def segment_x_m(self) -> tuple[tuple[float, float], ...]:
        """Each segment's x range from the fin root (the start of the hydrodynamic length), m."""
        n, l = self.n_segments, self.segment_length_m
        return tuple((i * l, (i + 1) * l) for i in range(n))

    def as_dict(self) -> dict:
        out = super().as_dict()
        del out["steps"]
        out["graded"] = True
        out["segment_core_layers"] = list(self.segment_core_layers)
        out["segments"] = []
        for i, (s, (x0, x1)) in enumerate(zip(self.steps, self.segment_x_m())):
            out["segments"].append({
                "segment": i + 1, "x_from_root_m": [x0, x1], "core_layers": s.core_layers, "t_inner_m": s.t_inner_m,
                "skin_bottom_m": s.skin_bottom_m, "skin_top_m": s.skin_top_m,
                "skin_bottom_layers": s.skin_bottom_layers, "skin_top_layers": s.skin_top_layers,
                "modulus_target_Pa": s.modulus_target_Pa, "modulus_achieved_Pa": s.modulus_achieved_Pa,
                "relative_error": s.relative_error, "damping_ratio": s.damping_ratio,
                "stiffness_target_N_m_rad": self.stiffness_target_N_m_rad[i],
                "stiffness_achieved_N_m_rad": self.stiffness_achieved_N_m_rad[i]})
        return out


def graded_layup_from_calibration(design: FinDesign, robot: RobotProfile, calibration, printer=None,
                                  segment_core_layers=None) -> GradedLayup:
    """The stepped laminate a calibration prints for a graded ``design`` on ``printer``.

    Each segment's core is chosen by the uniform fin's rule (:func:`layup_from_calibration`: the
    allowed core whose calibrated modulus is nearest that segment's E_i), or, when
    ``segment_core_layers`` (N whole layer counts, root first; a solutions file's
    ``[solutions.part] segment_core_layers``) is given, that core, which has to be one the printer
    allows (whole layers, both skins at least the printer's minimum). Refuses (GeometryError, one
    line) any step whose skins fall below the printer's minimum skin.
    """
    n = robot.n_segments
    moduli, zetas = design.segments(n)
    pitch = calibration.layer_pitch_m
    min_skin = math.ceil(calibration.min_skin_m(printer) / pitch - LAYER_TOL)
    chosen = None
    if segment_core_layers is not None:
        chosen = [int(c) for c in segment_core_layers]
        if len(chosen) != n:
            raise GeometryError(f"segment_core_layers has {len(chosen)} entries; the fin has {n} segments")
        allowed = {c.layers: c for c in calibration.allowed_cores(printer)}
        bad = [c for c in chosen if c not in allowed]
        if bad:
            raise GeometryError(f"segment_core_layers {chosen}: a {bad[0]}-layer core is not one the printer allows "
                                f"(allowed {min(allowed)}-{max(allowed)} layers with skins of at least {min_skin} "
                                f"layers{'' if len(allowed) == max(allowed) - min(allowed) + 1 else ', even only'})")
    steps, contradictions = [], []
    for i, (e, z) in enumerate(zip(moduli, zetas)):
        seg = FinDesign(design.amplitude_rad, design.frequency_Hz, design.length_m, design.height_m, e, z)
        core = None
        if chosen is not None:
            c = allowed[chosen[i]]
            # each segment is checked as a uniform fin is: E_i within the calibrated range (snap
            # raises OutOfRangeError beyond it), and the core it names is the one E_i prints with
            nearest = calibration.snap(e, printer)
            below = [a for a in allowed.values() if a.modulus_achieved_Pa <= e * (1 + 1e-6)]
            above = [a for a in allowed.values() if a.modulus_achieved_Pa >= e * (1 - 1e-6)]
            bracket = {max(below, key=lambda a: a.modulus_achieved_Pa).layers if below else None,
                       min(above, key=lambda a: a.modulus_achieved_Pa).layers if above else None}
            if c.layers not in bracket:  # a core on either side of E_i is a rounding; any other is named
                key = "modulus_Pa" if i == 0 else f"modulus_{i + 1}_Pa"
                contradictions.append(
                    f"segment_core_layers[{i + 1}] = {c.layers} layers (E {c.modulus_achieved_Pa / 1e9:.4g} GPa) is "
                    f"not the core of segment {i + 1}'s {key} = {e / 1e9:.4g} GPa (the {nearest.layers}-layer core "
                    "prints it); the stated core is printed: check segment_core_layers and the moduli agree "
                    "(re-run `fin-designer select`)")
            core = replace(c, modulus_target_Pa=e, relative_error=(c.modulus_achieved_Pa - e) / e)
        lay = layup_from_calibration(seg, robot, calibration, printer, core=core)
        thinnest = min(lay.skin_bottom_m, lay.skin_top_m) / pitch
        if thinnest < min_skin - LAYER_TOL:
            raise GeometryError(f"segment {i + 1}'s {lay.core_layers}-layer core leaves a {thinnest:.1f}-layer skin, "
                                f"under the printer's minimum {min_skin}; choose a softer segment {i + 1}")
        steps.append(lay)
    first = steps[0]
    h_design, h = robot.fin_thickness_m, first.total_thickness_m
    spans = _spans_m(design)
    k_target = [float(segment_stiffness(s.modulus_target_Pa, spans, h_design, design.length_m, n)[i])
                for i, s in enumerate(steps)]
    k_achieved = [float(segment_stiffness(s.modulus_achieved_Pa, spans, h, design.length_m, n)[i])
                  for i, s in enumerate(steps)]
    warnings, damped = list(contradictions), []
    for i, s in enumerate(steps, 1):
        for w in s.warnings:
            if w.startswith(("the robot's", "the calibration")):  # whole-fin notes, said once
                if w not in warnings:
                    warnings.append(w)
            elif w.startswith("the design assumes damping ratio"):
                damped.append(i)
            else:
                warnings.append(f"segment {i}: {w}")
    if damped:  # one line for the damping of every segment that differs
        warnings.append(
            "the design assumes damping ratios " + "/".join(f"{z:.4g}" for z in zetas) + ", but the printed cores' "
            "measured damping is " + "/".join(f"{s.damping_ratio:.4g}" for s in steps) + " (segments "
            + ", ".join(str(i) for i in damped) + " differ); its swim will differ (name fins from a study with "
            "this damping calibration)")
    return GradedLayup(**{**{f: getattr(first, f) for f in first.__dataclass_fields__},
                          "stiffness_target_N_m_rad": tuple(k_target), "stiffness_achieved_N_m_rad": tuple(k_achieved),
                          "warnings": tuple(warnings)}, steps=tuple(steps))


#: The laminate kinds, the most specific first: a design prints as the first whose ``prints`` takes it.
LAYUP_KINDS: tuple[type[Layup], ...] = (GradedLayup, Layup)


def layup_kind(record: dict) -> type[Layup]:
    """The laminate kind whose :meth:`Layup.as_dict` wrote ``record`` (a build sheet's ``layup``)."""
    return next(k for k in LAYUP_KINDS if k.describes(record))


def fin_layup(design: FinDesign, robot: RobotProfile, calibration, printer=None, part=None) -> Layup:
    """The layup of any fin: that of the first of :data:`LAYUP_KINDS` that prints it (``part``: the
    named fin's :class:`~fin_designer.optimize.solutions.Part`, whose cores it honours, or None)."""
    kind = next(k for k in LAYUP_KINDS if k.prints(design))
    return kind.from_calibration(design, robot, calibration, printer, part)
