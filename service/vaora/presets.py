"""The paper's reward variants as presets: which two GDPO components a breakdown's measured parts make.

Paper Sec. 4 (baselines) and the ablation table: VAORA trains on the two GDPO rewards
p (1 + r_P + r_C) and r_G; the ablations drop r_C, r_P or both; EG keeps only the expert's gate;
the GRPO baseline pays 1 for a solved task and 0 otherwise. `vaora-strict` is ours: the paper's
composition, with components that only the exact truth scores in full (docs/reward.md).
"""

from __future__ import annotations

from dataclasses import dataclass

DEFAULT_PRESET = "vaora"  # paper Sec. 3.3 eq. (6): the full VAORA reward


@dataclass(frozen=True, slots=True)
class Preset:
    """How a preset combines the measured components into `gated` and `grounding`.

    Attributes:
        name: the wire name (`reward` field).
        placement: r_P enters the gated sum.
        collision: r_C enters the gated sum.
        grounding: r_G is the second GDPO component (else it is 0).
        binary: the gated component is the simulator's success (1 or 0), not p.
        strict: r_G, r_C and r_P are measured by the strict rules (`docs/reward.md` "vaora-strict"),
            not the paper's.
    """

    name: str
    placement: bool
    collision: bool
    grounding: bool
    binary: bool = False
    strict: bool = False

    def combine(self, p: float, r_g: float, r_c: float, r_p: float, solved: bool) -> tuple[float, float]:
        """(gated, grounding) of this preset from the gate p and the measured r_G, r_C, r_P.

        `solved` is true only for a SOLVED outcome of the completion's own valid action (`score_reasoning`).
        """
        if self.binary:
            return (1.0 if solved else 0.0), 0.0
        gated = p * (1.0 + (r_p if self.placement else 0.0) + (r_c if self.collision else 0.0))
        return gated, (r_g if self.grounding else 0.0)


PRESETS: dict[str, Preset] = {preset.name: preset for preset in (
    Preset("vaora", placement=True, collision=True, grounding=True),  # p(1 + r_P + r_C), r_G
    Preset("vaora-rg-rp", placement=True, collision=False, grounding=True),  # p(1 + r_P), r_G
    Preset("vaora-rg-rc", placement=False, collision=True, grounding=True),  # p(1 + r_C), r_G
    Preset("vaora-rg", placement=False, collision=False, grounding=True),  # p, r_G
    Preset("eg", placement=False, collision=False, grounding=False),  # p, 0: the expert's gate alone
    Preset("binary", placement=False, collision=False, grounding=False, binary=True),  # GRPO: solved
    # Beyond the paper: p(1 + r_P + r_C), r_G with every component paying for precision to the exact truth.
    Preset("vaora-strict", placement=True, collision=True, grounding=True, strict=True),
)}
REWARD_PRESETS = tuple(PRESETS)


def get_preset(name: str) -> Preset:
    """The preset called `name`.

    Raises:
        ValueError: an unknown name; the message lists the known ones.
    """
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown reward preset {name!r}; known: {', '.join(REWARD_PRESETS)}") from None
