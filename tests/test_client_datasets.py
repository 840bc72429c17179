"""The dataset job: verl parquet and a TRL dataset built from the service's prompts and images."""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest
from client_fakes import PNG_1X1, StubService
from vaora_client import AsyncClient
from vaora_client.datasets import IMAGE_TOKEN, build_dataset, fetch_rows, trl_rows, verl_rows


def _rows(url: str, limit: int | None = None):
    async def main():
        async with AsyncClient(url) as client:
            return await fetch_rows(client, "phyre", "cross1", limit)

    return asyncio.run(main())


def test_rows_carry_prompt_image_and_task_id() -> None:
    with StubService() as server:
        rows = _rows(server.url, limit=3)
    assert [r.task_id for r in rows] == StubService.TASKS[:3] and rows[0].image_png == PNG_1X1
    verl = verl_rows(rows)
    assert (
        verl[1]["extra_info"]["task_id"] == "00000:001"
        and verl[1]["reward_model"]["ground_truth"] == "00000:001"
    )
    assert verl[1]["prompt"][0]["content"].count(IMAGE_TOKEN) == 1  # one image token per image
    assert verl[1]["data_source"] == "vaora/phyre" and verl[1]["images"] == [{"bytes": PNG_1X1}]
    trl = trl_rows(rows)
    assert trl["task_id"] == StubService.TASKS[:3] and trl["prompt"][0][0]["content"][0] == {"type": "image"}


def test_build_writes_parquet_and_hf_dataset(tmp_path: Path) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    datasets = pytest.importorskip("datasets")
    with StubService() as server:

        async def main():
            async with AsyncClient(server.url) as client:
                return await build_dataset(client, "phyre", "cross1", tmp_path)

        summary = asyncio.run(main())
    assert summary.rows == 5
    table = pq.read_table(tmp_path / "verl" / "cross1.parquet").to_pylist()
    assert [r["extra_info"]["task_id"] for r in table] == StubService.TASKS
    loaded = datasets.load_from_disk(str(tmp_path / "trl" / "cross1"))
    assert loaded["task_id"] == StubService.TASKS and loaded[0]["image"].size == (1, 1)
    assert (tmp_path / "manifest-phyre-cross1.json").exists()
