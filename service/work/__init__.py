"""The pool's per-item work: jobs (`jobs`), the expert gate (`gate`), the worker's state (`state`),
the reward core (`reward`), the multi-turn handler (`feedback`) and the dispatcher (`handlers`)."""

from service.work.gate import ExpertUnavailableError, Gate
from service.work.handlers import pool_error, run_job
from service.work.jobs import (
    Done,
    DqnJob,
    Encoded,
    ExpertChoice,
    RenderJob,
    RewardJob,
    SimulateJob,
    WorkerSpec,
)
from service.work.reward import prepare_chunk
from service.work.state import init_worker

__all__ = [
    "Done",
    "DqnJob",
    "Encoded",
    "ExpertChoice",
    "ExpertUnavailableError",
    "Gate",
    "RenderJob",
    "RewardJob",
    "SimulateJob",
    "WorkerSpec",
    "init_worker",
    "pool_error",
    "prepare_chunk",
    "run_job",
]
