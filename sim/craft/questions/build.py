"""Make an evaluation set end to end, resumably: scenes -> rollouts with variations -> questions -> filters.

Physics (scene generation and rollouts) is `sim.craft`'s; this module only drives it. Work goes into
`<output>/work/videos.jsonl`, one line per finished video (its scene line and its post-processed
questions), so a stopped run resumes where it stopped; `finish` then balances, samples and writes
`questions.jsonl.gz` and `scenes.jsonl.gz` (only the videos the set uses).
"""

from __future__ import annotations

import gzip
import json
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sim.craft.questions.dataset import PER_CATEGORY, evaluation_set, summary, video_questions
from sim.craft.questions.filters import perturb_spec
from sim.craft.questions.record import Record
from sim.craft.questions.reference import QuestionFiles, question_files

SCENE_TYPES = tuple(range(1, 21))  # CRAFT's simulationID 1..20 (Tests/SVQA/Scenes/SceneNSimulation.h)
_NOISE_STREAM = 11  # np.random.default_rng([seed, _NOISE_STREAM, video_index, k]) for noisy re-run k
Simulate = Callable[[Mapping[str, Any], int, int], Mapping[str, Any]]  # (spec, video_index, sid) -> record
MakeScene = Callable[[int, int, int], Mapping[str, Any]]  # (video_index, sid, seed) -> scenes.jsonl line


@dataclass(frozen=True, slots=True)
class BuildConfig:
    """One evaluation-set run: which videos, how many noisy re-runs per video, what to sample."""

    output: Path
    seed: int
    videos: int
    perturbations: int = 0  # CRAFT's sieve uses 3 (config perturbations_per_simulation); 0 skips it
    per_category: int = PER_CATEGORY
    balanced: bool = True


def _done(path: Path) -> dict[int, dict]:
    done: dict[int, dict] = {}
    if path.exists():
        with path.open(encoding="utf-8") as f:
            for line in f:
                try:
                    item = json.loads(line)
                except json.JSONDecodeError:  # a line cut by a kill: that video is redone
                    continue
                done[int(item["scene"]["video_index"])] = item
    return done


def scene_lines(config: BuildConfig, make_scene: MakeScene) -> Iterator[dict]:
    """Video v's scene line: scene type 1 + v mod 20 (CRAFT makes equally many of each), seeded by (seed, v)."""
    for v in range(config.videos):
        yield dict(make_scene(v, SCENE_TYPES[v % len(SCENE_TYPES)], config.seed))


def run_videos(
    config: BuildConfig, scenes: Iterable[Mapping[str, Any]], simulate: Simulate,
    files: QuestionFiles | None = None, log: Callable[[str], None] = lambda s: None,
) -> int:
    """Simulate and question every scene line not yet in the work file; returns how many were new."""
    files = files or question_files()
    work = config.output / "work" / "videos.jsonl"
    work.parent.mkdir(parents=True, exist_ok=True)
    done = _done(work)
    new = 0
    with work.open("a", encoding="utf-8") as out:
        for scene in scenes:
            v, sid = int(scene["video_index"]), int(scene["simulation_id"])
            if v in done:
                continue
            record = Record.from_dict(simulate(scene["scene_spec"], v, sid))
            noisy = []
            for k in range(config.perturbations):
                rng = np.random.default_rng([config.seed, _NOISE_STREAM, v, k])
                noisy.append(Record.from_dict(simulate(perturb_spec(scene["scene_spec"], rng), v, sid)))
            qs = video_questions(record, files, config.seed, noisy)
            out.write(json.dumps({"scene": dict(scene), "questions": qs}) + "\n")
            out.flush()
            new += 1
            log(f"video {v} (scene type {sid}): {len(qs)} questions")
    return new


def finish(config: BuildConfig) -> dict[str, Any]:
    """Balance and sample the finished videos' questions; write the set; return its summary."""
    done = _done(config.output / "work" / "videos.jsonl")
    pool = [q for v in sorted(done) for q in done[v]["questions"]]
    chosen = evaluation_set(pool, config.seed, config.per_category, config.balanced)
    used = sorted({q["video_index"] for q in chosen})
    _write_gz(config.output / "questions.jsonl.gz", chosen)
    _write_gz(config.output / "scenes.jsonl.gz", (done[v]["scene"] for v in used))
    stats = {"seed": config.seed, "videos": len(done), "videos_used": len(used),
             "perturbations": config.perturbations, "balanced": config.balanced,
             "pool": summary(pool), "set": summary(chosen)}
    (config.output / "summary.json").write_text(json.dumps(stats, indent=1) + "\n", encoding="utf-8")
    return stats


def _write_gz(path: Path, rows: Iterable[Mapping[str, Any]]) -> None:
    # mtime=0: the same rows give the same bytes, so a rerun of the command reproduces the file.
    with open(path, "wb") as raw, gzip.GzipFile(filename="", fileobj=raw, mode="wb", mtime=0) as gz:
        for row in rows:
            gz.write((json.dumps(row, sort_keys=True) + "\n").encode("utf-8"))
