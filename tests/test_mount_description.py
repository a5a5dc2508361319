"""The servo mount is described once: the build sheet's description (a file format users read,
its keys unchanged) is the report card's, which adds only its holes' x for the drawing."""

from fin_designer.export.buildsheet import mount_dict
from fin_designer.geometry import load_mount
from fin_designer.report import cards

SHEET_KEYS = {"profile", "tab_length_mm", "tab_width_mm", "hole_count", "hole_diameter_mm", "hole_pitch_mm",
              "description"}


def test_the_report_card_describes_the_mount_as_the_build_sheet_does():
    mount = load_mount(None)
    sheet, card = mount_dict(mount, "VeroWhitePlus"), cards.mount_dict(mount, "VeroWhitePlus")
    assert set(sheet) == SHEET_KEYS and sheet["profile"] == "profiles/mount-servo-horn.toml"
    assert {k: card[k] for k in sheet} == sheet and set(card) - set(sheet) == {"hole_x_mm"}
    assert len(card["hole_x_mm"]) == mount.hole_count and "VeroWhitePlus tab" in sheet["description"]
    assert mount_dict(None, "VeroWhitePlus") is None and cards.mount_dict(None, "VeroWhitePlus") is None
