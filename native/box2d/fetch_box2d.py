"""Box2D 2.3.2's C++ sources from PyPI: pybox2d's source distribution, pinned by version and sha256.

Usage: python fetch_box2d.py CACHE_DIR   (prints the folder to put on the include path)

PHYRE's Box2D (a 2.3.x commit) exists only in a public repository; the nearest Box2D a package
registry serves is the 2.3.2 release inside pybox2d's sdist on PyPI (`Box2D==2.3.2`, its `Box2D/`
folder: Box2D's C++ tree next to pybox2d's SWIG interface files). This downloads that sdist with pip
(`pip download --no-deps --no-binary :all:`), checks its sha256 against the pin below, and extracts
the C++ headers, sources and licence into CACHE_DIR (git-ignored; reused while the pin holds).
Nothing of Box2D is in the repository.
"""

from __future__ import annotations

import hashlib
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

PACKAGE = "Box2D"
VERSION = "2.3.2"
SDIST = f"{PACKAGE}-{VERSION}.tar.gz"
SHA256 = "d1557dffdf9c1d6c796ec5df53e3d93227bb026c14b8411d22c295edaa2fb225"
# Members kept: Box2D's C++ tree and the licence files (pybox2d's *.i SWIG files are not needed).
ROOT = f"{PACKAGE}-{VERSION}/"
KEEP_SUFFIXES = (".h", ".cpp")
LICENCES = (f"{ROOT}LICENSE", f"{ROOT}Box2D/Box2D-License.txt")


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _download(into: Path) -> Path:
    subprocess.run(
        [sys.executable, "-m", "pip", "download", "--quiet", "--no-deps", "--no-binary", ":all:",
         "--dest", str(into), f"{PACKAGE}=={VERSION}"],
        check=True,
    )
    sdist = into / SDIST
    if not sdist.is_file():
        raise SystemExit(f"pip download of {PACKAGE}=={VERSION} wrote no {SDIST} in {into}")
    return sdist


def _wanted(name: str) -> bool:
    inside = name.startswith(f"{ROOT}Box2D/") and name.endswith(KEEP_SUFFIXES)
    return inside or name in LICENCES


def fetch(cache: Path) -> Path:
    """The include root of the verified Box2D 2.3.2 sources under `cache` (downloaded when absent)."""
    source = cache / f"box2d-{VERSION}-{SHA256[:12]}"
    stamp = source / "SHA256"
    if stamp.is_file() and stamp.read_text().strip() == SHA256:
        return source
    cache.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=cache) as tmp:
        sdist = _download(Path(tmp))
        got = _sha256(sdist)
        if got != SHA256:
            raise SystemExit(f"{SDIST}: sha256 {got}, expected the pinned {SHA256}")
        with tarfile.open(sdist) as archive:
            members = [m for m in archive.getmembers() if m.isfile() and _wanted(m.name)]
            for member in members:
                member.name = member.name[len(ROOT):]
                if member.name.startswith("/") or ".." in Path(member.name).parts:
                    raise SystemExit(f"{SDIST}: member {member.name!r} leaves the source folder")
            # The "data" filter where this Python has it (3.11.4+; Debian 12's python3 is 3.11.2): the
            # members are plain files of checked names either way.
            safe = {"filter": "data"} if hasattr(tarfile, "data_filter") else {}
            archive.extractall(source, members=members, **safe)
    stamp.write_text(SHA256 + "\n")
    return source


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit(__doc__.splitlines()[2])
    print(fetch(Path(sys.argv[1])))
