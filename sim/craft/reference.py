"""Where CRAFT's reference data lies: one setting, read at run time, nothing copied into the repo."""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path

from sim.errors import SimError

# The folder holding CRAFT's dev set (scenes.jsonl, simulations.jsonl, questions.jsonl, upstream/).
REFERENCE_VARIABLE = "VAORA_CRAFT_REFERENCE"
_CHECKOUT = Path(__file__).resolve().parents[2]
DEFAULT_REFERENCE = _CHECKOUT.parent / "shared" / "reference" / "craft"


class CraftReferenceMissingError(SimError):
    """CRAFT's reference folder (or a file in it) is not where the setting says."""


def reference_dir() -> Path:
    """The reference folder: $VAORA_CRAFT_REFERENCE, else ../shared/reference/craft beside the checkout."""
    raw = os.environ.get(REFERENCE_VARIABLE)
    return Path(raw).expanduser() if raw else DEFAULT_REFERENCE


def reference_file(name: str, folder: Path | None = None) -> Path:
    """A file of the reference folder, with an error naming the setting when it is absent."""
    path = (folder if folder is not None else reference_dir()) / name
    if not path.is_file():
        raise CraftReferenceMissingError(
            f"CRAFT reference file {path} not found; set {REFERENCE_VARIABLE} to the folder holding {name}"
        )
    return path


def read_jsonl(path: Path) -> Iterator[dict]:
    """The JSON objects of a .jsonl file, one a line (blank lines skipped)."""
    with path.open(encoding="utf-8") as handle:
        for line in handle:
            if line.strip():
                yield json.loads(line)
