"""The vaora-client command: score, dataset and passk end to end against a loopback service."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from client_fakes import ScriptedServer, Step, StubService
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
        assert result["pass_at_percent"] == {
            "1": pytest.approx(100 / 3),
            "3": pytest.approx(200 / 3),
            "5": pytest.approx(200 / 3),
        }
        assert main(["passk", "--input", str(tmp_path / "in.jsonl")]) == 2  # unscored lines need --url
        assert main(["passk", "--input", str(tmp_path / "in.jsonl"), "--url", server.url]) == 0
        table = capsys.readouterr().out
        assert "Pass@3 %" in table and f"{200 / 3:.2f}" in table  # the same units as --json


def test_passk_counts_error_lines_as_failed_attempts(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    lines = [
        {"task_id": "a", "reward": {"success": False}},
        {"task_id": "a", "completion": "x", "error": {"code": "worker_crashed", "message": "died"}},
        {"task_id": "a", "reward": {"success": True}},
        {"task_id": "b", "error": {"code": "bad_input", "message": "no completion"}},
    ]
    (tmp_path / "scored.jsonl").write_text("".join(json.dumps(r) + "\n" for r in lines))
    assert main(["passk", "--input", str(tmp_path / "scored.jsonl"), "--k", "1,3", "--json"]) == 0
    (result,) = json.loads(capsys.readouterr().out)
    assert result["errors"] == 2 and result["samples"] == 4
    assert result["pass_at_percent"] == {"1": 0.0, "3": 50.0}  # a: solved on its 3rd attempt; b: never


def test_passk_counts_a_null_task_id_as_a_bad_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    lines = [{"task_id": "a", "success": True}, {"task_id": None, "success": True}]
    (tmp_path / "s.jsonl").write_text("".join(json.dumps(r) + "\n" for r in lines))
    assert main(["passk", "--input", str(tmp_path / "s.jsonl"), "--k", "1", "--json"]) == 0
    out = capsys.readouterr()
    assert "line 2: task_id must be a task id, got None" in out.err and "1 bad lines not counted" in out.err
    assert json.loads(out.out)[0]["tasks"] == 1


def test_score_stops_resumable_on_an_outage_after_the_service_answered(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    (tmp_path / "in.jsonl").write_text(json.dumps({"task_id": "a", "completion": "x"}) + "\n")
    busy = Step(503, {"error": {"code": "not_ready", "message": "starting"}}, {"Retry-After": "0"})
    with ScriptedServer({"/limits": [Step(200, {"max_batch_items": 64})], "/reward": [busy]}) as server:
        code = main(
            [
                "score", "--url", server.url, "--input", str(tmp_path / "in.jsonl"),
                "--output", str(tmp_path / "out.jsonl"), "--quiet", "--max-attempts", "2",
            ]
        )
        assert len(server.attempts("/reward")) == 2  # retried (the outage policy), then stopped
    assert code == EXIT_STOPPED
    retries = [r.getMessage() for r in caplog.records if r.name == "vaora_client"]
    assert len(retries) == 1 and "POST /reward: 503 not_ready; retrying in" in retries[0]  # with its reason


def test_score_of_a_service_never_reached_says_where_it_looked(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "in.jsonl").write_text(json.dumps({"task_id": "a", "completion": "x"}) + "\n")
    with StubService() as server:
        url = server.url
    code = main(["score", "--url", url, "--input", str(tmp_path / "in.jsonl"), "--output",
                 str(tmp_path / "out.jsonl"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and err[-1].startswith(f"vaora-client score: cannot reach {url}: is `vaora serve` running?")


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
    # A paper split without a side: both sides, named so (train_files / val_files)
    assert "10 prompts written" in out.out and "unknown env" in out.err
    assert (tmp_path / "verl" / "cross1-train.parquet").exists()
    assert (tmp_path / "verl" / "cross1-test.parquet").exists()
