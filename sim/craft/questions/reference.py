"""CRAFT's template, synonym and metadata files, read at run time from the reference folder.

CRAFT's question files (MIT, GitHub hucvl/craft at commit 85c50b2, `question_generation/svqa/`) are
not copied into this repository: the folder is `sim.craft.reference.reference_dir()`
(`VAORA_CRAFT_REFERENCE`, `docs/craft.md`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from sim.craft.reference import (
    REFERENCE_VARIABLE,
    CraftReferenceMissingError,
    reference_dir,
    reference_file,
)

# CRAFT's category files, in the order `template_id`s are numbered (hucvl/craft 85c50b2,
# question_generation/svqa/SVQA_1.0_templates/<category>.json).
CATEGORIES = ("descriptive", "counterfactual", "enable", "cause", "prevent")
_SVQA = Path("upstream") / "question_generation" / "svqa"


def _json(relative: Path, folder: Path | None) -> Any:
    return json.loads(reference_file(str(relative), folder).read_text(encoding="utf-8"))


@dataclass(frozen=True, slots=True)
class QuestionFiles:
    """CRAFT's question-generation data: templates per category, synonyms, function metadata."""

    templates: dict[str, tuple[dict, ...]]  # category -> templates, index = template_id's number
    synonyms: dict[str, tuple[str, ...]]
    metadata: dict

    def template(self, template_id: str) -> dict:
        """The template of an id like `enable_3`."""
        category, _, index = template_id.rpartition("_")
        return self.templates[category][int(index)]


@cache
def _load(folder: Path) -> QuestionFiles:
    templates = {
        c: tuple(_json(_SVQA / "SVQA_1.0_templates" / f"{c}.json", folder)) for c in CATEGORIES
    }
    synonyms = {k: tuple(v) for k, v in _json(_SVQA / "synonyms.json", folder).items()}
    return QuestionFiles(templates, synonyms, _json(_SVQA / "metadata.json", folder))


def question_files(folder: Path | None = None) -> QuestionFiles:
    """The templates, synonyms and metadata of a reference folder (default: the setting's), cached."""
    return _load((folder or reference_dir()).resolve())


def read_jsonl(relative: str, folder: Path | None = None) -> list[dict]:
    """Every line of a JSONL file in the reference folder."""
    with reference_file(relative, folder).open(encoding="utf-8") as f:
        return [json.loads(line) for line in f if line.strip()]


__all__ = ["CATEGORIES", "REFERENCE_VARIABLE", "CraftReferenceMissingError", "QuestionFiles", "question_files",
           "read_jsonl", "reference_dir"]
