"""The fin's planform (the one outline all three layers share) and the root mount tab.

Coordinates (SI here, millimetres only once the solids are built): x along the fin from the
servo towards the trailing edge, y across the fin height, z through the thickness (the fin lies
flat on the tray). Everything is placed so every coordinate is >= 0.

Layout with a mount tab (docs/export.md)::

    y
    ^   +-----+---------------------------+
    |   | tab |  fin L x d  (skin/core/skin)|   the fin's hydrodynamic length L starts at
    |   | o o |                           |   x = tab length, where the tab ends: the tab is
    |   +-----+---------------------------+   the servo clamp (joint 1), not part of L.
    +--------------------------------------> x

The tab is a separate rigid body (the printer's core material, full thickness) abutting the
layers' root face; bodies touch but never overlap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fin_designer import paths
from fin_designer.errors import DataFileError, InputError, require
from fin_designer.fileio import read_toml
from fin_designer.schema import Model, count, from_nested, load, nested_format, quantity, spelt_as_in_file

MOUNT_SCHEMA = "fin-designer/mount@1"


def polygon_area(poly) -> float:
    """Signed shoelace area of a closed polygon (n, 2); positive when counter-clockwise."""
    p = np.asarray(poly, dtype=float)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


@dataclass(frozen=True)
class Planform:
    """The fin outline: an L x d rectangle, optionally with rounded trailing-edge corners, or a
    planform's straight-edged outline symmetric about the mid-line (docs/export.md).

    length_m, height_m : L and d of the design, m (a planform's d is its largest span, the
        outline's bounding height).
    corner_radius_m : radius of the two trailing-edge corners, m (0 = the model's rectangle;
        any other value makes the printed area smaller than the simulated L d).
    corner_segments : straight segments per rounded corner.
    segment_heights_m : a planform's N heights, root first (None for a rectangle). The span is
        d_i at segment i's centre station (i + 1/2) L / N, straight between centres and carried
        on to the root and the tip along the end segments' lines (:meth:`stations_m`).
    """

    length_m: float
    height_m: float
    corner_radius_m: float = 0.0
    corner_segments: int = 16
    segment_heights_m: tuple[float, ...] | None = None

    @classmethod
    def of_heights(cls, length_m: float, segment_heights_m, corner_radius_m: float = 0.0) -> Planform:
        """The outline of N segment heights, root first (equal heights are the rectangle)."""
        d = tuple(float(v) for v in segment_heights_m)
        if len(set(d)) == 1:
            return cls(length_m, d[0], corner_radius_m)
        spans = cls(length_m, max(d), segment_heights_m=d).stations_m()[1]
        return cls(length_m, float(spans.max()), corner_radius_m, segment_heights_m=d)

    def stations_m(self) -> tuple[np.ndarray, np.ndarray]:
        """The outline's vertices along the fin, (x from the root, span), m: the root, every
        segment's centre, the tip; the span is linear in between (a rectangle: root and tip)."""
        L = self.length_m
        if self.segment_heights_m is None:
            return np.array([0.0, L]), np.array([self.height_m, self.height_m])
        d = np.asarray(self.segment_heights_m, dtype=float)
        n = d.size
        xc = (np.arange(n) + 0.5) * L / n
        root, tip = d[0] - (d[1] - d[0]) / 2, d[-1] + (d[-1] - d[-2]) / 2  # the end segments' lines
        return np.r_[0.0, xc, L], np.r_[root, d, tip]

    def band_area_m2(self, x_lo_m: float, x_hi_m: float) -> float:
        """Area of the planform's outline between two x from the root, m^2 (the exact integral of
        its piecewise-linear span; corners not included)."""
        xs, ds = self.stations_m()
        x = np.unique(np.r_[x_lo_m, x_hi_m, xs[(xs > x_lo_m) & (xs < x_hi_m)]])
        return float(np.trapezoid(np.interp(x, xs, ds), x))

    def __post_init__(self):
        require(self.length_m > 0 and self.height_m > 0, "fin length and height", "positive",
                (self.length_m, self.height_m))
        if self.segment_heights_m is not None:
            spans = self.stations_m()[1]
            if spans.min() <= 0:
                raise InputError(f"the planform's span reaches {spans.min() * 1e3:.2f} mm at an end (the end segments' "
                                 "heights carried on to the root and tip); give heights that change less there")
            if self.corner_radius_m:
                raise InputError("a planform fin's trailing-edge corners cannot be rounded yet; export it with "
                                 "--corner-radius 0")
        if not 0 <= self.corner_radius_m <= min(self.length_m, self.height_m / 2):
            raise InputError(f"trailing-edge corner radius {self.corner_radius_m * 1e3:.2f} mm is not between 0 and "
                             f"min(L, d/2) = {min(self.length_m, self.height_m / 2) * 1e3:.2f} mm; round less")
        require(self.corner_segments >= 1, "corner_segments", ">= 1", self.corner_segments)

    def polygon_m(self, x0_m: float = 0.0, y0_m: float = 0.0) -> np.ndarray:
        """Counter-clockwise outline (n, 2) with its root edge on x = x0 and its bottom on y = y0."""
        L, d, r = self.length_m, self.height_m, self.corner_radius_m
        if self.segment_heights_m is not None:  # bottom edge root to tip, then the top edge back
            xs, ds = self.stations_m()
            lo, hi = (d - ds) / 2, (d + ds) / 2
            out = np.r_[np.column_stack([xs, lo]), np.column_stack([xs, hi])[::-1]]
            return out + np.array([x0_m, y0_m])
        pts = [(0.0, 0.0)]
        if r == 0:
            pts += [(L, 0.0), (L, d)]
        else:
            k = np.linspace(0.0, math.pi / 2, self.corner_segments + 1)
            # bottom-right corner: centre (L - r, r), from -90 deg to 0
            pts += [(L - r + r * math.sin(t), r - r * math.cos(t)) for t in k]
            # top-right corner: centre (L - r, d - r), from 0 to 90 deg
            pts += [(L - r + r * math.cos(t), d - r + r * math.sin(t)) for t in k]
        pts.append((0.0, d))
        out = np.array(pts, dtype=float)
        # drop consecutive duplicates (r == d/2 makes the two arcs meet)
        keep = np.r_[True, np.any(np.abs(np.diff(out, axis=0)) > 0, axis=1)]
        out = out[keep]
        return out + np.array([x0_m, y0_m])

    def ideal_area_m2(self) -> float:
        """Closed-form area of the printed outline, m^2.

        Each rounded corner is a fan of k chords inscribed in a quarter circle of radius r, so it
        removes r^2 - (k/2) r^2 sin(pi / (2k)) from the L d rectangle (-> (1 - pi/4) r^2 as k grows).
        """
        if self.segment_heights_m is not None:
            return self.band_area_m2(0.0, self.length_m)
        r, k = self.corner_radius_m, self.corner_segments
        corner = r**2 - 0.5 * k * r**2 * math.sin(math.pi / (2 * k))
        return self.length_m * self.height_m - 2.0 * corner

    def smooth_area_m2(self) -> float:
        """Area with true circular corners (the STEP B-rep), m^2: L d - (2 - pi/2) r^2."""
        if self.segment_heights_m is not None:
            return self.ideal_area_m2()
        return self.length_m * self.height_m - (2.0 - math.pi / 2.0) * self.corner_radius_m**2


#: Bounds of the mount's cost: export meshes and checks every hole edge (2,000,000 sides hung it).
MAX_HOLES = 64
MAX_HOLE_SIDES = 1024


class MountProfile(Model, kw_only=False):
    """The root tab clamped to the servo horn, SI: the runtime model and, through each field's
    ``file=`` (its ``table.key``), the format of the files ``profiles/mount-*.toml`` (:func:`load_mount`).

    tab_length_m : along x, from the tab's free end to the fin's root face, m.
    tab_width_m : along y (centred on the fin's mid-height), m.
    hole_diameter_m, hole_count, hole_pitch_m : bolt holes through z on the tab's centre line,
        centre-to-centre pitch along x, m.
    hole_sides : polygon sides of each printed hole (the mesh and its checks grow with them).
    """

    __owner__ = "mount"

    name: str
    tab_length_m: quantity("m", ge=1e-4, le=0.2, file="tab.length_m")
    tab_width_m: quantity("m", ge=1e-4, le=0.2, file="tab.width_m")
    hole_diameter_m: quantity("m", ge=1e-4, le=0.05, file="holes.diameter_m")
    hole_count: count(ge=0, le=MAX_HOLES, example=2, file="holes.count")
    hole_pitch_m: quantity("m", ge=0.0, le=0.2, file="holes.pitch_m", optional=True) = 0.0
    hole_sides: count(ge=6, le=MAX_HOLE_SIDES, example=32, file="holes.sides", optional=True) = 32
    source: str = ""

    def check(self):
        span = (self.hole_count - 1) * self.hole_pitch_m + self.hole_diameter_m if self.hole_count else 0.0
        if self.hole_count and (span >= self.tab_length_m or self.hole_diameter_m >= self.tab_width_m):
            raise InputError(f"mount holes ({self.hole_count} x {self.hole_diameter_m * 1e3:.2f} mm at "
                             f"{self.hole_pitch_m * 1e3:.2f} mm pitch) do not fit a {self.tab_length_m * 1e3:.1f} x "
                             f"{self.tab_width_m * 1e3:.1f} mm tab; enlarge the tab or use fewer/smaller holes")
        if self.hole_count > 1 and self.hole_pitch_m <= self.hole_diameter_m:
            raise InputError("mount hole pitch does not exceed the hole diameter (holes would merge); "
                             "widen the pitch or shrink the holes")

    def hole_centres_m(self, x0_m: float, y_mid_m: float) -> np.ndarray:
        """Hole centres (n, 2) for a tab whose free end is at x0, centred on y_mid."""
        xs = x0_m + self.tab_length_m / 2 + self.hole_pitch_m * (np.arange(self.hole_count) - (self.hole_count - 1) / 2)
        return np.column_stack([xs, np.full(self.hole_count, y_mid_m)])

    def ideal_area_m2(self) -> float:
        """Tab area minus the printed (polygonal) holes, m^2: w l - n (k/2) r^2 sin(2 pi / k)."""
        r = self.hole_diameter_m / 2
        hole = 0.5 * self.hole_sides * r**2 * math.sin(2 * math.pi / self.hole_sides)
        return self.tab_length_m * self.tab_width_m - self.hole_count * hole

    def smooth_area_m2(self) -> float:
        """Tab area minus true circular holes (the STEP B-rep), m^2: w l - n pi r^2."""
        return self.tab_length_m * self.tab_width_m - self.hole_count * math.pi * (self.hole_diameter_m / 2) ** 2


#: The mount profile's file format (``profiles/mount-servo-horn.toml``; :mod:`fin_designer.schema`).
MountFile = nested_format(MountProfile, "MountFile", [("schema", str), ("name", str | None, None),
                                                      ("description", str, "")])


def load_mount(path: str | Path | None = None) -> MountProfile:
    """Read a mount profile; ``None`` reads ``profiles/mount-servo-horn.toml``."""
    path = Path(path) if path is not None else paths.profiles_dir() / "mount-servo-horn.toml"
    data = read_toml(path, "mount profile")
    if data.get("schema") != MOUNT_SCHEMA:
        raise DataFileError(path, f"schema is {data.get('schema')!r}, not {MOUNT_SCHEMA!r}; "
                                  "copy profiles/mount-servo-horn.toml")
    m = load(path, data, MountFile, "copy it from profiles/mount-servo-horn.toml")
    try:  # the tab and its holes checked together (do they fit?)
        return MountProfile(name=m.name if m.name is not None else path.stem, source=str(path),
                            **from_nested(m, MountProfile))
    except InputError as exc:
        raise DataFileError(path, spelt_as_in_file(str(exc), "mount", MountProfile)) from None


@dataclass(frozen=True)
class FinOutline:
    """The placed 2-D regions, m: the fin polygon (shared by all layers) and the optional tab.

    fin_polygon_m : (n, 2) CCW; tab_polygon_m : (4, 2) CCW or None; hole_polygons_m : CW holes.
    """

    planform: Planform
    fin_polygon_m: np.ndarray
    mount: MountProfile | None
    tab_polygon_m: np.ndarray | None
    hole_polygons_m: tuple[np.ndarray, ...]

    @property
    def fin_root_x_m(self) -> float:
        """Where the hydrodynamic length starts (the tab's end, or 0 without a mount), m."""
        return float(self.fin_polygon_m[:, 0].min())


def layout(planform: Planform, mount: MountProfile | None) -> FinOutline:
    """Place the fin (and tab) with all coordinates >= 0 and the fin's root on the tab's end."""
    if mount is None:
        return FinOutline(planform, planform.polygon_m(), None, None, ())
    d, w = planform.height_m, mount.tab_width_m
    y_fin = max(0.0, (w - d) / 2)
    y_tab = max(0.0, (d - w) / 2)
    x_fin = mount.tab_length_m
    tab = np.array([[0.0, y_tab], [x_fin, y_tab], [x_fin, y_tab + w], [0.0, y_tab + w]])
    a = 2.0 * math.pi * np.arange(mount.hole_sides) / mount.hole_sides  # each hole a regular polygon, CW
    holes = tuple(np.column_stack([cx + mount.hole_diameter_m / 2 * np.cos(a),
                                   cy + mount.hole_diameter_m / 2 * np.sin(a)])[::-1]
                  for cx, cy in mount.hole_centres_m(0.0, y_tab + w / 2))
    return FinOutline(planform, planform.polygon_m(x_fin, y_fin), mount, tab, holes)
