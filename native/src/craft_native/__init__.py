"""CRAFT's 2D simulator replayed from a scene spec: see `sim.craft.simulate` for the Python side."""

from craft_native._core import BOX2D_VERSION, IN_COLUMNS, MAX_POLYGON_VERTICES, OUT_COLUMNS, mass_data, simulate, vertices

__all__ = ["BOX2D_VERSION", "IN_COLUMNS", "MAX_POLYGON_VERTICES", "OUT_COLUMNS", "mass_data", "simulate", "vertices"]
