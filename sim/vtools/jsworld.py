"""The reference engine behind the seam: chipmunk-js 6.1.2 itself, run by node (slow, faithful)."""

from __future__ import annotations

import json
import shutil
import subprocess
import threading
from importlib import resources

from sim.engine import Collision, Frame, Motion, Trace
from sim.scene import Body, Scene
from sim.vtools.geometry import Poly
from sim.vtools.levels import level

ENGINE_JS = ("data", "vtools", "js", "engine.js")  # our driver; it loads npm chipmunk@6.1.2 (MIT) from node_modules


class ChipmunkJsEngine:
    """Rollouts on the original game's physics (chipmunk-js 6.1.2 under node), for fidelity.

    Same Trace as `sim.vtools.world.PymunkEngine`, about a third of its speed. One node process per
    engine instance, started on first use; `close()` ends it. Needs `node` on PATH.
    """

    def __init__(self, node: str | None = None) -> None:
        self._node = node
        self._proc: subprocess.Popen | None = None
        self._lock = threading.Lock()

    def _process(self) -> subprocess.Popen:
        if self._proc is None or self._proc.poll() is not None:
            node = self._node or shutil.which("node")
            if node is None:
                raise RuntimeError("the chipmunk-js engine needs Node.js (`node`) on PATH")
            script = resources.files("sim").joinpath(*ENGINE_JS)
            self._proc = subprocess.Popen(
                [node, str(script)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1
            )
        return self._proc

    def close(self) -> None:
        """End the node process, if any."""
        if self._proc is not None and self._proc.poll() is None:
            self._proc.stdin.close()
            self._proc.wait(timeout=10)
        self._proc = None

    def rollout(
        self, scene: Scene, action_body: Body | None, max_steps: int, frame_every: int = 0
    ) -> Trace:
        """Simulate one rollout (Engine Protocol); the tool's polygons come from its body."""
        polys = None if action_body is None else tuple(tuple(v) for v in action_body.world_vertices())
        return self.rollout_polygons(scene, polys, max_steps, frame_every)

    def rollout_polygons(
        self, scene: Scene, polys: tuple[Poly, ...] | None, max_steps: int, frame_every: int = 0
    ) -> Trace:
        """Simulate one rollout with the tool given as world polygons, exactly as addTool adds them."""
        names = [p.name for p in scene.extra["physics"]]
        walls = [names[b.index] for b in scene.bodies if b.is_wall]
        request = {
            "level": level(scene.task_id).world, "polys": None if polys is None else [list(map(list, p)) for p in polys],
            "max_steps": max_steps, "frame_every": frame_every, "walls": walls,
        }
        with self._lock:
            proc = self._process()
            try:
                proc.stdin.write(json.dumps(request) + "\n")
                proc.stdin.flush()
                line = proc.stdout.readline()
            except BrokenPipeError:
                line = ""
        if not line:  # node ended: most often `require('chipmunk')` found no node_modules/chipmunk
            raise RuntimeError("the chipmunk-js engine's node process ended: is npm chipmunk@6.1.2 installed "
                               "(`npm ci` in the checkout; NODE_PATH=<its node_modules> elsewhere)?")
        reply = json.loads(line)
        if "error" in reply:
            raise RuntimeError(f"chipmunk-js engine failed: {reply['error']}")
        return _trace(scene, names, reply)


def _trace(scene: Scene, names: list[str], reply: dict) -> Trace:
    action_index = len(scene.bodies)
    index = {name: i for i, name in enumerate(names) if scene.extra["physics"][i].kind != "Block"}
    index["PLACED"] = action_index
    hit = reply["hit"]
    chain = reply["chain"]
    frames = []
    for step, poses in reply["frames"]:
        row = [tuple(poses[names[b.index]]) if b.dynamic else (*b.position, b.angle) for b in scene.bodies]
        if "PLACED" in poses:
            row.append(tuple(poses["PLACED"]))
        frames.append(Frame(step, tuple(row)))
    return Trace(
        steps=reply["steps"], solved=reply["solved"],
        first_contact=tuple(sorted(index[n] for n in reply["first"])),
        first_contact_step=reply["first_step"],
        first_collision=None if hit is None else Collision(
            step=hit["step"], body=index[hit["name"]], point=tuple(hit["point"]),
            velocity_change=tuple(hit["dv"]), spin_change=hit["dw"], incoming=tuple(hit["incoming"]),
        ),
        chain=None if chain is None else Motion(
            chain["step"], tuple(chain["position"]), tuple(chain["velocity"]), chain["spin"]
        ),
        frames=tuple(frames),
    )
