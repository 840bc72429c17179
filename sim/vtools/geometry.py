"""Chipmunk-JS 6.1.2 geometry helpers and PhysicsGaming's `segs2Poly`, ported number for number."""

from __future__ import annotations

import math

Point = tuple[float, float]
Poly = tuple[Point, ...]


def area_for_poly(verts: Poly) -> float:
    """cp.js:166 `areaForPoly`: positive for clockwise vertices (Chipmunk 6 winding)."""
    area = 0.0
    n = len(verts)
    for i in range(n):
        (x1, y1), (x2, y2) = verts[i], verts[(i + 1) % n]
        area += x1 * y2 - y1 * x2
    return -area / 2


def centroid_for_poly(verts: Poly) -> Point:
    """cp.js:176 `centroidForPoly`."""
    total = 0.0
    sx = sy = 0.0
    n = len(verts)
    for i in range(n):
        (x1, y1), (x2, y2) = verts[i], verts[(i + 1) % n]
        cross = x1 * y2 - y1 * x2
        total += cross
        sx += (x1 + x2) * cross
        sy += (y1 + y2) * cross
    k = 1 / (3 * total)
    return sx * k, sy * k


def recenter(verts: Poly) -> Poly:
    """cp.js:193 `recenterPoly`: the vertices minus their centroid."""
    cx, cy = centroid_for_poly(verts)
    return tuple((x - cx, y - cy) for x, y in verts)


def moment_for_poly(mass: float, verts: Poly, offset: Point = (0.0, 0.0)) -> float:
    """cp.js:145 `momentForPoly`."""
    sum1 = sum2 = 0.0
    ox, oy = offset
    n = len(verts)
    for i in range(n):
        v1x, v1y = verts[i][0] + ox, verts[i][1] + oy
        v2x, v2y = verts[(i + 1) % n][0] + ox, verts[(i + 1) % n][1] + oy
        a = v2x * v1y - v2y * v1x
        b = v1x * v1x + v1y * v1y + (v1x * v2x + v1y * v2y) + (v2x * v2x + v2y * v2y)
        sum1 += a * b
        sum2 += a
    return (mass * sum1) / (6 * sum2)


def moment_for_circle(mass: float, radius: float) -> float:
    """cp.js:124 `momentForCircle` with r1 = 0 and no offset."""
    return mass * (0.5 * (radius * radius))


def moment_for_segment(mass: float, a: Point, b: Point) -> float:
    """cp.js:134 `momentForSegment`."""
    ox, oy = (a[0] + b[0]) * 0.5, (a[1] + b[1]) * 0.5
    return mass * (((b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2) / 12 + (ox * ox + oy * oy))


def compound_frame(polys: tuple[Poly, ...], density: float) -> tuple[Point, float, float]:
    """main.js:918-960 dynamic `PGCompound`: (centre of mass, mass, moment) of convex pieces."""
    cents = [centroid_for_poly(p) for p in polys]
    areas = [area_for_poly(recenter(p)) for p in polys]
    total = sum(areas)
    gx = sum(c[0] * a for c, a in zip(cents, areas, strict=True)) / total
    gy = sum(c[1] * a for c, a in zip(cents, areas, strict=True)) / total
    moment = 0.0
    for p, c, a in zip(polys, cents, areas, strict=True):
        moment += moment_for_poly(density * a, recenter(p), (c[0] - gx, c[1] - gy))
    return (gx, gy), total * density, moment


def _is_left(s: Point, e: Point, t: Point) -> bool:
    return (e[0] - s[0]) * (t[1] - s[1]) - (e[1] - s[1]) * (t[0] - s[0]) > 0


def _end_pair(p: Point, ang: float, r: float) -> tuple[Point, Point]:
    # main.js:323-342: the two corners at an end of the wall, by the direction of its segment.
    x, y = p
    if -math.pi * 3 / 4 <= ang <= -math.pi / 4:
        return (x - r, y), (x + r, y)
    if math.pi / 4 <= ang <= math.pi * 3 / 4:
        return (x + r, y), (x - r, y)
    if -math.pi / 4 <= ang <= math.pi / 4:
        return (x, y - r), (x, y + r)
    return (x, y + r), (x, y - r)


def _js_mod(a: float, b: float) -> float:
    return math.fmod(a, b)  # JavaScript `%` keeps the dividend's sign


def segs2poly(points: Poly, r: float) -> tuple[Poly, ...]:
    """main.js:315 `segs2Poly`: a container's polyline as one quad per segment, half-width `r`."""
    v = list(points)
    first = (v[1][0] - v[0][0], v[1][1] - v[0][1])
    prev1, prev2 = _end_pair(v[0], math.atan2(first[1], first[0]), r)
    polys = []
    for i in range(1, len(v) - 1):
        pi, pim, pip = v[i], v[i - 1], v[i + 1]
        angm = math.atan2(pim[1] - pi[1], pim[0] - pi[0])
        angp = math.atan2(pip[1] - pi[1], pip[0] - pi[0])
        angi = _js_mod(angm - angp, 2 * math.pi)
        angn = _js_mod(angp + angi / 2, 2 * math.pi)
        if angn < 0:
            angn += 2 * math.pi
        ux, uy = math.cos(angn), math.sin(angn)
        xd = r if ux >= 0 else -r
        yd = r if uy >= 0 else -r
        n3 = (pi[0] + xd, pi[1] + yd)
        n4 = (pi[0] - xd, pi[1] - yd)
        if _is_left(prev2, n3, n4):
            n3, n4 = n4, n3
        polys.append((prev1, prev2, n3, n4))
        prev1, prev2 = n4, n3
    last = (v[-2][0] - v[-1][0], v[-2][1] - v[-1][1])
    # main.js:383-402: "coming from" the same four directions, corners in the opposite order.
    n3, n4 = _end_pair(v[-1], math.atan2(last[1], last[0]), r)
    polys.append((prev1, prev2, n3, n4))
    return tuple(polys)


def poly_validate(verts: Poly) -> bool:
    """main.js:287 `polyValidate`: convex with Chipmunk 6's (clockwise) winding."""
    n = len(verts)
    for i in range(n):
        a, b, c = verts[i], verts[(i + 1) % n], verts[(i + 2) % n]
        if (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]) > 0:
            return False
    return True
