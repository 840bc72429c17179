"""The tiny byte-level tokenizer and one-layer GPT-2 that the trainer tests build in place (no download)."""

from __future__ import annotations

from typing import Any


def byte_tokenizer(chat_template: str | None = None) -> Any:
    """A byte-level BPE tokenizer without merges (each byte one token) and `<eos>` as end and padding."""
    from tokenizers import Tokenizer, decoders, models, pre_tokenizers
    from transformers import PreTrainedTokenizerFast

    alphabet = sorted(pre_tokenizers.ByteLevel.alphabet())
    vocab = {ch: i for i, ch in enumerate(alphabet)} | {"<eos>": len(alphabet)}
    tok = Tokenizer(models.BPE(vocab=vocab, merges=[]))
    tok.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False)
    tok.decoder = decoders.ByteLevel()
    tokenizer = PreTrainedTokenizerFast(tokenizer_object=tok, eos_token="<eos>", pad_token="<eos>")
    if chat_template is not None:
        tokenizer.chat_template = chat_template
    return tokenizer


def tiny_gpt2_config(tokenizer: Any, n_positions: int = 64, **extra: Any) -> Any:
    """A one-layer GPT-2 configuration over `tokenizer`'s vocabulary (16-wide, two heads)."""
    from transformers import GPT2Config

    eos = tokenizer.eos_token_id
    return GPT2Config(vocab_size=len(tokenizer), n_positions=n_positions, n_embd=16, n_layer=1, n_head=2,
                      eos_token_id=eos, pad_token_id=eos, **extra)
