"""Where CRAFT's reference folder is, and its template, synonym and metadata files, read at run time.

CRAFT's question files (MIT, GitHub hucvl/craft at commit 85c50b2, `question_generation/svqa/`) are
not copied into this repository: a setting names the folder that holds them (`docs/craft.md`).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

# The setting that names the CRAFT reference folder: it holds scenes.jsonl, simulations.jsonl,
# questions.jsonl and upstream/question_generation/ (CRAFT's own data files).
REFERENCE_VARIABLE = "VAORA_CRAFT_REFERENCE"
# The default, relative to the checkout root (the folder above sim/).
DEFAULT_REFERENCE = Path("..") / "shared" / "reference" / "craft"
# CRAFT's category files, in the order `template_id`s are numbered (hucvl/craft 85c50b2,
# question_generation/svqa/SVQA_1.0_templates/<category>.json).
CATEGORIES = ("descriptive", "counterfactual", "enable", "cause", "prevent")
_SVQA = Path("upstream") / "question_generation" / "svqa"


class ReferenceMissingError(FileNotFoundError):
    """The CRAFT reference folder (or a file in it) is not where the setting says."""


def reference_dir() -> Path:
    """The CRAFT reference folder: `$VAORA_CRAFT_REFERENCE`, else `../shared/reference/craft` from the checkout."""
    value = os.environ.get(REFERENCE_VARIABLE)
    if value:
        return Path(value)
    return (Path(__file__).resolve().parents[3] / DEFAULT_REFERENCE).resolve()


def reference_file(relative: str | Path, folder: Path | None = None) -> Path:
    """A file in the reference folder, or a `ReferenceMissingError` naming the setting."""
    path = (folder or reference_dir()) / relative
    if not path.exists():
        raise ReferenceMissingError(
            f"{path} not found: set {REFERENCE_VARIABLE} to the CRAFT reference folder (docs/craft.md)"
        )
    return path


def _json(relative: Path, folder: Path | None) -> Any:
    return json.loads(reference_file(relative, folder).read_text(encoding="utf-8"))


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
