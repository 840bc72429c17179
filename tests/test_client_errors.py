"""The error tree: one root, request context on every error, pickle round-trips."""

from __future__ import annotations

import pickle

import pytest
import vaora_client as vc
from vaora_client.errors import RequestContext

CONTEXT = RequestContext("POST", "http://h/reward", "abc", attempts=3, elapsed=1.25)


@pytest.mark.parametrize(
    "error",
    [
        vc.ConnectError("refused", context=CONTEXT),
        vc.TimeoutError("slow", context=CONTEXT),
        vc.ServerError("boom", status_code=503, code="overloaded", context=CONTEXT),
        vc.RateLimitedError("busy", status_code=429, retry_after=2.0, context=CONTEXT),
        vc.BadRequestError("bad", status_code=422, field="items.0.task_id", context=CONTEXT),
        vc.ItemError(
            "unknown task", index=4, code="unknown_task", field="task_id", item_id="abc:4", context=CONTEXT
        ),
        vc.DecodingError("shape", context=CONTEXT),
    ],
)
def test_every_error_is_a_vaora_error_with_context_and_pickles(error: vc.VaoraError) -> None:
    assert isinstance(error, vc.VaoraError) and error.context == CONTEXT
    clone = pickle.loads(pickle.dumps(error))
    assert type(clone) is type(error) and clone.__dict__ == error.__dict__ and str(clone) == str(error)


def test_tree() -> None:
    assert issubclass(vc.ConnectError, vc.TransportError) and issubclass(vc.TimeoutError, vc.TransportError)
    for cls in (
        vc.BadRequestError,
        vc.NotFoundError,
        vc.PayloadTooLargeError,
        vc.RateLimitedError,
        vc.ServerError,
    ):
        assert issubclass(cls, vc.HTTPStatusError)
    assert not issubclass(vc.TimeoutError, TimeoutError)  # ours, not the builtin


def test_messages_name_the_request() -> None:
    text = str(vc.ServerError("pool full", status_code=503, context=CONTEXT))
    assert (
        "pool full" in text
        and "POST http://h/reward" in text
        and "request abc" in text
        and "3 attempts" in text
    )
    assert "item 4 [unknown_task] (field task_id)" in str(
        vc.ItemError("x", index=4, code="unknown_task", field="task_id", item_id="abc:4")
    )
