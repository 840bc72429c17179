"""The appendix CRAFT VQA prompt with the question filled in (byte-identical otherwise)."""

from __future__ import annotations

from functools import cache
from importlib import resources

PLACEHOLDER = "<QUESTION_TEXT>"  # paper, Appendix "CraftVQA" prompt: `Question: <QUESTION_TEXT>`
MAX_QUESTION_CHARS = 1000  # CRAFT's longest template text is ~130 characters; bound what we embed


class QuestionTextError(ValueError):
    """The question text cannot be put in the prompt (empty, too long, or several lines)."""


@cache
def template() -> str:
    """The appendix prompt as printed, `<image>` and `<QUESTION_TEXT>` included."""
    return (resources.files("sim") / "data" / "craft" / "prompt.txt").read_text(encoding="utf-8")


def prompt_text(question: str) -> str:
    """The prompt for one question; `<image>` marks where the initial scene image goes."""
    q = question.strip()
    if not q or len(q) > MAX_QUESTION_CHARS or "\n" in q:
        raise QuestionTextError(
            f"question: one line of 1..{MAX_QUESTION_CHARS} characters expected, got {len(q)} characters"
        )
    return template().replace(PLACEHOLDER, q)
