"""Rules of the reward that a mutation of the code would break silently, each pinned by a hand-worked case.

Each expected value is derived here from the rule's statement (the paper's formulas, docs/reward.md), not
read from the scorer: the cases were chosen where a changed operator, constant or branch of the rule
gives a different number (`make mutation`, benchmarks/mutation.md).
"""
