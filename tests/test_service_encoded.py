"""A worker's results cross the pipe encoded once (orjson) and go into answers and JSONL lines as they are."""

from __future__ import annotations

import math
import pickle
import subprocess
import sys

import numpy as np
import pytest

from service.commands.jsonl import dumps, loads
from service.http.routes.common import to_json
from service.work import Done, Encoded, ExpertChoice, RewardJob, SimulateJob
from sim.outcome import Action, Event, Outcome, Placement, SceneObject, SimulationStatus


def test_an_encoded_value_decodes_to_its_json_form() -> None:
    value = {"a": (1, 2), "b": np.float64(0.25), "c": None, "d": [np.int64(3)], 7: "seven"}
    # JSON has no tuples, numpy scalars or integer keys: lists, plain numbers, string keys.
    assert Encoded.of(value).decode() == {"a": [1, 2], "b": 0.25, "c": None, "d": [3], "7": "seven"}


def test_done_data_is_the_value_as_python_objects() -> None:
    assert Done(Encoded(b'{"status":"SOLVED","steps":12}')).data == {"status": "SOLVED", "steps": 12}
    assert Done({"p_success": [0.5]}).data == {"p_success": [0.5]}
    assert Done(b"\x89PNG").data == b"\x89PNG"  # a picture stays bytes


def test_an_answer_embeds_encoded_values_byte_for_byte() -> None:
    body = {"results": [Encoded(b'{"x":1.5,"y":[1,2]}'), {"error": {"code": "unknown_task"}}]}
    assert to_json(body) == b'{"results":[{"x":1.5,"y":[1,2]},{"error":{"code":"unknown_task"}}]}'
    assert to_json(Encoded(b'{"a":true}')) == b'{"a":true}'  # a one-item answer is the value itself


def test_a_jsonl_record_embeds_the_worker_encoding() -> None:
    line = dumps({"id": 3, "outcome": Encoded(b'{"steps":40}'), "name": "b\u00e9"})
    assert line == '{"id":3,"outcome":{"steps":40},"name":"b\u00e9"}\n'


def test_lines_read_like_json_including_what_orjson_refuses() -> None:
    assert loads('{"task_id": "00000:000", "action": [0.5, 0.5, 0.5]}') == {
        "task_id": "00000:000", "action": [0.5, 0.5, 0.5]}
    value = loads('{"action": [NaN, 1]}')  # read as NaN, so the item's validation names the field
    assert math.isnan(value["action"][0]) and value["action"][1] == 1
    assert loads('{"n": 123456789012345678901234567890}') == {"n": 123456789012345678901234567890}
    with pytest.raises(ValueError):
        loads('{"action": [0.5,')


def test_jobs_and_results_survive_the_pipe() -> None:
    from service.vaora import DEFAULT_CONFIG

    jobs = [
        SimulateJob("phyre", "00000:000", (0.5, 0.5, 0.5), "normalized"),
        RewardJob("<action>[1, 2, 3]</action>", DEFAULT_CONFIG, "vaora", ExpertChoice("mc", None, (("mc_k", 4.0),)),
                  task_id="00000:000"),
        Done(Encoded(b"{}"), rollouts=2, cache_hits=1),
    ]
    assert pickle.loads(pickle.dumps(jobs)) == jobs


def test_an_outcome_pickles_without_what_was_derived_from_it() -> None:
    outcome = Outcome(
        env="phyre", task_id="00000:000",
        objects=(SceneObject("GREEN BALL", 10.0, 20.0, 8.0, (6.0, 16.0, 14.0, 24.0), "TOP-LEFT", 4),),
        action=Action(30.0, 40.0, 5.0), status=SimulationStatus.SOLVED, steps=100,
        events=(Event("ACTION", "GREEN BALL", (12.0, 22.0), "RIGHT", None, 4, 7),),
        placements=(Placement("GREEN BALL", "BOTTOM-RIGHT", 4),), first_contact_index=4,
    )
    object.__setattr__(outcome, "derived", "a truth")
    back = pickle.loads(pickle.dumps(outcome))
    assert back == outcome and back.to_dict() == outcome.to_dict()
    assert back.derived is None and back.status is SimulationStatus.SOLVED


def test_a_batch_command_does_not_import_torch_or_the_web_framework() -> None:
    code = ("import sys; from service.commands.main import build_parser; build_parser('simulate'); "
            "import service.http.pools, service.commands.jsonl; "
            "print(sorted(m for m in ('torch', 'fastapi', 'starlette') if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"


def test_help_still_lists_every_subcommand() -> None:
    from service.commands.main import COMMAND_MODULES, build_parser

    choices = build_parser(None)._subparsers._group_actions[0].choices  # type: ignore[union-attr]
    assert set(choices) == {name.rsplit(".", 1)[1] for name in COMMAND_MODULES}
    assert set(build_parser("reward")._subparsers._group_actions[0].choices) == {"reward"}  # type: ignore[union-attr]
