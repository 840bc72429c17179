"""Every public name is exported once, sorted, and the adapters import nothing of the server."""

from __future__ import annotations

import ast
from pathlib import Path

import vaora_client
import vaora_client.errors
import vaora_client.models
import vaora_client.passk_feedback
import vaora_client.trl
import vaora_client.trl_multiturn
import vaora_client.verl

PACKAGE = Path(vaora_client.__file__).parent


def test_all_sorted_and_complete() -> None:
    for module in (
        vaora_client,
        vaora_client.errors,
        vaora_client.models,
        vaora_client.passk_feedback,
        vaora_client.trl,
        vaora_client.trl_multiturn,
        vaora_client.verl,
    ):
        names = module.__all__
        assert names == sorted(names), module.__name__
        for name in names:
            assert hasattr(module, name), f"{module.__name__}.{name}"
    public = {n for n in dir(vaora_client) if not n.startswith("_") and n[0].isupper()}
    modules = {"client", "errors", "models", "verl", "trl", "cli", "datasets", "score", "passk"}
    assert public - set(vaora_client.__all__) - modules == set()


def test_no_server_imports_in_client_sources() -> None:
    forbidden = {"sim", "service", "expert", "fastapi", "torch", "pymunk", "Box2D", "pydantic", "uvicorn"}
    for path in PACKAGE.glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                roots = {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                roots = {(node.module or "").split(".")[0]}
            else:
                continue
            assert not roots & forbidden, f"{path.name} imports {roots & forbidden}"


def test_modules_are_small() -> None:
    for path in PACKAGE.glob("*.py"):
        assert len(path.read_text().splitlines()) < 400, path.name
