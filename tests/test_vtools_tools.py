"""sim/vtools/tools.py: Chipmunk-JS 6.1 placement legality, checked against the original engine."""

from __future__ import annotations

import pytest

from sim.vtools.tools import IN_BLOCK_ZONE, OCCLUDES_BODY, OUTSIDE_SCENE, placement_error, tool_body
from sim.vtools.scenes import scene
from reference import vtools_placements

# Every illegal human placement and eight legal ones per level, as the original engine judged them
# (docs/vtools.md "The human placements and the test fixture").

# (level, tool, x, y, reason): each verdict is the original engine's (main.js checkCollision,
# run under node): touching counts as overlapping, as in Chipmunk 6's SAT.
CASES = [
    ("Basic", "obj3", 130, 80, OCCLUDES_BODY),  # tool-games environment/unit_test.py
    ("Basic", "obj2", 352, 60, OCCLUDES_BODY),  # inside the goal container
    ("Basic", "obj2", 200, 220, OCCLUDES_BODY),  # diamond tip exactly on the table top
    ("Basic", "obj2", 200, 220.5, None),
    ("Basic", "obj3", 200, 205, OCCLUDES_BODY),  # bar flush on the table top
    ("Basic", "obj3", 200, 205.01, None),
    ("Basic", "obj1", 100, 246, None),  # just above the ball
    ("Basic", "obj2", 100, 236, OCCLUDES_BODY),  # into the ball
    ("Chaining", "obj3", 300, 300, IN_BLOCK_ZONE),
    ("Basic", "obj3", 0, 300, OUTSIDE_SCENE),
    ("Basic", "obj3", 300, 600, OUTSIDE_SCENE),
    ("Basic", "obj3", 599.5, 300, OCCLUDES_BODY),  # inside the range, but into the right wall
]


@pytest.mark.parametrize(("task_id", "tool", "x", "y", "reason"), CASES)
def test_placement_cases(task_id: str, tool: str, x: float, y: float, reason: str | None) -> None:
    assert placement_error(task_id, tool, x, y) == reason


def test_human_placements_legality_matches_the_original_engine() -> None:
    rows = vtools_placements()
    wrong = [r for r in rows if (placement_error(r["level"], r["tool"], *r["pos"]) is not None) != r["illegal"]]
    assert len(rows) == 207 and sum(r["illegal"] for r in rows) == 63 and not wrong


def test_tool_body_is_centred_on_its_centre_of_mass() -> None:
    sc = scene("Basic")
    body = tool_body(sc, "Basic", "obj3", 300.0, 400.0)  # an 80x10 bar: centroid = placement
    assert body.index == len(sc.bodies) and body.dynamic and body.name == "RED TOOL"
    assert body.position == pytest.approx((300.0, 400.0))
    assert body.bbox() == pytest.approx((260.0, 395.0, 340.0, 405.0))
