"""Positional constructors of frozen slotted dataclasses, for the loops that build one per answer line."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")


def maker(cls: type[T]) -> Callable[..., T]:
    """A constructor of the frozen slotted dataclass `cls` that takes every field positionally, in order.

    A frozen dataclass's own `__init__` stores each field through `object.__setattr__` (the class's
    `__setattr__` refuses), a generic call that looks the name up every time; this one stores them
    through the slots' descriptors, about half the cost, and builds the same object (equal, hashable,
    frozen). One completion's breakdown holds ~25 such objects, a tenth of the time it takes to
    score. The function is generated once per class, as `dataclasses` generates `__init__`.

    Raises:
        TypeError: `cls` is not a slotted dataclass, it has a `__post_init__` this would skip, or a
            field is named `self`, `new`, `cls` or `set_*`.
    """
    if not dataclasses.is_dataclass(cls) or "__slots__" not in cls.__dict__ or hasattr(cls, "__post_init__"):
        raise TypeError(f"{cls.__name__} is not a slotted dataclass without __post_init__")
    names = [f.name for f in dataclasses.fields(cls)]
    if {"self", "new", "cls"} & set(names) or any(name.startswith("set_") for name in names):
        raise TypeError(f"{cls.__name__} has a field named like the generated code's own names")
    scope: dict[str, Any] = {"new": object.__new__, "cls": cls}
    scope.update({f"set_{name}": cls.__dict__[name].__set__ for name in names})
    source = "\n".join([f"def make({', '.join(names)}):", "    self = new(cls)",
                        *(f"    set_{name}(self, {name})" for name in names), "    return self"])
    exec(source, scope)  # noqa: S102 - our own field names only
    make = scope["make"]
    make.__qualname__ = make.__name__ = f"make_{cls.__name__}"
    make.__doc__ = f"{cls.__name__}({', '.join(names)}), built through the slots."
    return make  # type: ignore[no-any-return]
