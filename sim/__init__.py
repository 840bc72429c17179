"""Physics environments (PHYRE ball tier on Box2D, Virtual Tools on chipmunk-js or pymunk) and their outcomes."""

from sim.outcome import Action, Event, Outcome, Placement, SceneObject, SimulationStatus
from sim.registry import Environment, configure, get, names, register
from sim.scene import Body, Circle, Color, Goal, Polygon, Scene, ShapeType

__all__ = [
    "Action",
    "Body",
    "Circle",
    "Color",
    "Environment",
    "Event",
    "Goal",
    "Outcome",
    "Placement",
    "Polygon",
    "Scene",
    "SceneObject",
    "ShapeType",
    "SimulationStatus",
    "configure",
    "get",
    "names",
    "register",
]
