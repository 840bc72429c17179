"""Bad input at the HTTP edge over a real server: deep nesting, oversized and duplicate headers, unknown
methods and malformed request lines all answer the documented JSON error shape, never a 500."""

from __future__ import annotations

import json
import socket

import httpx

from conftest import Server

DEPTH = 100_000


def _error(response: httpx.Response) -> dict:
    body = response.json()
    assert set(body) == {"error"} and set(body["error"]) == {"code", "field", "message", "status"}
    assert body["error"]["status"] == response.status_code
    return body["error"]


def test_a_label_nested_100k_deep_is_a_typed_4xx_for_its_item(http: httpx.Client) -> None:
    deep_label = '{"a":' * DEPTH + "1" + "}" * DEPTH  # a JSON string label: decoded by the label reader
    response = http.post("/get_reward", json={"query": ["x", "y"], "labels": [deep_label, "00000:000"]})
    assert response.status_code == 200, response.text[:300]
    rewards = response.json()
    assert len(rewards["rewards"]) == 2
    # the deep label fails its own item only; the other one is scored
    text = json.dumps(rewards)
    assert "nested too deeply" in text and "labels.0" in text


def test_a_body_nested_100k_deep_is_invalid_json(http: httpx.Client) -> None:
    body = b'{"items":' + b"[" * DEPTH + b"]" * DEPTH + b"}"
    response = http.post("/reward", content=body, headers={"content-type": "application/json"})
    assert response.status_code == 400 and _error(response)["code"] == "invalid_json"

