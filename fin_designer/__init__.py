"""fin-designer: robotic-fish caudal fin design, from evolutionary study to printable files.

Pipeline (one subpackage per stage, imports flow one way):
    design/robot (SI dataclasses) -> simulate -> optimize -> solutions
    materials -> calibration -> geometry -> export
"""

__version__ = "0.1.0"
