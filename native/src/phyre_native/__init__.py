"""PHYRE's ball-tier simulator on Box2D 2.3.2 (from PyPI): see `sim.phyre.native` for the engine built on it."""

from phyre_native._core import BOX2D_VERSION, FLOAT_COLUMNS, INT_COLUMNS, Task

__all__ = ["BOX2D_VERSION", "FLOAT_COLUMNS", "INT_COLUMNS", "Task"]
