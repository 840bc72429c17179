"""Which PHYRE engine labels the expert's data: an identity recorded in every cache and checked on every write.

Labels near a solution depend on the exact physics build (PHYRE is chaotic there), so a cache whose
shards came from two builds would train a model on a blend of two simulators without saying so. The
identity is the engine's name (`sim.phyre.rollout.ENGINE`), and for the native core its package
version and summary (which names the Box2D it is built on), the Box2D version it reports and a hash
of the compiled extension (a rebuild from other sources changes it). Caches refuse to mix identities, and no cache is built on the pybox2d fallback
unless that engine is asked for by name.
"""

from __future__ import annotations

import hashlib
from functools import cache
from importlib import metadata
from pathlib import Path

NATIVE_PACKAGE = "vaora-phyre-native"
DEFAULT_ENGINE = "native"


class EngineMismatch(ValueError):
    """A cache would mix data of two engines, or be built on an engine nobody asked for."""


@cache
def engine_identity() -> dict[str, str]:
    """Name and build of the engine `sim.phyre.rollout` runs now (JSON-friendly, stable within a build)."""
    from sim.phyre import rollout

    name = "native" if type(rollout.ENGINE).__name__ == "NativeEngine" else "pybox2d"
    if name == "pybox2d":
        return {"engine": name, "package": f"box2d {_version('box2d')}"}
    import phyre_native
    from phyre_native import _core

    return {"engine": name, "package": f"{NATIVE_PACKAGE} {_version(NATIVE_PACKAGE)}",
            "source": _summary(NATIVE_PACKAGE), "box2d": ".".join(str(v) for v in phyre_native.BOX2D_VERSION),
            "build": hashlib.sha256(Path(_core.__file__).read_bytes()).hexdigest()[:16]}


def _version(package: str) -> str:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return "unknown"


def _summary(package: str) -> str:
    try:
        return metadata.metadata(package)["Summary"] or ""
    except metadata.PackageNotFoundError:
        return ""


def engine_tag(identity: dict[str, str] | None = None) -> str:
    """One string for an identity (what shards store)."""
    return " | ".join(f"{k}={v}" for k, v in sorted((identity or engine_identity()).items()))


def require_engine(requested: str | None = None) -> dict[str, str]:
    """The current identity, if it is the engine asked for (default "native"); else `EngineMismatch`."""
    want = requested or DEFAULT_ENGINE
    identity = engine_identity()
    if identity["engine"] != want:
        hint = ("the native core is not installed (pip install ./native); "
                "pass --engine pybox2d to build on the fallback on purpose") if want == "native" else \
            "the native core is installed, and the cache is built on the engine `sim.phyre.rollout` runs"
        raise EngineMismatch(f"the simulator runs engine {identity['engine']!r}, not {want!r}: {hint}")
    return identity


def check_same(recorded: dict[str, str] | str | None, where: str) -> None:
    """Refuse data recorded by another engine build than the one running now (None: nothing recorded)."""
    if recorded is None:
        return
    tag = recorded if isinstance(recorded, str) else engine_tag(recorded)
    if tag != engine_tag():
        raise EngineMismatch(f"{where} was simulated by [{tag}], the simulator now is [{engine_tag()}]; "
                             "use another cache folder (or re-simulate it) instead of mixing engines")
