"""Exact minimum-cost assignment of a few claims to same-named objects (no SciPy needed)."""

from __future__ import annotations

import math
from itertools import permutations

# Up to this many candidate assignments are enumerated (lexicographically first optimum wins);
# larger problems use the Hungarian algorithm (Kuhn 1955; Jonker-Volgenant potentials), O(n^2 m).
MAX_ENUMERATED = 720  # 6! : enumeration is cheaper than the Hungarian set-up below this size
# A non-finite cost would break the comparisons; it becomes this.
_BIG = 1e300


def min_cost_assignment(cost: list[list[float]]) -> list[int]:
    """Columns for each row minimising the total cost, every column used at most once.

    Args:
        cost: an n x m matrix with n <= m (rows: claims in order; columns: objects).

    Returns:
        For each row, the column assigned to it. Ties go to the lexicographically first assignment
        when enumerated (n = 1, or at most 720 candidates), otherwise to the Hungarian algorithm's.

    Raises:
        ValueError: more rows than columns, or ragged rows.
    """
    n = len(cost)
    if n == 0:
        return []
    m = len(cost[0])
    if n > m or any(len(row) != m for row in cost):
        lengths = [len(r) for r in cost]
        raise ValueError(f"need an n x m cost matrix with n <= m, got {n} rows of lengths {lengths}")
    if n == 1:
        row = [c if math.isfinite(c) else _BIG for c in cost[0]]
        return [0] if m == 1 else [min(range(m), key=row.__getitem__)]
    cost = [[c if math.isfinite(c) else _BIG for c in row] for row in cost]
    if math.perm(m, n) <= MAX_ENUMERATED:
        best: tuple[int, ...] = ()
        best_cost = math.inf
        for cols in permutations(range(m), n):
            total = sum(cost[i][j] for i, j in enumerate(cols))
            if total < best_cost:
                best, best_cost = cols, total
        return list(best)
    return _hungarian(cost, n, m)


def _hungarian(cost: list[list[float]], n: int, m: int) -> list[int]:
    """Shortest augmenting paths with row/column potentials; 1-based internally."""
    u = [0.0] * (n + 1)
    v = [0.0] * (m + 1)
    owner = [0] * (m + 1)  # owner[j]: the row (1-based) holding column j, 0 when free
    way = [0] * (m + 1)
    for i in range(1, n + 1):
        owner[0] = i
        j0 = 0
        minv = [math.inf] * (m + 1)
        used = [False] * (m + 1)
        while True:
            used[j0] = True
            i0 = owner[j0]
            delta, j1 = math.inf, 0
            row = cost[i0 - 1]
            for j in range(1, m + 1):
                if not used[j]:
                    cur = row[j - 1] - u[i0] - v[j]
                    if cur < minv[j]:
                        minv[j], way[j] = cur, j0
                    if minv[j] < delta:
                        delta, j1 = minv[j], j
            for j in range(m + 1):
                if used[j]:
                    u[owner[j]] += delta
                    v[j] -= delta
                else:
                    minv[j] -= delta
            j0 = j1
            if owner[j0] == 0:
                break
        while j0:
            j1 = way[j0]
            owner[j0] = owner[j1]
            j0 = j1
    result = [0] * n
    for j in range(1, m + 1):
        if owner[j]:
            result[owner[j] - 1] = j - 1
    return result
