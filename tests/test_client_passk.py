"""Pass@k as the paper defines it: first success within k attempts; Virtual Tools: fewest over tools."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import pytest
from vaora_client.passk import pass_at_k, success_of, table


def _attempts(task: str, outcomes: str, **extra: object) -> list[dict]:
    return [{"task_id": task, "success": ch == "1", **extra} for ch in outcomes]


@pytest.mark.parametrize(
    "outcomes,expected,why",
    [
        ("10000", {1: 1.0, 3: 1.0, 5: 1.0}, "first attempt solves"),
        ("00100", {1: 0.0, 3: 1.0, 5: 1.0}, "third attempt solves"),
        ("00001", {1: 0.0, 3: 0.0, 5: 1.0}, "only the fifth"),
        ("00000", {1: 0.0, 3: 0.0, 5: 0.0}, "never"),
    ],
)
def test_single_task_table(outcomes: str, expected: dict[int, float], why: str) -> None:
    (result,) = pass_at_k(_attempts("t", outcomes))
    assert dict(result.pass_at) == expected, why


def test_mixed_tasks_and_attempt_order() -> None:
    records = (
        _attempts("a", "10000")
        + _attempts("b", "00000")
        + [{"task_id": "c", "attempt": 2, "success": True}, {"task_id": "c", "attempt": 1, "success": False}]
    )
    (result,) = pass_at_k(records)
    assert result.tasks == 3 and result.pass_at[1] == pytest.approx(1 / 3)
    assert result.pass_at[3] == pytest.approx(
        2 / 3
    )  # c solved on its 2nd attempt by `attempt`, not file order
    assert "some task has only 2 attempts" in table([result])


def test_virtual_tools_fewest_attempts_over_tools() -> None:
    records = (
        _attempts("basic", "00001", env="vtools", tool="obj1")
        + _attempts("basic", "01000", env="vtools", tool="obj2")
        + _attempts("basic", "00000", env="vtools", tool="obj3")
        + _attempts("00000:001", "00100")
    )
    by_env = {r.env: r for r in pass_at_k(records)}
    assert dict(by_env["vtools"].pass_at) == {1: 0.0, 3: 1.0, 5: 1.0}  # obj2 solves on attempt 2
    assert by_env["vtools"].samples == 15 and by_env["phyre"].pass_at[3] == 1.0


def test_success_from_scored_output_and_status() -> None:
    assert success_of({"reward": {"success": True}}) is True
    assert success_of({"outcome": {"action_status": "NOT_SOLVED"}}) is False
    assert success_of({"completion": "x"}) is None
    with pytest.raises(ValueError, match="neither a success nor an error"):
        pass_at_k([{"task_id": "a"}])
    with pytest.raises(ValueError, match="task_id must be a task id"):
        pass_at_k([{"success": True}])


# -- Pass@k with feedback: multi-turn episodes through the real server's /feedback ------------------------

ROOT = Path(__file__).resolve().parents[1]
TRACE = (ROOT / "tests" / "data" / "paper_traces" / "phyre.txt").read_text()  # solves 00006:166
MISS = TRACE.replace("[51, 39, 23]\n</action>", "[200, 200, 5]\n</action>")
SOLVED_AT = [  # (attempts, first solving attempt within 3, why)
    ([MISS, TRACE], 2, "solved after one feedback"),
    ([TRACE, MISS], 1, "solved at once; the later attempt is never played"),
    ([MISS, MISS, MISS, TRACE], None, "the solve is the 4th attempt, past K = 3"),
    ([MISS], None, "a one-attempt episode that misses"),
]


def _write(path: Path, lines: list[dict]) -> Path:
    path.write_text("".join(json.dumps(line) + "\n" for line in lines))
    return path


def test_feedback_pass_at_k_scores_each_episode_until_its_first_solve(server) -> None:
    from vaora_client import Client
    from vaora_client.passk_feedback import Episode, feedback_pass_at_k, feedback_table, score_episodes

    episodes = [Episode("phyre", "00006:166", tuple({"completion": a} for a in attempts)) for attempts, _, _ in SOLVED_AT]
    episodes.append(Episode("phyre", "no-such-task", ({"completion": TRACE},)))
    with Client(server.url) as client:
        scores = score_episodes(client, episodes, 3, expert="sim")
        first_try = client.feedback("phyre", "00006:166", [{"completion": TRACE}], expert="sim", frames=False)
    for score, (_, solved_at, why) in zip(scores, SOLVED_AT, strict=False):
        assert score.solved_at == solved_at and score.error is None, why
    assert [s.scored for s in scores[:4]] == [2, 1, 3, 1]
    assert scores[1].reward == first_try.episode  # the episode reward /feedback gives its first k attempts
    assert scores[4].error.code == "unknown_task" and scores[4].solved_at is None and scores[4].reward is None
    (result,) = feedback_pass_at_k(scores, (1, 2, 3))
    assert (result.tasks, result.episodes, result.attempts, result.errors) == (2, 5, 7, 1)
    assert dict(result.pass_at) == {1: 0.2, 2: 0.4, 3: 0.4}
    assert result.reward_mean == pytest.approx(sum(s.reward["score"] for s in scores[:4]) / 4)
    assert "refused" in feedback_table([result])


def test_cli_passk_turns_reports_feedback_next_to_independent_attempts(server, tmp_path: Path) -> None:
    from vaora_client.cli import main

    episodes = _write(
        tmp_path / "episodes.jsonl",
        [{"task_id": "00006:166", "attempts": [{"completion": a} for a in attempts]} for attempts, _, _ in SOLVED_AT]
        + [{"task_id": "00006:166", "attempts": [{"action": [200, 200, 5], "action_space": "pixel"},
                                                  {"action": [51, 39, 23], "action_space": "pixel"}]}],
    )
    independent = _write(tmp_path / "independent.jsonl", [{"task_id": "00006:166", "completion": MISS},
                                                          {"task_id": "00006:166", "completion": TRACE}])
    common = ["passk", "--input", str(episodes), "--url", server.url, "--expert", "sim"]
    with contextlib.redirect_stdout(io.StringIO()) as out:
        assert main([*common, "--turns", "2", "--independent", str(independent), "--json"]) == 0
    report = json.loads(out.getvalue())
    (feedback,) = report["with_feedback"]
    assert report["turns"] == 2 and feedback["pass_at_percent"] == {"1": 20.0, "2": 60.0}  # k up to K, and K
    assert feedback["episodes"] == 5 and feedback["errors"] == 0
    assert report["independent"][0]["pass_at_percent"] == {"1": 0.0, "2": 100.0}
    with contextlib.redirect_stdout(io.StringIO()) as out:
        assert main([*common, "--turns", "3"]) == 0
    assert "Pass@k with feedback" in out.getvalue() and "Pass@3 %" in out.getvalue()
    with contextlib.redirect_stderr(io.StringIO()) as err:
        assert main([*common, "--turns", "2", "--k", "3"]) == 2
        assert main([*common, "--turns", "17"]) == 2
    assert "cannot exceed --turns 2" in err.getvalue() and "1..16" in err.getvalue()
    bad = _write(tmp_path / "bad.jsonl", [{"task_id": "00006:166", "completion": TRACE}])
    with contextlib.redirect_stderr(io.StringIO()) as err:
        assert main(["passk", "--input", str(bad), "--url", server.url, "--turns", "2"]) == 1
    assert "record 1: attempts must be a non-empty list" in err.getvalue()
