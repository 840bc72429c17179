"""The score batch job: order, item errors, bad lines, resume after a torn write, stop on a dead service."""

from __future__ import annotations

import asyncio
import dataclasses
import json
from pathlib import Path

import pytest
from client_fakes import StubService, stub_breakdown
from vaora_client import ConnectError, RetryPolicy
from vaora_client.score import ScoreJob, score_file


def _write_input(path: Path, n: int) -> list[dict]:
    rows = [
        {
            "id": i,
            "env": "phyre",
            "task_id": "missing" if i == 5 else f"00000:00{i % 5}",
            "completion": f"SOLVED <action> {i}" if i % 2 else f"miss {i}",
        }
        for i in range(n)
    ]
    lines = [json.dumps(r) for r in rows]
    lines.insert(3, "")  # blank lines are skipped
    lines.insert(7, "{not json")
    path.write_text("\n".join(lines) + "\n")
    return rows


def _read(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_scores_in_order_with_errors(tmp_path: Path) -> None:
    rows = _write_input(tmp_path / "in.jsonl", 23)
    with StubService() as server:
        summary = asyncio.run(
            score_file(
                ScoreJob(
                    tmp_path / "in.jsonl",
                    tmp_path / "out.jsonl",
                    server.url,
                    concurrency=3,
                    batch_size=4,
                    progress=False,
                )
            )
        )
    out = _read(tmp_path / "out.jsonl")
    assert len(out) == 24 and summary.scored == 24 and summary.failed == 2 and summary.stopped is None
    ids = [r.get("id") for r in out if "input" not in r]
    assert ids == [r["id"] for r in rows]  # input order kept across concurrent batches
    bad = [r for r in out if "input" in r]  # the line that is not JSON: its text, and its line number
    assert bad[0]["error"]["code"] == "invalid_json" and bad[0]["error"]["line"] == 8
    missing = next(r for r in out if r.get("id") == 5)
    # id 5 is the 6th row; a blank line is inserted before it: input line 7
    assert missing["error"]["code"] == "unknown_task" and missing["error"]["line"] == 7
    assert missing["task_id"] == "missing" and missing["error"]["message"].startswith("line 7: ")
    assert summary.error_codes == {"invalid_json": 1, "unknown_task": 1}
    first = next(r for r in out if r.get("id") == 1)
    assert first["reward"]["score"] == pytest.approx(
        stub_breakdown("00000:001", rows[1]["completion"])["score"]
    )
    assert "lines/s" in summary.table() and "gated" in summary.table()


def test_resume_after_torn_write(tmp_path: Path) -> None:
    _write_input(tmp_path / "in.jsonl", 12)
    with StubService() as server:
        job = ScoreJob(
            tmp_path / "in.jsonl", tmp_path / "out.jsonl", server.url, batch_size=5, progress=False
        )
        asyncio.run(score_file(job))
        full = (tmp_path / "out.jsonl").read_text()
        lines = full.splitlines(keepends=True)
        (tmp_path / "out.jsonl").write_text("".join(lines[:6]) + lines[6][:10])  # half a line at the end
        before = len(server.attempts("/reward"))
        summary = asyncio.run(score_file(dataclasses.replace(job, resume=True)))
        after = len(server.attempts("/reward"))
    assert (tmp_path / "out.jsonl").read_text() == full
    assert summary.resumed == 6 and summary.scored == len(lines) - 6
    assert after - before == 2  # only the remaining 7 lines were sent (5 + 2)


def test_a_service_never_reached_is_named_and_nothing_is_written(tmp_path: Path) -> None:
    _write_input(tmp_path / "in.jsonl", 10)
    with StubService() as server:
        url = server.url
    job = ScoreJob(
        tmp_path / "in.jsonl",
        tmp_path / "out.jsonl",
        url,
        batch_size=4,
        progress=False,
        retry=RetryPolicy(backoff_initial=0.01, first_contact=0.2),
    )
    with pytest.raises(ConnectError, match=f"cannot reach {url}: is `vaora serve` running"):
        asyncio.run(score_file(job))
    assert not (tmp_path / "out.jsonl").exists()
