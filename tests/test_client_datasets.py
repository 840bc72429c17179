"""The dataset job: verl parquet and a TRL dataset built from the service's prompts and images."""

from __future__ import annotations

import asyncio
from pathlib import Path
from types import SimpleNamespace

import pytest
from client_fakes import PNG_1X1, StubService
from vaora_client import AsyncClient
from vaora_client.datasets import IMAGE_TOKEN, build_dataset, fetch_rows, trl_rows, verl_rows


def _rows(url: str, limit: int | None = None):
    async def main():
        async with AsyncClient(url) as client:
            return await fetch_rows(client, "phyre", "cross1-train", limit)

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
    # One image token per image, where the prompt has it (the stub's prompt ends with it)
    assert verl[1]["prompt"][0]["content"] == "Solve task 00000:001. <image>"
    assert verl[1]["data_source"] == "vaora/phyre" and verl[1]["images"] == [{"bytes": PNG_1X1}]
    trl = trl_rows(rows)
    assert trl["task_id"] == StubService.TASKS[:3]
    assert trl["prompt"][0][0]["content"] == [{"type": "text", "text": "Solve task 00000:000. "}, {"type": "image"}]
    assert trl["tool"] == ["", "", ""] and verl[0]["extra_info"]["tool"] == ""  # PHYRE has no tools


def test_build_writes_parquet_and_hf_dataset(tmp_path: Path) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    datasets = pytest.importorskip("datasets")
    with StubService() as server:

        async def main():
            async with AsyncClient(server.url) as client:
                return await build_dataset(client, "phyre", "cross1", tmp_path)

        summary = asyncio.run(main())
    assert summary.rows == 10  # `cross1` is both of its sides, cross1-train and cross1-test
    for side in ("cross1-train", "cross1-test"):
        table = pq.read_table(tmp_path / "verl" / f"{side}.parquet").to_pylist()
        assert [r["extra_info"]["task_id"] for r in table] == StubService.TASKS
        assert {r["extra_info"]["split"] for r in table} == {side}
        loaded = datasets.load_from_disk(str(tmp_path / "trl" / side))
        assert loaded["task_id"] == StubService.TASKS and loaded[0]["image"].size == (1, 1)
        assert (tmp_path / f"manifest-phyre-{side}.json").exists()


def test_verl_rl_dataset_reads_the_parquet(tmp_path: Path) -> None:
    """verl's RLHFDataset loads the parquet: one image part, the text, the task id (where verl installs)."""
    pytest.importorskip("verl")
    from omegaconf import OmegaConf
    from verl.utils.dataset.rl_dataset import RLHFDataset

    with StubService() as server:

        async def main():
            async with AsyncClient(server.url) as client:
                return await build_dataset(client, "phyre", "cross1", tmp_path, formats=("verl",))

        asyncio.run(main())
    config = OmegaConf.create({"filter_overlong_prompts": False, "cache_dir": str(tmp_path / "cache")})
    # RLHFDataset only checks that a processor exists before building messages (rl_dataset.py:323); the
    # processor itself is used for length filtering (off here) and by the rollout, not in __getitem__.
    no_hub_processor = SimpleNamespace()
    dataset = RLHFDataset(
        data_files=[str(tmp_path / "verl" / "cross1-train.parquet")],
        tokenizer=None,
        config=config,
        processor=no_hub_processor,
    )
    row = dataset[1]
    content = row["raw_prompt"][0]["content"]
    assert [part["type"] for part in content] == ["text", "image"] and "00000:001" in content[0]["text"]
    assert content[1]["image"].size == (1, 1)
    assert row["extra_info"]["task_id"] == "00000:001" and row["reward_model"]["ground_truth"] == "00000:001"
    assert row["data_source"] == "vaora/phyre"
