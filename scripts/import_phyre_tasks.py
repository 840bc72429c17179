"""Build sim/data/phyre/tasks.json.gz from the official phyre==0.2.2 wheel (Apache-2.0).

Usage:
    pip download --no-deps --only-binary=:all: --python-version 3.9 -d WHEEL_DIR phyre==0.2.2
    python scripts/import_phyre_tasks.py WHEEL_DIR/phyre-0.2.2-cp39-none-manylinux1_x86_64.whl

The wheel's `phyre/data/generated_tasks/tasks.bin.lzma` is a thrift `TaskCollection`
(TBinaryProtocol). We decode it with the PyPI `thrift` package and the wheel's own generated
`phyre/interface/*/ttypes.py` (pure Python), never importing the wheel's compiled simulator, and
keep the ball tier (templates 00000-00024). Numbers are stored exactly (doubles, repr).
"""

from __future__ import annotations

import argparse
import gzip
import json
import lzma
import sys
import tempfile
import zipfile
from pathlib import Path

BALL_TIER_TEMPLATES = range(25)  # templates 00000-00024 (PHYRE.md, "Getting the official tasks")
TASKS_MEMBER = "phyre/data/generated_tasks/tasks.bin.lzma"
OUT = Path(__file__).resolve().parents[1] / "sim" / "data" / "phyre" / "tasks.json.gz"


def _decode(wheel: Path) -> list:
    with tempfile.TemporaryDirectory() as tmp, zipfile.ZipFile(wheel) as zf:
        for member in zf.namelist():
            if member.startswith("phyre/interface/") or member == TASKS_MEMBER:
                zf.extract(member, tmp)
        # A bare package so `phyre.interface...` imports without the wheel's compiled parts.
        Path(tmp, "phyre", "__init__.py").write_text("")
        sys.path.insert(0, tmp)
        from thrift.protocol import TBinaryProtocol
        from thrift.transport import TTransport

        import phyre.interface.task.ttypes as task_if  # type: ignore[import-not-found]

        data = lzma.open(Path(tmp, TASKS_MEMBER)).read()
        collection = task_if.TaskCollection()
        collection.read(TBinaryProtocol.TBinaryProtocol(TTransport.TMemoryBuffer(data)))
        return list(collection.tasks)


def _shape(shape) -> list:
    if shape.circle is not None:
        return ["circle", shape.circle.radius]
    return ["polygon", [[v.x, v.y] for v in shape.polygon.vertices]]


def _task(task) -> dict:
    return {
        "task_id": task.taskId,
        "description": task.description,
        "goal": [task.bodyId1, task.bodyId2, list(task.relationships)],
        "bodies": [
            {
                "position": [b.position.x, b.position.y],
                "angle": b.angle,
                "body_type": b.bodyType,
                "color": b.color,
                "shape_type": b.shapeType,
                "diameter": b.diameter,
                "shapes": [_shape(s) for s in b.shapes],
            }
            for b in task.scene.bodies
        ],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("wheel", type=Path)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    tasks = [t for t in _decode(args.wheel) if int(t.taskId.split(":")[0]) in BALL_TIER_TEMPLATES]
    tasks.sort(key=lambda t: t.taskId)
    for task in tasks:
        assert task.tier == "BALL" and not task.scene.user_input_bodies, task.taskId
    payload = {"source": "phyre==0.2.2 " + TASKS_MEMBER, "tasks": [_task(t) for t in tasks]}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    raw = json.dumps(payload, separators=(",", ":")).encode()
    # mtime=0 keeps the file byte-identical across runs.
    args.out.write_bytes(gzip.compress(raw, compresslevel=9, mtime=0))
    print(f"wrote {len(tasks)} tasks to {args.out} ({args.out.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
