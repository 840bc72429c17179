"""The Virtual Tools level files (Original and Validation), read at run time from a folder.

The levels are published research data that no package registry serves, so they are not in the
repository: `VAORA_VTOOLS_LEVELS` names a folder holding `Original/*.json` and `Validation/*.json`
as published (default: `shared/reference/vtools/levels` in the folder beside the checkout). Only
Virtual Tools needs them; PHYRE never reads them. See docs/vtools.md "Levels".
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from sim.errors import LevelsNotFoundError, UnknownSplitError, UnknownTaskError

SPLITS = ("original", "validation")  # tool-games environment/Trials/{Original,Validation}
SPLIT_FOLDERS = {"original": "Original", "validation": "Validation"}
DEFAULT_SPLIT = "original"  # the paper evaluates on the Original split (Appendix "Virtual Tool")
TOOL_NAMES = ("obj1", "obj2", "obj3")  # every level's `toolNames`
LEVELS_SETTING = "VAORA_VTOOLS_LEVELS"
DEFAULT_LEVELS = Path(__file__).resolve().parents[2].parent / "shared" / "reference" / "vtools" / "levels"


@dataclass(frozen=True, slots=True)
class Level:
    """One level file, as published.

    Attributes:
        name: the level id (the JSON file name; Launch_A/Launch_B are swapped against the paper's
            data, docs/vtools.md "Levels").
        split: "original" or "validation".
        world: the `world` dict of the file (objects in file order, blocks, gcond, defaults).
        tools: tool name -> convex polygons in the tool's local frame (world units, y up).
        text: the level's `sucText`.
    """

    name: str
    split: str
    world: dict[str, Any]
    tools: dict[str, tuple[tuple[tuple[float, float], ...], ...]]
    text: str


def levels_folder() -> Path:
    """The folder `VAORA_VTOOLS_LEVELS` names (its default when unset)."""
    value = os.environ.get(LEVELS_SETTING, "").strip()
    return Path(value).expanduser() if value else DEFAULT_LEVELS


def _missing(folder: Path, why: str) -> LevelsNotFoundError:
    return LevelsNotFoundError(
        f"Virtual Tools levels not readable at {folder} ({why}): set {LEVELS_SETTING} to the folder "
        "holding Original/*.json and Validation/*.json (serve PHYRE alone with VAORA_ENVS=phyre)",
        field=LEVELS_SETTING,
    )


def _read(path: Path, split: str) -> Level:
    data = json.loads(path.read_text(encoding="utf-8"))
    tools = {
        tool: tuple(tuple((float(x), float(y)) for x, y in poly) for poly in polys)
        for tool, polys in data["tools"].items()
    }
    return Level(path.stem, split, data["world"], tools, str(data.get("sucText", "")))


@cache
def load_levels(folder: Path) -> dict[str, Level]:
    """Every level under `folder` by id, Original first, each split in file-name order."""
    out: dict[str, Level] = {}
    for split in SPLITS:
        files = sorted((folder / SPLIT_FOLDERS[split]).glob("*.json"))
        if not files:
            raise _missing(folder, f"no {SPLIT_FOLDERS[split]}/*.json")
        for path in files:
            try:
                out[path.stem] = _read(path, split)
            except (OSError, ValueError, KeyError, TypeError) as exc:
                raise _missing(folder, f"{path.name}: {type(exc).__name__}: {exc}") from None
    return out


def all_levels() -> dict[str, Level]:
    """Every level of the folder `VAORA_VTOOLS_LEVELS` names, read once per process and folder."""
    return load_levels(levels_folder())


def level(task_id: str) -> Level:
    """The level called `task_id`; UnknownTaskError if there is none."""
    try:
        return all_levels()[task_id]
    except (KeyError, TypeError):
        raise UnknownTaskError(
            f"unknown vtools level {task_id!r}; known: {', '.join(all_levels())}"
        ) from None


def task_ids(split: str | None = None) -> tuple[str, ...]:
    """Level ids of one split; None means the Original split (the paper's 18 levels)."""
    split = DEFAULT_SPLIT if split is None else split
    if split not in SPLITS:
        raise UnknownSplitError(f"unknown vtools split {split!r}; known: {', '.join(SPLITS)}")
    return tuple(name for name, lv in all_levels().items() if lv.split == split)
