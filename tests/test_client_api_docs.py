"""docs/api.md against the code: its settings table is `Settings` (names and defaults), and no curl in the
docs needs curl 7.82 (`--json`; Ubuntu 22.04 ships 7.81)."""

from __future__ import annotations

import os
import re
from pathlib import Path

from service.settings import Settings

ROOT = Path(__file__).resolve().parents[1]
ROW = re.compile(r"^\| `VAORA_([A-Z0-9_]+)`(?: / `(--[a-z0-9-]+)`)? \| ([^|]+) \|", re.MULTILINE)
FACTORY_DEFAULTS = {"workers": "cores"}  # defaults computed where the server starts, said in words


def _documented() -> dict[str, str]:
    text = (ROOT / "docs" / "api.md").read_text()
    section = text[text.index("## Settings\n"):]
    section = section[: section.index("\n## ", 1)]
    return {name.lower(): (flag, cell.strip().strip("`")) for name, flag, cell in ROW.findall(section)}


def _shown(value: object) -> str:
    """A default as the table writes it: JSON-ish words for booleans and the empty string, a path relative
    to the checkout (never a machine's absolute path)."""
    if isinstance(value, Path):
        return os.path.relpath(value, ROOT)
    if isinstance(value, bool):
        return "true" if value else "false"
    if value == "":
        return "empty"
    return str(value)


def test_the_settings_table_is_settings() -> None:
    documented = _documented()
    fields = Settings.model_fields
    assert set(documented) == set(fields), (
        f"missing from docs/api.md: {sorted(set(fields) - set(documented))}; "
        f"not settings: {sorted(set(documented) - set(fields))}"
    )
    from service.commands.main import build_parser

    serve = next(a for a in build_parser()._subparsers._group_actions[0].choices.values() if a.prog.endswith("serve"))
    flags = {option for action in serve._actions for option in action.option_strings}
    for name, info in fields.items():
        flag, default = documented[name]
        want = FACTORY_DEFAULTS.get(name) if info.default_factory else _shown(info.default)
        assert default == want, f"VAORA_{name.upper()}: docs say {default!r}, Settings {want!r}"
        assert (flag in flags) if flag else (f"--{name.replace('_', '-')}" not in flags), name  # as `vaora serve`


def test_no_doc_curl_needs_curl_7_82() -> None:
    docs = [ROOT / "README.md", ROOT / "clients" / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    for path in docs:
        for number, line in enumerate(path.read_text().splitlines(), start=1):
            if "curl " in line:
                assert "--json" not in line, f"{path.name}:{number}: use -H 'Content-Type: application/json' -d"


def test_the_client_and_the_service_refuse_a_resume_in_the_same_words(tmp_path: Path) -> None:
    """`vaora-client score` and `vaora reward` share the sidecar format and its words (two packages: the
    client installs without the server)."""
    import pytest
    from service.commands import resume as service_resume
    from vaora_client import resume as client_resume

    source = tmp_path / "in.jsonl"
    source.write_text('{"task_id": "00006:166", "completion": "x"}\n')
    old = client_resume.RunRecord("vaora reward", source, {"expert": "sim"}).to_json()
    assert old == service_resume.run_record("vaora reward", source, {"expert": "sim"})  # one format
    source.write_text('{"task_id": "00006:167", "completion": "x"}\n')
    new = service_resume.run_record("vaora reward", source, {"expert": "none"})
    words = client_resume.differences(old, new)
    assert words == service_resume.differences(old, new) and len(words) == 2
    assert words[1] == "expert: it was made with 'sim', this run has 'none'"
    output = tmp_path / "out.jsonl"
    output.write_text('{"a": 1}\n')
    messages = []
    for module in (client_resume, service_resume):
        with pytest.raises(ValueError) as refused:
            module.check_flags(output, resume=False, overwrite=False)
        messages.append(str(refused.value))
    assert messages[0] == messages[1] and "--resume" in messages[0] and "--overwrite" in messages[0]
