"""The 2,500 PHYRE ball-tier tasks as Scenes, and PHYRE's and the paper's splits."""

from __future__ import annotations

import gzip
import hashlib
from functools import cache
from importlib import resources

import orjson

from sim.errors import UnknownSplitError, UnknownTaskError
from sim.scene import Body, Circle, Color, Goal, Polygon, Scene, ShapeType

SCENE_SIZE = 256  # scene.width == scene.height == 256 px (`src/if/scene.thrift`)
WALL_COUNT = 4  # bodies 0-3 are the walls in every task (PHYRE.md "Walls")
DYNAMIC = 2  # scene.thrift BodyType.DYNAMIC
TEMPLATES = tuple(f"{i:05d}" for i in range(25))
TRAIN_SHARE = 0.8  # `phyre/metrics.py:46`
FOLDS = range(10)  # PHYRE reports means over 10 folds (seeds 0-9)
# Paper, Appendix "Three-Split Protocol": held-out test templates of each cross-task split.
PAPER_TEST_TEMPLATES = {
    "cross1": ("00001", "00002", "00003", "00006", "00013"),
    "cross2": ("00000", "00001", "00003", "00012", "00014"),
    "cross3": ("00000", "00001", "00002", "00009", "00015"),
}
# The task sets a model of the tasks is trained on: all of them, or the training side of a paper split.
TRAINING_SPLITS = ("full", *PAPER_TEST_TEMPLATES)


def _body(index: int, raw: dict) -> Body:
    shapes = tuple(
        Circle(radius=s[1]) if s[0] == "circle" else Polygon(vertices=tuple((v[0], v[1]) for v in s[1]))
        for s in raw["shapes"]
    )
    return Body(
        index=index,
        color=Color(raw["color"]),
        shape_type=ShapeType(raw["shape_type"]),
        dynamic=raw["body_type"] == DYNAMIC,
        shapes=shapes,
        position=(raw["position"][0], raw["position"][1]),
        angle=raw["angle"],
        diameter=raw["diameter"],
        is_wall=index < WALL_COUNT,
    )


@cache
def _raw_tasks() -> dict[str, dict]:
    data = resources.files("sim").joinpath("data/phyre/tasks.json.gz").read_bytes()
    return {t["task_id"]: t for t in orjson.loads(gzip.decompress(data))["tasks"]}  # ~4x json's speed


@cache
def all_task_ids() -> tuple[str, ...]:
    """All 2,500 ids, sorted ("00000:000" ... "00024:693"): 100 per template."""
    return tuple(sorted(_raw_tasks()))


@cache
def load_scene(task_id: str) -> Scene:
    """The Scene of one task (built once per process)."""
    try:
        raw = _raw_tasks()[task_id]
    except (KeyError, TypeError):
        raise UnknownTaskError(
            f"unknown PHYRE task_id {task_id!r}; ids look like '00000:000' (template 00000-00024, then the task number; see GET /tasks)"
        ) from None
    body1, body2, _ = raw["goal"]
    return Scene(
        env="phyre",
        task_id=task_id,
        width=SCENE_SIZE,
        height=SCENE_SIZE,
        bodies=tuple(_body(i, b) for i, b in enumerate(raw["bodies"])),
        goal=Goal(body1=body1, body2=body2, relation="TOUCHING"),
        description=raw["description"],
    )


def _stable_shuffle(items: list[str], salt: str) -> list[str]:
    # Same order as `phyre/util.py` stable_shuffle: sort by md5(item + salt).
    return sorted(items, key=lambda s: hashlib.md5((s + salt).encode("utf8")).hexdigest())


def _by_template() -> dict[str, list[str]]:
    groups: dict[str, list[str]] = {t: [] for t in TEMPLATES}
    for task_id in all_task_ids():
        groups[task_id.split(":")[0]].append(task_id)
    return groups


def _within_template(fold: int) -> tuple[list[str], list[str]]:
    # `phyre/metrics.py` _single_template + _within_template: each template 80/20.
    train: list[str] = []
    test: list[str] = []
    for _, ids in sorted(_by_template().items()):
        ids = _stable_shuffle(ids, f"ball_online_ind_tasks{fold}")
        size = int(round(len(ids) * TRAIN_SHARE))
        train += ids[:size]
        test += ids[size:]
    return train, test


def _cross_template(fold: int) -> tuple[list[str], list[str]]:
    # `phyre/metrics.py` _cross_template: 20 templates train, 5 test.
    groups = _by_template()
    order = _stable_shuffle(list(groups), f"ball_cross_template_half_{fold}")
    size = int(round(len(order) * TRAIN_SHARE))
    return sum((groups[t] for t in order[:size]), []), sum((groups[t] for t in order[size:]), [])


def _paper_split(name: str) -> tuple[list[str], list[str]]:
    held_out = set(PAPER_TEST_TEMPLATES[name])
    ids = all_task_ids()
    return [t for t in ids if t[:5] not in held_out], [t for t in ids if t[:5] in held_out]


def split_names() -> tuple[str, ...]:
    """Names `split_task_ids` accepts: `full`, `crossN-train|test` (paper), PHYRE's folds."""
    names = ["full"]
    for paper in PAPER_TEST_TEMPLATES:
        names += [f"{paper}-train", f"{paper}-test"]
    for kind in ("within", "cross"):
        for fold in FOLDS:
            names += [f"{kind}-{fold}-train", f"{kind}-{fold}-test"]
    return tuple(names)


@cache
def split_task_ids(split: str) -> tuple[str, ...]:
    """Task ids of a split (sorted).

    `full` = all 2,500; `cross1-train` / `cross1-test` ... `cross3-*` = the paper's three-split
    protocol; `within-F-train|test` and `cross-F-train|test` = PHYRE's ball_within_template and
    ball_cross_template folds F = 0..9 (`phyre/metrics.py` get_fold test ids; train = the rest).
    """
    if split == "full":
        return all_task_ids()
    parts = split.rsplit("-", 1) if isinstance(split, str) else []
    if len(parts) == 2 and parts[1] in ("train", "test"):
        head, side = parts
        pair: tuple[list[str], list[str]] | None = None
        if head in PAPER_TEST_TEMPLATES:
            pair = _paper_split(head)
        else:
            kind, _, fold = head.partition("-")
            if kind in ("within", "cross") and fold.isdigit() and int(fold) in FOLDS:
                pair = (_within_template if kind == "within" else _cross_template)(int(fold))
        if pair is not None:
            return tuple(sorted(pair[0] if side == "train" else pair[1]))
    raise UnknownSplitError(
        f"unknown PHYRE split {split!r}; known: full, cross1-train, cross1-test, ..., "
        f"within-0-train ... within-9-test, cross-0-train ... cross-9-test"
    )
