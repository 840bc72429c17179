"""`vaora simulate`: a JSONL batch through the simulator; bad lines get an error, the run goes on."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path


from reference import phyre_reference

# Rows of the real PHYRE's results (the development set): one solution and one valid miss.
REFERENCE = phyre_reference()
SOLVED_ROW = REFERENCE["solutions"][0]
MISS_ROW = next(r for r in REFERENCE["sample"] if r["status"] == "NOT_SOLVED")


def test_simulate_command(tmp_path: Path) -> None:
    lines = [
        {"env": "phyre", "task_id": SOLVED_ROW["task_id"], "action": SOLVED_ROW["action"], "action_space": "normalized"},
        "not json",
        {"env": "nope", "task_id": "00000:000", "action": [0.5, 0.5, 0.5]},
        {"env": "phyre", "task_id": "00000:000", "action": [1, 2]},
        {"env": "phyre", "task_id": "77777:000", "action": [0.5, 0.5, 0.5]},
        {"env": "phyre", "task_id": MISS_ROW["task_id"], "action": MISS_ROW["action"], "action_space": "normalized"},
        {"env": "phyre", "task_id": "00000:000", "action": [3, 0.5, 0.5]},
    ]
    src = tmp_path / "in.jsonl"
    src.write_text("\n".join(line if isinstance(line, str) else json.dumps(line) for line in lines) + "\n")
    out = tmp_path / "out.jsonl"
    proc = subprocess.run(
        [sys.executable, "-m", "service", "simulate", "--input", str(src), "--output", str(out), "--workers", "2"],
        capture_output=True, text=True, check=True,
    )
    rows = [json.loads(x) for x in out.read_text().splitlines()]
    assert len(rows) == len(lines)
    assert rows[0]["status"] == "SOLVED" and "outcome" in rows[0]  # as the real PHYRE says
    assert rows[0]["first_contact_index"] == SOLVED_ROW["first_contact_body"]
    assert rows[0]["task_id"] == SOLVED_ROW["task_id"]
    assert rows[1]["error"]["field"] == "line"
    assert rows[2]["error"]["field"] == "env" and "phyre" in rows[2]["error"]["message"]
    assert rows[3]["error"]["field"] == "action"
    assert rows[4]["error"]["field"] == "task_id"
    assert rows[5]["status"] == "NOT_SOLVED" and rows[5]["task_id"] == MISS_ROW["task_id"]
    assert rows[6]["status"] == "INVALID" and rows[6]["invalid_reason"] == "out_of_range"
    assert "4 with errors" in proc.stderr


def test_missing_arguments_exit_nonzero() -> None:
    proc = subprocess.run([sys.executable, "-m", "service", "simulate"], capture_output=True, text=True)
    assert proc.returncode == 2 and "--input" in proc.stderr
