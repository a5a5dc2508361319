"""fin-designer: robotic-fish caudal fin design, from evolutionary study to printable files.

Pipeline (one subpackage per stage, imports flow one way: the layers of docs/architecture.md,
checked by import-linter in tests/test_layers.py):
    design/robot (SI dataclasses) -> simulate -> optimize -> optimize.solutions
    materials -> calibration -> geometry -> export
"""

__version__ = "0.1.0"
