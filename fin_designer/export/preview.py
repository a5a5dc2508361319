"""A PNG preview: the planform from above and the layup through the thickness (Pillow).

Drawn from the validated solid (its outline and layer heights) in the materials' display
colours, so what is seen is what the files hold. Pillow draws it in milliseconds; matplotlib
(used for the study's figures) would add about half a second of import to every export.
"""

from __future__ import annotations

import functools
import io
from pathlib import Path

import numpy as np

from fin_designer.fileio import atomic_write_bytes
from fin_designer.geometry.bodies import MM_PER_M, FinSolid, segment_slabs_mm
from fin_designer.geometry.composite import GradedLayup, Layup

WIDTH, HEIGHT, MARGIN = 1200, 760, 50
EDGE, TEXT, BACKGROUND = "#777777", "#000000", "#FFFFFF"
#: Text size, px: readable when the 1200 px image is shown at half size (Pillow's scalable
#: default font; its old bitmap font was ~10 px and lost the spaces between words).
FONT_PX, TITLE_PX = 22, 26
#: Lengths the scale bar may take, mm: the largest that fits a quarter of the drawing.
SCALE_BARS_MM = (100, 50, 20, 10, 5, 2, 1)


def scale_bar_mm(span_mm: float) -> int:
    """The scale bar's length for a drawing ``span_mm`` wide."""
    return next((b for b in SCALE_BARS_MM if b <= span_mm / 4), SCALE_BARS_MM[-1])


def render_png(solid: FinSolid, layup: Layup, colors: dict[str, str], title: str) -> bytes:
    """PNG bytes: top view (x-y, to scale) and a section through the thickness (x-z, z exaggerated;
    for a graded fin the stepped thickness profile along the length, x to scale)."""
    from PIL import Image, ImageDraw, ImageFont

    img = Image.new("RGB", (WIDTH, HEIGHT), BACKGROUND)
    draw = ImageDraw.Draw(img)
    font, title_font = ImageFont.load_default(size=FONT_PX), ImageFont.load_default(size=TITLE_PX)
    outline = solid.outline
    skin, core = solid.material_of("skin"), solid.material_of("core")
    b = solid.bounds_mm()
    span_x, span_y = float(b[1][0] - b[0][0]), float(b[1][1] - b[0][1])
    top_h = int(HEIGHT * 0.60) - 2 * MARGIN
    scale = min((WIDTH - 2 * MARGIN) / span_x, top_h / span_y)  # px per mm, equal in x and y

    def top_px(poly_m):
        p = np.asarray(poly_m) * MM_PER_M
        return [(MARGIN + (x - b[0][0]) * scale, MARGIN + top_h - (y - b[0][1]) * scale) for x, y in p]

    draw.text((MARGIN, 10), title, fill=TEXT, font=title_font)
    draw.polygon(top_px(outline.fin_polygon_m), fill=colors[skin], outline=EDGE)
    if outline.mount is not None:
        draw.polygon(top_px(outline.tab_polygon_m), fill=colors[core], outline=EDGE)
        for hole in outline.hole_polygons_m:
            draw.polygon(top_px(hole), fill=BACKGROUND, outline=EDGE)
    draw.text((MARGIN, MARGIN + top_h + 8),
              f"top view, to scale: {span_x:.2f} x {span_y:.2f} mm; {skin} skin"
              + (f", {core} mount tab" if outline.mount is not None else ""), fill=TEXT, font=font)
    # scale bar, right-aligned under the top view, same px per mm as the drawing
    bar = scale_bar_mm(span_x)
    bx1 = MARGIN + span_x * scale
    bx0, by = bx1 - bar * scale, MARGIN + top_h + 8 + FONT_PX + 12
    draw.line([(bx0, by), (bx1, by)], fill=TEXT, width=4)
    for x in (bx0, bx1):
        draw.line([(x, by - 8), (x, by + 8)], fill=TEXT, width=3)
    label = f"{bar} mm"
    draw.text((bx0 + (bar * scale - draw.textlength(label, font=font)) / 2, by + 10), label, fill=TEXT, font=font)

    # section: x to the same scale, z stretched to fill the lower panel
    z = np.array(layup.z_levels_m()) * MM_PER_M
    sec_top, sec_bottom = int(HEIGHT * 0.60) + 70, HEIGHT - MARGIN
    z_scale = (sec_bottom - sec_top) / float(z[-1])
    fin = outline.fin_polygon_m * MM_PER_M
    x0, x1 = float(fin[:, 0].min()), float(fin[:, 0].max())

    def sec_px(x, zz):
        return MARGIN + (x - b[0][0]) * scale, sec_bottom - zz * z_scale

    layers = [bd.material for bd in solid.bodies if bd.name != "mount_tab"]
    caption = _section(layup, draw, solid, colors, layers, sec_px, (x0, x1), (skin, core), z_scale / scale)
    if outline.mount is not None:
        draw.rectangle([sec_px(float(b[0][0]), z[-1]), sec_px(x0, z[0])], fill=colors[core], outline=EDGE)
    draw.text((MARGIN, sec_top - FONT_PX - 8), caption, fill=TEXT, font=font)
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    return buf.getvalue()


@functools.singledispatch
def _section(layup: Layup, draw, solid: FinSolid, colors: dict[str, str], layers: list[str], sec_px, x_mm,
             names, z_ratio: float) -> str:
    """Draw a laminate's side section (skin / core / skin over the fin's length ``x_mm``); returns
    its caption."""
    z = np.array(layup.z_levels_m()) * MM_PER_M
    for (lo, hi), material in zip(zip(z[:-1], z[1:]), layers):
        draw.rectangle([sec_px(x_mm[0], hi), sec_px(x_mm[1], lo)], fill=colors[material], outline=EDGE)
    skin, core = names
    return (f"section (z exaggerated): {skin} {layup.skin_top_m * 1e3:.3f} / {core} {layup.t_inner_m * 1e3:.3f} "
            f"({layup.core_layers} layers) / {skin} {layup.skin_bottom_m * 1e3:.3f} mm")


@_section.register
def _stepped_section(layup: GradedLayup, draw, solid: FinSolid, colors: dict[str, str], layers: list[str], sec_px,
                     x_mm, names, z_ratio: float) -> str:
    """A graded fin's thickness profile: each segment's skin / core / skin between its joints, with
    a tick under every joint."""
    slabs = segment_slabs_mm(solid.outline, layup)
    for lo, hi, z in slabs:
        for k, material in enumerate(layers):
            draw.rectangle([sec_px(lo, z[k + 1]), sec_px(hi, z[k])], fill=colors[material], outline=EDGE)
    for _, x, _ in slabs[:-1]:  # a tick under every joint
        px, py = sec_px(x, 0.0)
        draw.line([(px, py), (px, py + 10)], fill=TEXT, width=2)
    return (f"side section, x to scale, z x{z_ratio:.0f}: {names[1]} core of "
            f"{'/'.join(str(n) for n in layup.segment_core_layers)} layers, steps at the segment joints")


def write_png(path: str | Path, solid: FinSolid, layup: Layup, colors: dict[str, str], title: str) -> Path:
    return atomic_write_bytes(path, render_png(solid, layup, colors, title))
