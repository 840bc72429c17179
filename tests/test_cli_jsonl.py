"""The scoring CLIs as a new user runs them (subprocesses, a real `vaora serve` on loopback): safe resume,
a dead URL, errors named by input line through `score` into `passk`, Ctrl-C, keys."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest
from conftest import ROOT, SERVER_PYTHON, Server, free_port, start_server

SOLVES = "<action>[51, 39, 23]</action>"  # the paper trace's action on 00006:166 (pixels): SOLVED
MISSES = "<action>[200, 200, 5]</action>"
RUN_S = 300  # a bound on one command on a busy machine (not a timing assertion)


def client(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    """`vaora-client ARGS` as a user runs it, in a subprocess."""
    return subprocess.run(
        [sys.executable, "-m", "vaora_client.cli", *args],
        cwd=ROOT, capture_output=True, text=True, timeout=RUN_S,
        env={**os.environ, **(env or {})},
    )


def write_lines(path: Path, lines: list[object]) -> None:
    path.write_text("".join((x if isinstance(x, str) else json.dumps(x)) + "\n" for x in lines))


def read_lines(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def score(server: Server, source: Path, target: Path, *flags: str) -> subprocess.CompletedProcess[str]:
    return client("score", "--url", server.url, "--input", str(source), "--output", str(target), "--quiet",
                  *flags)


def test_errors_name_the_input_line_and_passk_counts_them(server: Server, tmp_path: Path) -> None:
    source, target = tmp_path / "completions.jsonl", tmp_path / "scored.jsonl"
    write_lines(source, [
        {"id": "a", "task_id": "00006:166", "completion": SOLVES},          # line 1: solved
        {"id": "b", "task_id": "00006:166", "completoin": SOLVES},          # line 2: a typo
        "",                                                                  # line 3: blank, skipped
        {"id": "c", "task_id": "00006:166", "completion": MISSES},          # line 4: not solved
        "{this is not json",                                                 # line 5
        {"id": "d", "task_id": "00006:166", "completion": SOLVES, "expert": "dqm"},  # line 6: bad expert
        {"id": "e", "task_id": "99999:999", "completion": SOLVES},          # line 7: unknown task
        {"id": "f", "task_id": None, "completion": SOLVES},                 # line 8: null task id
    ])
    run = score(server, source, target, "--expert", "sim", "--batch-size", "3")
    assert run.returncode == 0, run.stderr
    out = read_lines(target)
    assert len(out) == 7  # one output line per non-blank input line, in order
    by_id = {r.get("id"): r for r in out}
    assert by_id["a"]["reward"]["success"] is True and by_id["c"]["reward"]["success"] is False
    typo = by_id["b"]["error"]
    assert typo["code"] == "bad_input" and typo["line"] == 2 and typo["field"] == "completoin"
    assert typo["message"] == "line 2: completoin: unknown field; did you mean 'completion'?"
    expert = by_id["d"]["error"]
    assert expert["line"] == 6 and expert["field"] == "expert" and by_id["d"]["task_id"] == "00006:166"
    assert "items." not in expert["message"] and expert["message"].startswith("line 6: ")
    assert by_id["e"]["error"]["code"] == "unknown_task" and by_id["e"]["error"]["line"] == 7
    assert by_id["f"]["error"]["line"] == 8 and by_id["f"]["task_id"] is None
    not_json = next(r for r in out if "input" in r)
    assert not_json["error"]["line"] == 5 and not_json["error"]["code"] == "invalid_json"
    codes = {r["error"]["code"] for r in out if "error" in r}
    for code in codes:
        assert code in run.stdout.split("errors by code:")[1]
    assert "errors 5" in run.stdout

    run = client("passk", "--input", str(target), "--k", "1,3", "--json")
    assert run.returncode == 0, run.stderr
    (phyre,) = json.loads(run.stdout)
    # Countable: a, b, c, d (error lines keep their task), e (its own task): two tasks. 00006:166 has
    # attempts a (solved first), b, c, d; 99999:999 has one failed attempt.
    assert phyre["tasks"] == 2 and phyre["samples"] == 5 and phyre["errors"] == 3
    assert phyre["pass_at_percent"] == {"1": 50.0, "3": 50.0}
    assert "line 4: " in run.stderr and "line 7: " in run.stderr  # the not-JSON and null-task output lines
    assert "2 bad lines not counted" in run.stderr


def test_passk_reports_a_non_json_input_line_and_goes_on(tmp_path: Path) -> None:
    source = tmp_path / "attempts.jsonl"
    write_lines(source, [{"task_id": "t", "success": False}, "oops", {"task_id": "t", "success": True}])
    run = client("passk", "--input", str(source), "--k", "1,2", "--json")
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)[0]["pass_at_percent"] == {"1": 0.0, "2": 100.0}
    assert "line 2: not JSON" in run.stderr


def test_resume_is_refused_when_the_input_or_a_setting_changed(server: Server, tmp_path: Path) -> None:
    source, target = tmp_path / "in.jsonl", tmp_path / "out.jsonl"
    write_lines(source, [{"id": i, "task_id": "00006:166", "completion": SOLVES if i % 3 else MISSES}
                         for i in range(9)])
    first = score(server, source, target, "--expert", "sim", "--batch-size", "2")
    assert first.returncode == 0, first.stderr
    full = target.read_text()

    again = score(server, source, target, "--expert", "sim")
    assert again.returncode == 2 and "--resume" in again.stderr and "--overwrite" in again.stderr
    assert target.read_text() == full  # refused: nothing touched

    other = score(server, source, target, "--expert", "none", "--resume")
    assert other.returncode == 2
    assert "expert: it was made with 'sim', this run has 'none'" in other.stderr
    assert target.read_text() == full

    lines = full.splitlines(keepends=True)
    target.write_text("".join(lines[:4]) + lines[4][:7])  # interrupted mid-line
    resumed = score(server, source, target, "--expert", "sim", "--resume", "--batch-size", "2")
    assert resumed.returncode == 0, resumed.stderr
    assert target.read_text() == full and "resumed 4" in resumed.stdout

    other_input = tmp_path / "other.jsonl"
    write_lines(other_input, [{"id": i, "task_id": "00006:167", "completion": SOLVES} for i in range(9)])
    mixed = score(server, other_input, target, "--expert", "sim", "--resume")
    assert mixed.returncode == 2 and "input: it was made from" in mixed.stderr

    fresh = score(server, other_input, target, "--expert", "none", "--overwrite")
    assert fresh.returncode == 0, fresh.stderr
    out = read_lines(target)
    assert [r["task_id"] for r in out] == ["00006:167"] * 9
    assert all(r["reward"]["p_success"] == 1.0 for r in out)  # expert none: p = 1 for every line


def test_a_dead_url_fails_fast_with_one_clear_line(tmp_path: Path) -> None:
    url = f"http://127.0.0.1:{free_port()}"  # nothing listens there
    write_lines(tmp_path / "in.jsonl", [{"task_id": "00006:166", "completion": SOLVES}])
    for args in (
        ["score", "--input", str(tmp_path / "in.jsonl"), "--output", str(tmp_path / "out.jsonl"), "--quiet"],
        ["dataset", "--env", "phyre", "--split", "cross1-test", "--out", str(tmp_path / "data"), "--limit", "1"],
        ["passk", "--input", str(tmp_path / "in.jsonl")],  # its completion is scored at $VAORA_URL
    ):
        run = client(*args, env={"VAORA_URL": url})  # the URL from the environment, as a user sets it
        assert run.returncode == 1, (args, run.stderr)
        last = run.stderr.strip().splitlines()[-1]
        assert f"cannot reach {url}: is `vaora serve` running?" in last and "VAORA_URL" in last, run.stderr
        assert "Traceback" not in run.stderr


def test_ctrl_c_ends_with_one_line_and_the_output_resumes(server: Server, tmp_path: Path) -> None:
    source, target = tmp_path / "in.jsonl", tmp_path / "out.jsonl"
    write_lines(source, [{"id": i, "task_id": "00006:166", "completion": SOLVES if i % 2 else MISSES}
                         for i in range(4000)])
    args = ["score", "--url", server.url, "--input", str(source), "--output", str(target), "--quiet",
            "--expert", "sim", "--batch-size", "2", "--concurrency", "1"]
    # SIGINT as a terminal gives it: a test run from a background job inherits it ignored
    proc = subprocess.Popen([sys.executable, "-m", "vaora_client.cli", *args], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + RUN_S
    while not (target.exists() and target.stat().st_size > 0):  # wait for the first lines, then Ctrl-C
        assert time.monotonic() < deadline and proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=RUN_S)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert [line for line in err.splitlines() if line.strip()][-1].endswith("rerun with --resume to continue)")
    resumed = client(*args, "--resume", "--batch-size", "64")  # batching changes no result: not recorded
    assert resumed.returncode == 0, resumed.stderr
    assert [r["id"] for r in read_lines(target)] == list(range(4000))


@pytest.fixture(scope="module")
def keyed(tmp_path_factory: pytest.TempPathFactory):
    srv = start_server(tmp_path_factory.mktemp("keyed"), VAORA_API_KEY="right-key", VAORA_WORKERS="1")
    yield srv
    srv.stop()


def test_a_missing_and_a_wrong_key_are_told_apart_and_stop_at_once(keyed: Server, tmp_path: Path) -> None:
    write_lines(tmp_path / "in.jsonl", [{"task_id": "00006:166", "completion": SOLVES}])
    base = ["score", "--url", keyed.url, "--input", str(tmp_path / "in.jsonl"), "--quiet", "--expert", "sim"]
    missing = client(*base, "--output", str(tmp_path / "a.jsonl"), env={"VAORA_API_KEY": ""})
    wrong = client(*base, "--output", str(tmp_path / "b.jsonl"), env={"VAORA_API_KEY": "not-it"})
    right = client(*base, "--output", str(tmp_path / "c.jsonl"), env={"VAORA_API_KEY": "right-key"})
    assert missing.returncode == 1 and "key missing" in missing.stderr and "VAORA_API_KEY" in missing.stderr
    assert wrong.returncode == 1 and "key wrong" in wrong.stderr
    assert "STOPPED EARLY" not in missing.stdout + wrong.stdout
    assert right.returncode == 0, right.stderr
    assert read_lines(tmp_path / "c.jsonl")[0]["reward"]["success"] is True


def test_serve_on_a_busy_port_fails_at_once_naming_the_address(server: Server) -> None:
    port = server.url.rsplit(":", 1)[1]
    run = subprocess.run([SERVER_PYTHON, "-m", "service", "serve", "--port", port, "--workers", "1"],
                         cwd=ROOT, capture_output=True, text=True, timeout=RUN_S)
    assert run.returncode == 2
    assert f"127.0.0.1:{port}" in run.stderr and "in use" in run.stderr


def vaora(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([SERVER_PYTHON, "-m", "service", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=RUN_S)


def test_vaora_reward_resumes_safely_with_the_same_words(tmp_path: Path) -> None:
    source, target = tmp_path / "in.jsonl", tmp_path / "out.jsonl"
    write_lines(source, [
        {"id": 1, "task_id": "00006:166", "completion": SOLVES},
        "not json",
        {"id": 3, "task_id": "00006:166", "completion": MISSES, "expert_splt": "full"},
        {"id": 4, "task_id": "00006:166", "completion": MISSES},
    ])
    base = ["reward", "--input", str(source), "--output", str(target), "--workers", "1", "--quiet"]
    first = vaora(*base, "--expert", "sim")
    assert first.returncode == 0, first.stderr
    full = target.read_text()
    out = read_lines(target)
    assert out[1]["error"]["line"] == 2 and out[2]["error"]["line"] == 3 and out[2]["id"] == 3
    assert "2 with errors (" in first.stderr
    assert "invalid_json 1" in first.stderr and "unknown_field 1" in first.stderr  # counted by code

    again = vaora(*base, "--expert", "sim")
    assert again.returncode == 2 and "--resume" in again.stderr and "--overwrite" in again.stderr
    other = vaora(*base, "--expert", "none", "--resume")
    assert other.returncode == 2 and "expert: it was made with 'sim', this run has 'none'" in other.stderr
    assert target.read_text() == full

    target.write_text(full.splitlines(keepends=True)[0] + full.splitlines(keepends=True)[1][:5])
    resumed = vaora(*base, "--expert", "sim", "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert target.read_text() == full and "after 1 already there" in resumed.stderr


def test_score_takes_the_expert_split_and_records_it(server: Server, tmp_path: Path) -> None:
    source = tmp_path / "in.jsonl"
    write_lines(source, [{"id": 1, "task_id": "00006:166", "completion": SOLVES}])
    p = {}
    for split in ("full", "cross1"):
        target = tmp_path / f"{split}.jsonl"
        run = score(server, source, target, "--expert", "dqn", "--expert-split", split)
        assert run.returncode == 0, run.stderr
        (line,) = read_lines(target)
        assert line["reward"]["expert"] == "dqn" and line["reward"]["expert_split"] == split
        p[split] = line["reward"]["p_success"]
        with httpx.Client(base_url=server.url, timeout=120) as http:  # the same action asked of /dqn directly
            direct = http.post("/dqn", json={"task_id": "00006:166", "actions": [[51, 39, 23]],
                                             "action_space": "pixel", "expert_split": split}).json()
        assert p[split] == pytest.approx(direct["p_success"][0])
    assert p["full"] != pytest.approx(p["cross1"])  # two experts, two answers
    other = score(server, source, tmp_path / "full.jsonl", "--expert", "dqn", "--expert-split", "cross1",
                  "--resume")
    assert other.returncode == 2 and "expert_split: it was made with 'full', this run has 'cross1'" in other.stderr
