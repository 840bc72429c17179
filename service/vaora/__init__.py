"""VAORA rewards: parse a completion (phi), score it against a simulated Outcome (R)."""

from service.vaora.breakdown import Details, RewardBreakdown, Verdict
from service.vaora.config import DEFAULT_CONFIG, REWARD_VERSION, RewardConfig
from service.vaora.grammar import CollisionClaim, PlacementClaim, SceneClaim
from service.vaora.labels import normalize_label, soft
from service.vaora.parse import SECTIONS, Line, Reasoning, parse, parse_action
from service.vaora.presets import DEFAULT_PRESET, PRESETS, REWARD_PRESETS, Preset, get_preset
from service.vaora.rules import bad_lines
from service.vaora.score import gate, score, score_reasoning
from service.vaora.trainer import GatedReward, GroundingReward, VaoraReward

__all__ = [
    "DEFAULT_CONFIG",
    "DEFAULT_PRESET",
    "PRESETS",
    "REWARD_PRESETS",
    "REWARD_VERSION",
    "SECTIONS",
    "CollisionClaim",
    "Details",
    "GatedReward",
    "GroundingReward",
    "Line",
    "PlacementClaim",
    "Preset",
    "Reasoning",
    "RewardBreakdown",
    "RewardConfig",
    "SceneClaim",
    "VaoraReward",
    "Verdict",
    "bad_lines",
    "gate",
    "get_preset",
    "normalize_label",
    "parse",
    "parse_action",
    "score",
    "score_reasoning",
    "soft",
]
