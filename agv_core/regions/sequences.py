"""Sub-region sequences from the first sub-region to the openings (paper section 2, Figs. 3-4).

A sequence is a path of adjacent sub-regions from the first one (in front of the truck) to a
feasible opening, e.g. OB4 -> OP3 in the paper; each gives one multi-phase OCP. Adjacent opening
sub-regions form one gap (a wide gap is split into several sectors of one or two chords);
each gap gives at most one sequence, to its feasible opening that points best towards the goal,
along the fewest sub-regions (openings narrower than a setting at the range are not targets).
Sequences are ranked by that score and capped at ``max_sequences``.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

import numpy as np

from agv_core.regions.types import RegionSequence

__all__ = ["direction_score", "gaps", "rank_sequences", "shortest_paths"]


def shortest_paths(neighbours: Sequence[Sequence[int]], first: int) -> dict[int, tuple[int, ...]]:
    """Fewest-phase path from ``first`` to every reachable sub-region (breadth-first)."""
    parent = {first: -1}
    queue = deque([first])
    while queue:
        i = queue.popleft()
        for j in neighbours[i]:
            if j not in parent:
                parent[j] = i
                queue.append(j)
    paths = {}
    for j in parent:
        path, k = [], j
        while k >= 0:
            path.append(k)
            k = parent[k]
        paths[j] = tuple(reversed(path))
    return paths


def gaps(openings: Sequence[int], neighbours: Sequence[Sequence[int]]) -> list[list[int]]:
    """Groups of openings connected through neighbouring openings."""
    remaining, out = set(openings), []
    while remaining:
        seed = min(remaining)
        group, stack = [], [seed]
        remaining.discard(seed)
        while stack:
            i = stack.pop()
            group.append(i)
            for j in neighbours[i]:
                if j in remaining:
                    remaining.discard(j)
                    stack.append(j)
        out.append(sorted(group))
    return out


def direction_score(direction: np.ndarray, goal_direction: np.ndarray) -> float:
    """Cosine of the angle between the opening's direction and the goal direction."""
    (x0, y0), (x1, y1) = direction.tolist(), goal_direction.tolist()
    den = math.hypot(x0, y0) * math.hypot(x1, y1)
    return (x0 * x1 + y0 * y1) / den if den > 0 else 0.0


def rank_sequences(
    paths: dict[int, tuple[int, ...]],
    neighbours: Sequence[Sequence[int]],
    openings: Sequence[int],
    feasible: Sequence[bool],
    scores: Sequence[float],
    widths: Sequence[float],
    min_width: float,
    max_sequences: int,
) -> tuple[RegionSequence, ...]:
    """One sequence per gap, to its best feasible opening; best score first.

    ``paths`` are the ``shortest_paths`` from the first sub-region (empty without one).
    Openings whose range edge is narrower than ``min_width`` (slivers behind a corner) are not
    targets, though a sequence may pass through them.
    """
    if max_sequences <= 0:
        return ()
    best = []
    for group in gaps(openings, neighbours):
        candidates = [i for i in group if feasible[i] and i in paths and widths[i] >= min_width]
        if not candidates:
            continue
        target = max(candidates, key=lambda i: (round(scores[i], 9), -len(paths[i]), -i))
        best.append(RegionSequence(paths[target], scores[target]))
    best.sort(key=lambda s: (-s.score, len(s.indices), s.indices))
    return tuple(best[:max_sequences])
