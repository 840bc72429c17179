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



def _exchange(server: Server, request: bytes, chunk: bytes = b"", repeat: int = 0) -> bytes:
    """Send `request`, then `chunk` `repeat` times (stopping once the server closes); all it answered."""
    port = int(server.url.rsplit(":", 1)[1])
    with socket.create_connection(("127.0.0.1", port), timeout=30) as sock:
        sock.sendall(request)
        try:
            for _ in range(repeat):
                sock.sendall(chunk)
        except OSError:  # the server closed the connection: what it answered is read below
            pass
        answer = b""
        try:
            while data := sock.recv(65536):
                answer += data
        except OSError:
            pass
    return answer


def _json_of(answer: bytes) -> dict:
    head, _, body = answer.partition(b"\r\n\r\n")
    assert b"content-type: application/json" in head.lower(), head
    return json.loads(body)["error"]


def test_headers_past_the_bound_get_431_and_a_closed_connection(server: Server) -> None:
    # 1 MB of one header, in 64 KB chunks: refused once 64 KiB (the default bound) have arrived
    answer = _exchange(server, b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Big: ", b"a" * 65536, 16)
    assert answer.startswith(b"HTTP/1.1 431 "), answer[:200]
    error = _json_of(answer)
    assert error["code"] == "header_too_large" and "VAORA_MAX_HEADER_BYTES" in error["message"]


def test_headers_under_the_bound_are_served(http: httpx.Client) -> None:
    response = http.get("/healthz", headers={"x-filler": "a" * 60_000})  # under 64 KiB with the rest
    assert response.status_code == 200 and response.json() == {"status": "ok"}


def test_a_malformed_request_line_gets_a_json_400(server: Server) -> None:
    answer = _exchange(server, b"GET /healthz HTTP/9.9 garbage\r\n\r\n")
    assert answer.startswith(b"HTTP/1.1 400 "), answer[:200]
    assert _json_of(answer)["code"] == "invalid_http"


def test_two_host_or_request_id_headers_are_refused(server: Server) -> None:
    twice = (b"Host: 127.0.0.1\r\nHost: evil.example\r\n",
             b"Host: 127.0.0.1\r\nX-Request-ID: a\r\nX-Request-ID: b\r\n")
    for extra in twice:
        answer = _exchange(server, b"GET /healthz HTTP/1.1\r\n" + extra + b"Connection: close\r\n\r\n")
        assert answer.startswith(b"HTTP/1.1 400 "), answer[:200]
        assert _json_of(answer)["code"] == "duplicate_header"


def test_a_405_names_the_allowed_methods(http: httpx.Client) -> None:
    response = http.delete("/simulate")
    assert response.status_code == 405
    assert response.headers["allow"] == "POST"
    error = _error(response)
    assert error["code"] == "method_not_allowed" and "POST" in error["message"]


def test_head_answers_like_get_on_the_health_routes(http: httpx.Client) -> None:
    for path in ("/healthz", "/readyz"):
        got, head = http.get(path), http.head(path)
        assert head.status_code == got.status_code and head.content == b""
        assert head.headers["content-type"] == got.headers["content-type"]


def test_a_monte_carlo_batch_over_the_rollout_budget_is_refused_before_queueing(http: httpx.Client) -> None:
    # 500 items x (1 + VAORA_MC_K=16) = 8,500 rollouts > the default 8,192 per request
    items = [{"task_id": "00000:000", "completion": f"<action>[{i % 200 + 20}, {60 + i // 200 * 40}, 10]"
              "</action>", "expert": "mc"} for i in range(500)]  # 500 distinct items
    response = http.post("/reward", json={"items": items})
    assert response.status_code == 413, response.text[:300]
    error = _error(response)
    assert error["code"] == "limit_exceeded" and "VAORA_MAX_ROLLOUTS_PER_REQUEST" in error["message"]
    assert "8500" in error["message"]
    # the same items with the simulator's expert are 1,000 rollouts: served
    cheap = http.post("/reward", json={"items": [{**item, "expert": "sim"} for item in items]})
    assert cheap.status_code == 200 and len(cheap.json()["results"]) == 500


def test_a_feedback_episode_over_the_rollout_budget_is_refused(http: httpx.Client) -> None:
    episodes = [{"task_id": "00000:000", "expert": "hybrid",  # 16 x (1 + 4) = 80 rollouts each
                 "attempts": [{"completion": f"<action>[{20 + 10 * i}, {20 + e}, 10]</action>"}
                              for i in range(16)]}
                for e in range(120)]  # 120 distinct episodes: 9,600 rollouts
    response = http.post("/feedback", json={"items": episodes})
    assert response.status_code == 413, response.text[:300]
    assert "VAORA_MAX_ROLLOUTS_PER_REQUEST" in _error(response)["message"]


def test_identical_items_share_one_result_and_one_price(http: httpx.Client) -> None:
    # 600 copies of one MC item: 600 x 17 rollouts if each paid its own, 17 when they share one run
    item = {"task_id": "00000:000", "completion": "<action>[80, 120, 12]</action>", "expert": "mc"}
    other = {**item, "completion": "<action>[30, 40, 9]</action>"}
    response = http.post("/reward", json={"items": [item] * 300 + [other] + [item] * 300})
    assert response.status_code == 200, response.text[:300]
    results = response.json()["results"]
    assert len(results) == 601 and all("error" not in r for r in results)
    assert all(r == results[0] for r in results[:300] + results[301:])  # fanned out in order
    alone = http.post("/reward", json=other).json()
    assert results[300]["score"] == alone["score"]
