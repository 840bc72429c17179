"""Fetch chipmunk-js 6.1.2 (MIT) from the npm registry into sim/data/vtools/js/cp.js.

Usage: python scripts/import_chipmunk_js.py   (needs `npm` and access to the npm registry)

The Virtual Tools game runs on chipmunk-js 6.1.2; the "chipmunk-js" engine of sim/vtools runs that
very file under node. The file is shipped unmodified; this script reproduces it byte for byte.
"""

from __future__ import annotations

import subprocess
import tarfile
import tempfile
from pathlib import Path

PACKAGE = "chipmunk@6.1.2"
MEMBER = "package/cp.js"
OUT = Path(__file__).resolve().parents[1] / "sim" / "data" / "vtools" / "js" / "cp.js"


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        name = subprocess.run(
            ["npm", "pack", PACKAGE, "--silent"], cwd=tmp, capture_output=True, text=True, check=True
        ).stdout.strip().splitlines()[-1]
        with tarfile.open(Path(tmp) / name) as archive:
            data = archive.extractfile(MEMBER).read()  # type: ignore[union-attr]
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_bytes(data)
    print(f"wrote {OUT} ({len(data)} bytes) from npm {PACKAGE}")


if __name__ == "__main__":
    main()
