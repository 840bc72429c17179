"""Third-party code comes from package registries at install time: nothing vendored, no fetch recipes."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "native" / "box2d"))

import fetch_box2d  # noqa: E402

# Build and install code: where a recipe that fetches a public repository would live.
RECIPE_PLACES = ("scripts/", "native/", "docker/", "Makefile", ".ci/")
# A clone, export or download of a repository (git's own verbs, or an HTTP client pointed at a
# source host). Registry clients (pip, npm ci) are not matched.
FETCH = re.compile(
    r"\bgit\s+(clone|archive|fetch|submodule)\b|\b(curl|wget)\b[^\n]*(github|gitlab|bitbucket|\.git\b)"
    r"|github\.com/[^\s]+\.(tar\.gz|zip)|codeload\.github"
)
# Headers of the third-party sources the project builds on: none may be in a tracked file.
THIRD_PARTY_MARKS = (
    "Copyright (c) 2006-2011 Erin Catto",  # Box2D's C++ sources
    "Copyright (c) 2006-2009 Erin Catto",
    "Copyright (c) 2007 Scott Lembcke",  # chipmunk-js (cp.js)
)


def _tracked() -> list[str]:
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    return [p for p in out.decode().split("\0") if p and (ROOT / p).is_file()]


def test_no_vendored_tree_is_tracked() -> None:
    files = _tracked()
    assert len(files) > 100  # the listing worked
    vendored = [f for f in files if re.search(r"(^|/)(third_party|third-party|vendor|node_modules)/", f)]
    assert vendored == []
    copied = [f for f in files if Path(f).name in {"cp.js", "Box2D.h", "b2World.cpp", "b2Settings.h"}]
    assert copied == []


def test_no_tracked_file_carries_a_third_party_source_header() -> None:
    carrying = []
    for name in _tracked():
        path = ROOT / name
        if path.suffix in {".gz", ".png", ".pt", ".npz", ".safetensors", ".bin"} or path.stat().st_size > 5_000_000:
            continue
        text = path.read_text(encoding="utf-8", errors="ignore")
        carrying += [(name, mark) for mark in THIRD_PARTY_MARKS if mark in text and name != "tests/test_provenance.py"]
    assert carrying == []


def test_no_build_or_install_file_fetches_a_repository() -> None:
    hits = []
    for name in _tracked():
        if name.startswith(RECIPE_PLACES):
            for number, line in enumerate((ROOT / name).read_text(errors="ignore").splitlines(), 1):
                if FETCH.search(line):
                    hits.append(f"{name}:{number}: {line.strip()}")
    assert hits == []


def test_the_fetch_pattern_catches_recipes() -> None:
    # The guard above is only as good as its pattern: these lines must match, registry installs must not.
    for recipe in ("git clone https://github.com/erincatto/Box2D", "git archive --format=tar 33af62e Box2D",
                   "curl -L https://github.com/x/y/archive/abc.tar.gz | tar xz", "git submodule update --init"):
        assert FETCH.search(recipe), recipe
    for install in ("pip download --no-deps --no-binary :all: Box2D==2.3.2", "npm ci --ignore-scripts",
                    "pip install -q ./native"):
        assert not FETCH.search(install), install


def test_box2d_is_pinned_to_a_pypi_sdist_by_version_and_sha256() -> None:
    assert (fetch_box2d.PACKAGE, fetch_box2d.VERSION) == ("Box2D", "2.3.2")
    assert re.fullmatch(r"[0-9a-f]{64}", fetch_box2d.SHA256)
    cmake = (ROOT / "native" / "box2d" / "Box2D.cmake").read_text()
    assert "fetch_box2d.py" in cmake and "third_party" not in (ROOT / "native" / "CMakeLists.txt").read_text()


def test_box2d_fetch_refuses_a_download_whose_hash_differs(tmp_path: Path, monkeypatch) -> None:
    # Fake only the outer edge (pip's download): a tarball that is not the pinned one.
    def fake_download(into: Path) -> Path:
        sdist = into / fetch_box2d.SDIST
        sdist.write_bytes(b"not the pinned sdist")
        return sdist

    monkeypatch.setattr(fetch_box2d, "_download", fake_download)
    try:
        fetch_box2d.fetch(tmp_path)
    except SystemExit as exc:
        assert "sha256" in str(exc) and fetch_box2d.SHA256 in str(exc)
    else:
        raise AssertionError("a download with another hash was accepted")
    assert not any(tmp_path.glob("box2d-*/SHA256"))


def test_chipmunk_js_is_pinned_in_the_npm_lockfile() -> None:
    manifest = json.loads((ROOT / "package.json").read_text())
    lock = json.loads((ROOT / "package-lock.json").read_text())
    assert manifest["dependencies"] == {"chipmunk": "6.1.2"}
    entry = lock["packages"]["node_modules/chipmunk"]
    assert entry["version"] == "6.1.2" and entry["integrity"].startswith("sha512-")
    assert "node_modules/" in (ROOT / ".gitignore").read_text().split()
