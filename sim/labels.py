"""The nine spatial labels of a 3x3 grid: over the whole image, or around an object's bbox."""

from __future__ import annotations

from sim.coords import IMAGE_SIZE

# (column, row) of each label; paper Appendix "Textual Spatial Label".
LABEL_CELLS: dict[str, tuple[int, int]] = {
    "TOP-LEFT": (0, 0),
    "TOP": (1, 0),
    "TOP-RIGHT": (2, 0),
    "LEFT": (0, 1),
    "CENTER": (1, 1),
    "RIGHT": (2, 1),
    "BOTTOM-LEFT": (0, 2),
    "BOTTOM": (1, 2),
    "BOTTOM-RIGHT": (2, 2),
}
CELL_LABELS: dict[tuple[int, int], str] = {cell: label for label, cell in LABEL_CELLS.items()}
WHOLE_SCENE = "WHOLE SCENE"


def scene_label(x: float, y: float) -> str:
    """Label of an image point on the 3x3 grid over the 256x256 image."""
    cell = IMAGE_SIZE / 3
    return CELL_LABELS[(min(2, max(0, int(x // cell))), min(2, max(0, int(y // cell))))]


def _band(value: float, low: float, high: float) -> int:
    return 0 if value < low else (1 if value <= high else 2)


def relative_label(x: float, y: float, bbox: tuple[float, float, float, float]) -> str:
    """Label of an image point relative to an image bbox (x0, y0, x1, y1): CENTER is the bbox."""
    x0, y0, x1, y1 = bbox
    return CELL_LABELS[(_band(x, x0, x1), _band(y, y0, y1))]
