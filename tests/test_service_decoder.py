"""Large bodies are decoded in a helper process (not on the event loop); a dead helper is replaced."""

from __future__ import annotations

import asyncio
import json

import pytest

import service.http.decoder as decoder_module
from service.http.decoder import INLINE_BODY_BYTES, Decoder
from service.http.edge.types import Decoded
from service.http.limits import Limits
from service.settings import Settings

ITEM = {"task_id": "00000:000", "completion": "<action>[80, 120, 12]</action>" + " " * 400, "expert": "none"}


def _body(n_bytes: int) -> bytes:
    items = [ITEM] * (n_bytes // len(json.dumps(ITEM)) + 1)
    return json.dumps({"items": items}).encode()


def test_large_bodies_go_to_the_helper_and_small_ones_stay(monkeypatch: pytest.MonkeyPatch) -> None:
    limits = Limits.of(Settings())
    inline = decoder_module.decode("reward", _body(2 * INLINE_BODY_BYTES), limits)

    def not_here(*_: object) -> None:
        raise AssertionError("decoded in the server process")

    monkeypatch.setattr(decoder_module, "decode", not_here)  # the spawned helper has its own, real one

    async def run() -> Decoded:
        decoder = Decoder(limits, processes=1)
        decoder.start()
        try:
            big = await decoder.decode("reward", _body(2 * INLINE_BODY_BYTES))
            with pytest.raises(AssertionError):
                await decoder.decode("reward", _body(1000))  # small: inline
            process, _ = decoder._helpers[0]
            process.kill()  # a dead helper: the next large body still decodes, and a new helper starts
            process.join()
            monkeypatch.setattr(decoder_module, "decode", lambda *args: inline)
            again = await decoder.decode("reward", _body(2 * INLINE_BODY_BYTES))
            assert again == inline and decoder._helpers and decoder._helpers[0][0].is_alive()
            return big
        finally:
            decoder.close()

    big = asyncio.run(run())
    assert isinstance(big, Decoded) and big.batch and len(big.entries) == len(inline.entries)
    assert big.entries[0] == inline.entries[0]
