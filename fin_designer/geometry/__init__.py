"""Composite fin geometry: the layup (E -> snapped core -> skins -> K_s) and the printable solids.

composite : :class:`Layup`, :func:`make_layup`, :func:`layup_from_calibration`, :func:`segment_stiffness`;
            graded fins: :class:`GradedLayup`, :func:`graded_layup_from_calibration`, :func:`fin_layup`
outline   : :class:`Planform`, :class:`MountProfile`, :func:`load_mount`, :func:`layout`
bodies    : :class:`Body`, :class:`FinSolid`, :func:`build_solid` (manifold3d, mm; materials by role)
validate  : :func:`validate_solid` (manifold3d + numpy mesh checks, meshcheck; GeometryError)
brep      : cadquery B-rep assembly for STEP (imported lazily; cadquery is slow to import)
"""

from fin_designer.geometry.bodies import LAYER_ROLES, Body, FinSolid, build_solid
from fin_designer.geometry.composite import (
    GradedLayup,
    Layup,
    fin_layup,
    graded_layup_from_calibration,
    layup_from_calibration,
    make_layup,
    segment_stiffness,
)
from fin_designer.geometry.outline import FinOutline, MountProfile, Planform, layout, load_mount
from fin_designer.geometry.validate import SolidReport, validate_solid

__all__ = [
    "LAYER_ROLES", "Body", "FinSolid", "build_solid",
    "Layup", "layup_from_calibration", "make_layup", "segment_stiffness",
    "GradedLayup", "graded_layup_from_calibration", "fin_layup",
    "FinOutline", "MountProfile", "Planform", "layout", "load_mount",
    "SolidReport", "validate_solid",
]
