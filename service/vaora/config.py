"""Weights, penalties and limits of the VAORA rewards, with their paper sections."""

from __future__ import annotations

import math
from dataclasses import dataclass

# Bump when any rule, weight, penalty or limit changes (STYLE.md "service/vaora/").
REWARD_VERSION = "vaora-reward/2.1"

# Action bounds of the prompt: paper Appendix "Prompts" (PHYRE and Virtual-Tool).
ACTION_XY_MIN = 0.0  # paper Appendix "Prompts": x, y in [0, 255]
ACTION_XY_MAX = 255.0  # paper Appendix "Prompts": x, y in [0, 255]
ACTION_R_MIN = 2.0  # paper Appendix "Prompts": r in [2, 32]
ACTION_R_MAX = 32.0  # paper Appendix "Prompts": r in [2, 32]
# Numbers of scene and causal lines are valid in [0, 256]: the scene is 256 wide and the paper's own
# Virtual-Tool trace (Appendix "Qualitative Results") writes `with size [256]`.
SCENE_VALUE_MIN = 0.0  # paper Appendix "Prompts": the 256x256 image
SCENE_VALUE_MAX = 256.0  # paper Appendix "Qualitative Results", Virtual-Tool trace: size [256]
# True values are clipped into what the prompt lets an answer say, "integers in range 0-255"
# (service/vaora/truth.py), so the truth is always sayable.
TRUE_VALUE_MIN = 0.0  # paper Appendix "Prompts": x, y, d integers in range 0-255
TRUE_VALUE_MAX = 255.0  # paper Appendix "Prompts": x, y, d integers in range 0-255
IMAGE_EXTENT = 256.0  # the picture is [0, 256]^2 in image pixels: a body outside it is not shown
# Normalisers of the distance terms, in image pixels: paper eqs. (3) and (4) on normalised coordinates,
# rescaled to the 256-pixel image.
GROUNDING_NORM = 256.0 * math.sqrt(3.0)  # paper eq. (3): sqrt(3) over (x, y, size) in [0, 1]
CONTACT_NORM = 256.0 * math.sqrt(2.0)  # paper eq. (4): sqrt(2) over (cx, cy) in [0, 1]
# vaora-strict (docs/reward.md "vaora-strict"): a matched line's precision term is exp(-distance / scale),
# which falls with any error and never saturates. 16 px is a sixteenth of the image: a 5 px error keeps
# 73%, a label cell's half-width (43 px) keeps 7%.
STRICT_GROUNDING_SCALE = 16.0  # ours, not the paper's: (x, y, size) distance in image px
STRICT_CONTACT_SCALE = 16.0  # ours, not the paper's: contact-point distance in image px
# Long chain-of-thought models write 32k-token answers (100k+ characters); parsing is linear, so the
# cap only bounds hostile input: the worst 1 MB we know is scored in under half a second (docs/reward.md).
MAX_COMPLETION_CHARS = 1_000_000  # docs/reward.md "Long completions"


@dataclass(frozen=True, slots=True)
class RewardConfig:
    """Weights, per-item penalties and limits (paper Appendix "Hyperparameter Setting").

    Each bad item costs ``w * p`` (0.1 with the defaults: 0.2 * 1/2, 0.6 * 1/6, 0.3 * 1/3).

    Attributes:
        w_grounding: w_g, weight of a grounding line's score (paper Sec. 3.2, Appendix "VAORA").
        w_collision: w_c, weight of a matched collision line's score.
        w_placement: w_p, weight of a placement line's score.
        p_grounding: p_g, penalty per bad scene line, in units of w_g.
        p_collision: p_c, penalty per bad collision line, in units of w_c.
        p_placement: p_p, penalty per bad placement line, in units of w_p.
        max_collision_lines: lines of ``<causal_actions_answer>`` that can score (prompt: "1-2 lines").
        max_placement_lines: lines of ``<placement_answer>`` that can score (prompt: "1-3 lines").
        max_completion_chars: the completion is cut to its last this-many characters before parsing.

    Bad lines cost ``w * p`` each after the good lines' weighted sum is capped at 1.
    """

    w_grounding: float = 0.2
    w_collision: float = 0.6
    w_placement: float = 0.3
    p_grounding: float = 1 / 2
    p_collision: float = 1 / 6
    p_placement: float = 1 / 3
    max_collision_lines: int = 2
    max_placement_lines: int = 3
    max_completion_chars: int = MAX_COMPLETION_CHARS

    def __post_init__(self) -> None:
        """Reject bad parameters up front.

        Raises:
            ValueError: a weight or penalty that is negative or not finite, or a limit below 0 (1 for
                the completion length).
        """
        weights = ("w_grounding", "w_collision", "w_placement", "p_grounding", "p_collision", "p_placement")
        for name in weights:
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise ValueError(f"RewardConfig.{name} must be a finite number >= 0, got {value!r}")
        for name in ("max_collision_lines", "max_placement_lines"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 0:
                raise ValueError(f"RewardConfig.{name} must be an int >= 0, got {getattr(self, name)!r}")
        if not isinstance(self.max_completion_chars, int) or self.max_completion_chars < 1:
            raise ValueError(
                f"RewardConfig.max_completion_chars must be an int >= 1, got {self.max_completion_chars!r}")


DEFAULT_CONFIG = RewardConfig()
