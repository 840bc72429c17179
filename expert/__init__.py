"""The success-probability expert r_DQN: action cache, model, training, evaluation, shipped weights, MC expert."""

from __future__ import annotations

from expert.mc import MC_K, MC_SIGMA, mc_p_success
from expert.scorer import SPLITS, Expert, load, load_path

__all__ = ["MC_K", "MC_SIGMA", "SPLITS", "Expert", "load", "load_path", "mc_p_success"]
