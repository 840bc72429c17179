"""What a PHYRE picture shows, derived from the task's bodies a second way, for the tests to compare with.

`sim.events` tests each convex piece against the image by separating axes and finds a jar's centre
from its local vertices; here a piece is shown when one of its vertices lies in the image, an image
corner lies in it, or one of its edges crosses an image edge (a circle: its centre's distance to the
image box), and a jar's centre is the middle of its world vertices' projections on its own axes.
"""

from __future__ import annotations

import math

from sim.scene import Body, Scene, ShapeType

IMAGE = 256.0


def shown_objects(scene: Scene) -> list[tuple[str, float, float, float]]:
    """(name, image x, image y, size) of every body the 256x256 picture shows, walls excluded."""
    out = []
    for body in scene.objects():
        if not shown(body):
            continue
        x, y, size = body.position[0], body.position[1], body.diameter
        if body.shape_type is ShapeType.JAR:
            u, v = (math.cos(body.angle), math.sin(body.angle)), (-math.sin(body.angle), math.cos(body.angle))
            pts = [p for poly in body.world_vertices() for p in poly]
            pu, pv = [p[0] * u[0] + p[1] * u[1] for p in pts], [p[0] * v[0] + p[1] * v[1] for p in pts]
            mu, mv = (min(pu) + max(pu)) / 2, (min(pv) + max(pv)) / 2
            x, y = mu * u[0] + mv * v[0], mu * u[1] + mv * v[1]
            size = max(max(pu) - min(pu), max(pv) - min(pv))
        out.append((body.name, x, IMAGE - y, size))
    return out


def shown(body: Body) -> bool:
    """Some piece of the body is in the picture [0, 256]^2 (world coordinates; PHYRE's world is the image)."""
    box = [(0.0, 0.0), (IMAGE, 0.0), (IMAGE, IMAGE), (0.0, IMAGE)]
    for shape, poly in zip(body.shapes, body.world_vertices(), strict=True):
        if not poly:  # a circle
            cx, cy = body.position
            if math.hypot(cx - min(IMAGE, max(0.0, cx)), cy - min(IMAGE, max(0.0, cy))) <= shape.radius:
                return True
            continue
        if any(0 <= px <= IMAGE and 0 <= py <= IMAGE for px, py in poly) or any(_inside(c, poly) for c in box):
            return True
        edges = list(zip(poly, poly[1:] + poly[:1]))
        if any(_cross(a, b, c, d) for a, b in edges for c, d in zip(box, box[1:] + box[:1])):
            return True
    return False


def _inside(point: tuple[float, float], poly: list[tuple[float, float]]) -> bool:
    sides = [(b[0] - a[0]) * (point[1] - a[1]) - (b[1] - a[1]) * (point[0] - a[0])
             for a, b in zip(poly, poly[1:] + poly[:1])]
    return all(s >= 0 for s in sides) or all(s <= 0 for s in sides)


def _cross(a: tuple, b: tuple, c: tuple, d: tuple) -> bool:
    """The closed segments ab and cd share a point (collinear ones when their extents overlap)."""
    def orient(p: tuple, q: tuple, r: tuple) -> float:
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    def within(p: tuple, q: tuple, r: tuple) -> bool:  # r on the line pq: is it between p and q?
        return min(p[0], q[0]) <= r[0] <= max(p[0], q[0]) and min(p[1], q[1]) <= r[1] <= max(p[1], q[1])

    o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
    if o1 == o2 == 0:  # collinear
        return within(a, b, c) or within(a, b, d) or within(c, d, a) or within(c, d, b)
    return o1 * o2 <= 0 and o3 * o4 <= 0
