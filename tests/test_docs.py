"""Docs are tests: every Python and shell snippet of the README and the docs runs, in order, against the
real `vaora serve` this test session starts (conftest's `server`).

sybil (https://sybil.readthedocs.io) cuts each Markdown file into its fenced blocks. A file's blocks run
in order and share one namespace and one scratch folder, as a reader would run them top to bottom:
`python` blocks are executed, `bash`/`sh`/`shell` blocks run under `bash -euo pipefail` with the client's
and the service's commands on PATH and `curl` failing on any HTTP error status, `yaml` blocks must
parse. The one placeholder is the server address: `127.0.0.1:8000`, `localhost:8000` and
`reward-host:8000` become the test server's. The scratch folder sees the checkout's `tests/` (a link),
so a snippet reads the repository's own example data by the path a reader in the checkout types. A block that cannot run here (a trainer launch, Docker,
`make serve`) carries `<!-- skip: next "why" -->` just above it; the trainer configs among those are
loaded by verl's and TRL's own config classes in tests/test_client_integrations.py. A `text` block that a
paragraph of only "prints" introduces is what the `python` block before it prints: its lines must be the
first lines that block wrote to stdout.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import signal
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

sybil = pytest.importorskip("sybil", reason="the docs runner is in the dev extras: pip install -e '.[dev]'")
from sybil import Document, Example, Region, Sybil
from sybil.parsers.markdown import CodeBlockParser, SkipParser

ROOT = Path(__file__).resolve().parents[1]
DOCS = [
    ROOT / "README.md",
    ROOT / "clients" / "README.md",
    *sorted((ROOT / "docs").glob("*.md")),
    ROOT / "expert" / "README.md",
]
SHELL_TIMEOUT_S = 120  # a `vaora-client dataset` of a few tasks, or a few curl calls, on a busy machine
ADDRESS = re.compile(r"(?:reward-host|localhost|127\.0\.0\.1):8000")
# Prepended to every shell block: curl exits non-zero on an HTTP error (a 404 or 422 is a broken snippet).
SHELL_PRELUDE = 'curl() { command curl --fail-with-body --silent --show-error "$@"; }\n'
# A `text` block right after a paragraph that is only "prints": the output the block before it shows.
PRINTS = re.compile(r"\n\nprints\n\n```text\n(.*?)```", re.S)


@dataclass
class Context:
    """Where a document's blocks run: the server's address and the document's scratch folder."""

    url: str
    workdir: Path

    def localize(self, source: str) -> str:
        """The block with the documented server address replaced by the test server's."""
        return ADDRESS.sub(self.url.removeprefix("http://"), source)

    def environ(self) -> dict[str, str]:
        """The environment of a shell block: the venv's commands first, `VAORA_URL` set."""
        path = f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"
        return {**os.environ, "PATH": path, "VAORA_URL": self.url, "PYTHONPATH": str(ROOT)}


@contextlib.contextmanager
def _inside(ctx: Context) -> Iterator[None]:
    old_cwd, old_url = Path.cwd(), os.environ.get("VAORA_URL")
    os.chdir(ctx.workdir)
    os.environ["VAORA_URL"] = ctx.url
    try:
        yield
    finally:
        os.chdir(old_cwd)
        if old_url is None:
            os.environ.pop("VAORA_URL", None)
        else:
            os.environ["VAORA_URL"] = old_url


def _python(example: Example) -> None:
    ctx: Context = example.namespace["__docs__"]
    # Blank lines first, so a traceback names the line of the Markdown file.
    source = "\n" * (example.line) + ctx.localize(example.parsed)
    code = compile(source, str(example.path), "exec")
    out = io.StringIO()
    with _inside(ctx), contextlib.redirect_stdout(_Tee(out, sys.stdout)):
        exec(code, example.namespace)
    example.namespace["__printed__"] = out.getvalue()


class _Tee(io.TextIOBase):
    """Writes to both streams: a snippet's output is kept for a `prints` block and still shown."""

    def __init__(self, *streams: io.TextIOBase) -> None:
        self.streams = streams

    def write(self, text: str) -> int:
        for stream in self.streams:
            stream.write(text)
        return len(text)


def _printed(example: Example) -> None:
    """The `prints` block's lines are the first lines the previous `python` block printed."""
    shown = example.parsed.rstrip("\n").splitlines()
    printed = example.namespace.pop("__printed__", "").rstrip("\n").splitlines()
    assert printed[: len(shown)] == shown, (
        f"{example.path}:{example.line}: the document shows\n" + "\n".join(shown) + "\nbut the block before it "
        "printed\n" + "\n".join(printed))


def _prints_blocks(document: Document) -> Iterator[Region]:
    """A Region for each `prints` text block (other text blocks are prose, not checked)."""
    for m in PRINTS.finditer(document.text):
        yield Region(m.start(1), m.end(), m.group(1), _printed)


def _shell(example: Example) -> None:
    ctx: Context = example.namespace["__docs__"]
    script = SHELL_PRELUDE + ctx.localize(example.parsed)
    # Its own process group, so a block that overruns is ended with everything it started.
    process = subprocess.Popen(
        ["bash", "-euo", "pipefail", "-c", script],
        cwd=ctx.workdir,
        env=ctx.environ(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        stdout, stderr = process.communicate(timeout=SHELL_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.communicate()
        raise AssertionError(
            f"{example.path}:{example.line}: still running after {SHELL_TIMEOUT_S} s (a long job? mark it "
            '`<!-- skip: next "why" -->`)'
        ) from None
    if process.returncode != 0:
        raise AssertionError(
            f"{example.path}:{example.line}: exit {process.returncode}\n--- stdout\n{stdout[-3000:]}\n"
            f"--- stderr\n{stderr[-3000:]}"
        )


def _yaml(example: Example) -> None:
    import yaml

    yaml.safe_load(example.parsed)


PARSER = Sybil(
    parsers=[
        SkipParser(),
        CodeBlockParser("python", _python),
        CodeBlockParser("yaml", _yaml),
        _prints_blocks,
        *(CodeBlockParser(language, _shell) for language in ("bash", "sh", "shell")),
    ]
)
DOCUMENTS = {path: PARSER.parse(path) for path in DOCS if path.exists()}
EXAMPLES = [(path, example) for path, document in DOCUMENTS.items() for example in document.examples()]


@pytest.fixture(scope="module")
def contexts(server, tmp_path_factory: pytest.TempPathFactory) -> dict[Path, Context]:
    """One scratch folder per document, all on the session's server."""
    out = {}
    for path, document in DOCUMENTS.items():
        ctx = Context(server.url, tmp_path_factory.mktemp(path.stem.lower()))
        (ctx.workdir / "tests").symlink_to(ROOT / "tests", target_is_directory=True)
        document.namespace["__docs__"] = ctx
        out[path] = ctx
    return out


def test_every_doc_has_runnable_snippets() -> None:
    """The runner sees each file (a renamed doc or a broken fence would silently drop its tests)."""
    assert set(DOCUMENTS) == {p for p in DOCS if p.exists()} and len(DOCUMENTS) >= 5
    runnable = {path for path, example in EXAMPLES if example.region.evaluator is not None}
    assert {ROOT / "README.md", ROOT / "clients" / "README.md"} <= runnable


@pytest.mark.parametrize(
    "path,example", EXAMPLES, ids=[f"{p.relative_to(ROOT)}:{e.line}" for p, e in EXAMPLES]
)
def test_snippet(contexts: dict[Path, Context], path: Path, example: Example) -> None:
    assert contexts[path].url
    example.evaluate()
