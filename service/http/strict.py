"""Strict reading of request bodies: unknown fields named with the closest known one, batch defaults.

pydantic refuses unknown fields too (`extra="forbid"`), but it reports every one of them (a body with a
million keys makes a million errors) and suggests nothing. `unknown_field` walks the body against the
model first and stops at the first unknown name.
"""

from __future__ import annotations

import difflib
import types
import typing
from typing import Any, TypeVar

from pydantic import BaseModel, TypeAdapter, ValidationError

from service.errors import ItemError, from_validation_errors, item_error

M = TypeVar("M", bound=BaseModel)
# Fields a batch may carry beside `items`, applied to every item that does not set its own.
BATCH_DEFAULTS = ("expert", "expert_split", "reward", "action_space")
SUGGEST_CUTOFF = 0.6  # difflib ratio below which no suggestion is made


def field_path(prefix: tuple[Any, ...], *parts: Any) -> str:
    """`items.3.expert_split` from its parts."""
    return ".".join(str(p) for p in (*prefix, *parts)) or "body"


def unknown_field(model: type[BaseModel], obj: Any, prefix: tuple[Any, ...] = ()) -> ItemError | None:
    """The first field of `obj` (recursively) that `model` does not know, as an ItemError, or None."""
    if not isinstance(obj, dict):
        return None
    known = model.model_fields
    for key, value in obj.items():
        if key not in known:
            return unknown_error(str(key), tuple(known), prefix)
        sub, many = _submodel(known[key].annotation)
        if sub is None:
            continue
        if many and isinstance(value, list):
            limit = _max_length(known[key]) or len(value)
            for i, entry in enumerate(value[: limit + 1]):
                error = unknown_field(sub, entry, (*prefix, key, i))
                if error is not None:
                    return error
        elif not many:
            error = unknown_field(sub, value, (*prefix, key))
            if error is not None:
                return error
    return None


def unknown_error(key: str, known: tuple[str, ...], prefix: tuple[Any, ...]) -> ItemError:
    """`field: unknown field; did you mean ...?` (or the list of known fields)."""
    where = field_path(prefix, key[:64])
    close = difflib.get_close_matches(key, known, n=1, cutoff=SUGGEST_CUTOFF)
    hint = f"did you mean {close[0]!r}?" if close else f"known: {', '.join(known)}"
    return item_error("unknown_field", where, f"{where}: unknown field; {hint}")


def validate(model: type[M], obj: Any, prefix: tuple[Any, ...] = ()) -> M | ItemError:
    """`obj` as a `model` (strict), or the ItemError naming the first bad field under `prefix`."""
    error = unknown_field(model, obj, prefix)
    if error is not None:
        return error
    try:
        return model.model_validate(obj)
    except ValidationError as exc:
        return from_validation_errors(exc.errors(include_url=False, include_context=False), prefix)


def batch_items(body: dict[str, Any], model: type[BaseModel]) -> list[Any] | ItemError:
    """The items of `{"items": [...], <defaults>}`, each dict item given the batch's defaults it lacks.

    Only `BATCH_DEFAULTS` that `model` has may stand beside `items`; anything else is an unknown field.
    """
    allowed = tuple(name for name in BATCH_DEFAULTS if name in model.model_fields)
    defaults = {}
    for key, value in body.items():
        if key == "items":
            continue
        if key not in allowed:
            return unknown_error(str(key), ("items", *allowed), ())
        error = _check_default(model, key, value)
        if error is not None:
            return error
        defaults[key] = value
    raw = body["items"]
    if not isinstance(raw, list):
        return item_error("invalid", "items", "items: must be a list of objects")
    if not defaults:
        return raw
    return [{**defaults, **item} if isinstance(item, dict) else item for item in raw]


def _check_default(model: type[BaseModel], key: str, value: Any) -> ItemError | None:
    try:
        _adapter(model, key).validate_python(value, strict=True)
    except ValidationError as exc:
        return from_validation_errors(exc.errors(include_url=False, include_context=False), (key,))
    return None


_ADAPTERS: dict[tuple[type[BaseModel], str], TypeAdapter] = {}


def _adapter(model: type[BaseModel], key: str) -> TypeAdapter:
    if (model, key) not in _ADAPTERS:
        info = model.model_fields[key]
        kind = typing.Annotated[info.annotation, *info.metadata] if info.metadata else info.annotation
        _ADAPTERS[(model, key)] = TypeAdapter(kind)
    return _ADAPTERS[(model, key)]


def _submodel(annotation: Any) -> tuple[type[BaseModel] | None, bool]:
    """The model inside `X`, `X | None`, `list[X]` or `Annotated[...]`, and whether it is a list."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation, False
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin is typing.Annotated:
        return _submodel(args[0])
    if origin is list and args:
        sub, _ = _submodel(args[0])
        return sub, sub is not None
    if origin in (typing.Union, types.UnionType):
        for arg in args:
            sub, many = _submodel(arg)
            if sub is not None:
                return sub, many
    return None, False


def _max_length(info: Any) -> int | None:
    for meta in info.metadata:
        if getattr(meta, "max_length", None) is not None:
            return int(meta.max_length)
    args = typing.get_args(info.annotation)
    for arg in args:
        for meta in getattr(arg, "__metadata__", ()):
            if getattr(meta, "max_length", None) is not None:
                return int(meta.max_length)
    return None
