"""The success-probability expert r_DQN: cache, model, training, evaluation, weights, MC, hybrid."""

from __future__ import annotations

from expert.hybrid import HYBRID_K, HYBRID_PRIOR, HybridExpert
from expert.mc import MC_K, MC_SIGMA, MonteCarloExpert, mc_p_success
from expert.scorer import Expert
from expert.weights import ENVS, SPLITS, load, load_path

__all__ = [
    "ENVS",
    "MC_K",
    "MC_SIGMA",
    "SPLITS",
    "Expert",
    "HYBRID_K",
    "HYBRID_PRIOR",
    "HybridExpert",
    "MonteCarloExpert",
    "load",
    "load_path",
    "mc_p_success",
]
