"""The `dataset` job: training prompts (appendix prompt + scene image + task id) pulled from the service."""

from __future__ import annotations

import asyncio
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .client import AsyncClient
from .errors import MissingExtraError
from .resume import ResumeError

__all__ = [
    "DatasetSummary",
    "Row",
    "build_dataset",
    "fetch_rows",
    "split_sides",
    "trl_rows",
    "verl_rows",
]

IMAGE_TOKEN = "<image>"  # verl splits user text on it (verl 0.9.1 verl/utils/dataset/rl_dataset.py:330)
DATA_SOURCE_PREFIX = "vaora/"  # verl's data_source; vaora_client.verl reads the env back from it
ABILITY = "physical_reasoning"  # verl's `ability` column
FORMATS = ("verl", "trl")
SIDES = ("train", "test")  # a paper split `crossN` is the pair `crossN-train` / `crossN-test`
ALL_TOOLS = "all"
EXTRA_HINT = "pip install 'vaora-client[datasets]' (from a checkout: pip install './clients[datasets]')"


@dataclass(frozen=True, slots=True)
class Row:
    """One task's training prompt."""

    env: str
    split: str | None
    index: int
    task_id: str
    prompt: str
    image_png: bytes
    tool: str | None = None  # Virtual Tools: the tool the prompt describes (one row per tool)


@dataclass(frozen=True, slots=True)
class DatasetSummary:
    """What was written."""

    rows: int
    paths: tuple[str, ...]


async def split_sides(client: AsyncClient, env: str, split: str | None) -> list[str | None]:
    """The splits to write for `split`: itself, or both sides of a paper split named without one.

    `cross1` means `cross1-train` and `cross1-test` when the server lists those (a training run needs
    the one for `train_files` and the other for `val_files`). A name the server does not know is sent
    as it is, so the server's 404 lists the valid names.
    """
    if split is None:
        return [None]
    names = set(await client.splits(env))
    sides = [f"{split}-{side}" for side in SIDES]
    if all(side in names for side in sides):
        return list(sides)
    return [split]


async def fetch_rows(
    client: AsyncClient, env: str, split: str | None, limit: int | None = None, tool: str | None = None
) -> list[Row]:
    """Every task of the split with its prompt and image, in the service's order.

    An env whose tasks list tools (Virtual Tools) gets one row per task and tool (`tool`: that tool only;
    None or "all": each of the task's tools), each with the prompt describing that tool.
    """
    ids = await client.tasks(env, split=split)
    ids = ids[:limit] if limit else ids
    has_tools = bool(ids) and bool((await client.task(env, ids[0])).tools)

    async def tools_of(task_id: str) -> list[str | None]:
        if not has_tools:
            return [None]
        if tool not in (None, ALL_TOOLS):
            return [tool]
        return list((await client.task(env, task_id)).tools)

    async def one(task_id: str, name: str | None) -> tuple[str, str, bytes, str | None]:
        prompt, image = await asyncio.gather(client.prompt(env, task_id, tool=name), client.image(env, task_id))
        return task_id, prompt.text, image, name

    tools = await asyncio.gather(*(tools_of(t) for t in ids))
    fetched = await asyncio.gather(*(one(t, name) for t, names in zip(ids, tools) for name in names))
    return [
        Row(env=env, split=split, index=i, task_id=task_id, prompt=text, image_png=image, tool=name)
        for i, (task_id, text, image, name) in enumerate(fetched)
    ]


def _parts(prompt: str) -> tuple[str, str]:
    """The prompt's text before and after its `<image>` (none: the image goes first)."""
    before, token, after = prompt.partition(IMAGE_TOKEN)
    return (before, after) if token else ("", prompt)


def _verl_text(prompt: str) -> str:
    """The user turn with one `<image>`, where the prompt puts it ("This is the input scene: <image>")."""
    before, after = _parts(prompt)
    return before + IMAGE_TOKEN + after.replace(IMAGE_TOKEN, "")


def _trl_content(prompt: str) -> list[dict[str, Any]]:
    """Text, image, text: the image part where the prompt's `<image>` is."""
    before, after = _parts(prompt)
    after = after.replace(IMAGE_TOKEN, "")
    return [
        *([{"type": "text", "text": before}] if before.strip() else []),
        {"type": "image"},
        *([{"type": "text", "text": after}] if after.strip() else []),
    ]


def verl_rows(rows: Sequence[Row]) -> list[dict[str, Any]]:
    """verl's RL parquet rows: one `<image>` in the user turn, `images`, the task id in `extra_info`."""
    return [
        {
            "data_source": f"{DATA_SOURCE_PREFIX}{row.env}",
            "prompt": [{"role": "user", "content": _verl_text(row.prompt)}],
            "images": [{"bytes": row.image_png}],
            "ability": ABILITY,
            "reward_model": {"style": "rule", "ground_truth": row.task_id},
            "extra_info": {
                "task_id": row.task_id,
                "env": row.env,
                "split": row.split or "",
                "index": row.index,
                "tool": row.tool or "",
            },
        }
        for row in rows
    ]


def trl_rows(rows: Sequence[Row]) -> dict[str, list[Any]]:
    """TRL's conversational VLM columns: image + text parts, `image`, `task_id` and `env`."""
    return {
        "prompt": [
            [
                {"role": "user", "content": _trl_content(r.prompt)}
            ]
            for r in rows
        ],
        "image": [{"bytes": r.image_png, "path": None} for r in rows],
        "task_id": [r.task_id for r in rows],
        "env": [r.env for r in rows],
        "tool": [r.tool or "" for r in rows],
    }


def _write_verl(rows: Sequence[Row], path: Path) -> None:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as exc:
        raise MissingExtraError(f"parquet output needs pyarrow: {EXTRA_HINT}") from exc
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.Table.from_pylist(verl_rows(rows)), path)


def _write_trl(rows: Sequence[Row], path: Path) -> None:
    try:
        import datasets
        import PIL  # noqa: F401 - datasets.Image() encodes with it
    except ImportError as exc:
        raise MissingExtraError(f"the TRL dataset needs `datasets`: {EXTRA_HINT}") from exc
    columns = trl_rows(rows)
    features = datasets.Features(
        {
            "prompt": [
                {
                    "role": datasets.Value("string"),
                    "content": [{"type": datasets.Value("string"), "text": datasets.Value("string")}],
                }
            ],
            "image": datasets.Image(),
            "task_id": datasets.Value("string"),
            "env": datasets.Value("string"),
            "tool": datasets.Value("string"),
        }
    )
    for turn in columns["prompt"]:  # Arrow structs need every key on every part
        for part in turn[0]["content"]:
            part.setdefault("text", None)
    datasets.Dataset.from_dict(columns, features=features).save_to_disk(str(path))


async def build_dataset(
    client: AsyncClient,
    env: str,
    split: str | None,
    out: Path,
    formats: Sequence[str] = FORMATS,
    limit: int | None = None,
    *,
    tool: str | None = None,
    overwrite: bool = False,
) -> DatasetSummary:
    """Write `out/verl/<split>.parquet` and/or `out/trl/<split>/` (a `datasets.load_from_disk` folder),
    and `out/manifest-<env>-<split>.json`; for a paper split named without a side (`cross1`), each of its
    sides (`cross1-train`, `cross1-test`).

    Virtual Tools: a row per task and tool (`tool`: one tool only), the tool in `extra_info.tool` / `tool`.

    Raises:
        MissingExtraError: pyarrow or datasets is not installed (the `datasets` extra).
        ValueError: An unknown format.
        ResumeError: A file to write exists and `overwrite` is False (nothing is written).
    """
    unknown = set(formats) - set(FORMATS)
    if unknown:
        raise ValueError(f"unknown format(s) {sorted(unknown)}; known: {', '.join(FORMATS)}")
    sides = await split_sides(client, env, split)
    if not overwrite:
        targets = [out / "verl" / f"{side or 'all'}.parquet" for side in sides if "verl" in formats]
        targets += [out / "trl" / (side or "all") for side in sides if "trl" in formats]
        existing = [str(path) for path in targets if path.exists()]
        if existing:
            raise ResumeError(f"{', '.join(existing)} already exist: pass --overwrite to replace them")
    total, paths = 0, []
    for side in sides:
        rows = await fetch_rows(client, env, side, limit, tool)
        name = side or "all"
        written = []
        if "verl" in formats:
            _write_verl(rows, out / "verl" / f"{name}.parquet")
            written.append(str(out / "verl" / f"{name}.parquet"))
        if "trl" in formats:
            _write_trl(rows, out / "trl" / name)
            written.append(str(out / "trl" / name))
        out.mkdir(parents=True, exist_ok=True)
        manifest = {
            "env": env,
            "split": side,
            "rows": len(rows),
            "task_ids": [r.task_id for r in rows],
            "url": str(client.base_url),
            "paths": written,
        }
        (out / f"manifest-{env}-{name}.json").write_text(json.dumps(manifest, indent=1))
        total += len(rows)
        paths += written
    return DatasetSummary(rows=total, paths=tuple(paths))
