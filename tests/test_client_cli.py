"""The vaora-client command: score, dataset and passk end to end against a loopback service."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from client_fakes import StubService
from vaora_client.cli import EXIT_STOPPED, main


def test_score_then_passk(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rows = [
        {"task_id": f"00000:00{t}", "completion": "SOLVED" if (t, k) in {(0, 0), (1, 2)} else "no"}
        for t in range(3)
        for k in range(5)
    ]
    (tmp_path / "in.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    with StubService() as server:
        code = main(
            [
                "score",
                "--url",
                server.url,
                "--input",
                str(tmp_path / "in.jsonl"),
                "--output",
                str(tmp_path / "out.jsonl"),
                "--no-progress",
                "--batch-size",
                "4",
            ]
        )
        assert code == 0
        assert "gated" in capsys.readouterr().out
        assert main(["passk", "--input", str(tmp_path / "out.jsonl"), "--json"]) == 0
        (result,) = json.loads(capsys.readouterr().out)
        assert result["pass_at"] == {
            "1": pytest.approx(1 / 3),
            "3": pytest.approx(2 / 3),
            "5": pytest.approx(2 / 3),
        }
        assert main(["passk", "--input", str(tmp_path / "in.jsonl")]) == 2  # unscored lines need --url
        assert main(["passk", "--input", str(tmp_path / "in.jsonl"), "--url", server.url]) == 0
        assert "Pass@3" in capsys.readouterr().out


def test_score_against_dead_service_exits_resumable(tmp_path: Path) -> None:
    (tmp_path / "in.jsonl").write_text(json.dumps({"task_id": "a", "completion": "x"}) + "\n")
    with StubService() as server:
        url = server.url
    code = main(
        [
            "score",
            "--url",
            url,
            "--input",
            str(tmp_path / "in.jsonl"),
            "--output",
            str(tmp_path / "out.jsonl"),
            "--no-progress",
            "--max-attempts",
            "2",
        ]
    )
    assert code == EXIT_STOPPED


def test_dataset_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("pyarrow")
    with StubService() as server:
        assert (
            main(
                [
                    "dataset",
                    "--url",
                    server.url,
                    "--env",
                    "phyre",
                    "--split",
                    "cross1",
                    "--out",
                    str(tmp_path),
                    "--format",
                    "verl",
                ]
            )
            == 0
        )
        assert main(["dataset", "--url", server.url, "--env", "nope", "--out", str(tmp_path)]) == 1
    out = capsys.readouterr()
    assert "5 prompts written" in out.out and "unknown env" in out.err
    assert (tmp_path / "verl" / "cross1.parquet").exists()
