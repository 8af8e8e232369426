"""The Why folder's table of candidates: a pruned candidate is listed as pruned, with its bound."""

import math
from types import SimpleNamespace

from agv_core.planning import Candidate
from agv_core.planning.plan import PRUNED
from app.panel import candidates_table


def candidate(status: str, cost: float, bound: float = math.nan) -> Candidate:
    return Candidate(
        sequence=(0, 1),
        status=status,
        success=math.isfinite(cost),
        cost=cost,
        solve_time_s=0.01,
        iterations=0 if status == PRUNED else 12,
        trajectory=None,
        lower_bound=bound,
    )


def test_a_pruned_candidate_is_listed_with_its_bound_not_as_a_failure():
    plan = SimpleNamespace(
        candidates=(candidate("Solve_Succeeded", 1.02), candidate(PRUNED, math.inf, 1.0834)),
        chosen=0,
        is_fallback=False,
        reason="cheapest successful candidate",
    )
    rows = candidates_table(SimpleNamespace(frame=SimpleNamespace(plan=plan, t_start=3.0)))
    pruned = [r for r in rows.splitlines() if PRUNED in r]
    assert len(pruned) == 1
    assert pruned[0].startswith("| pruned |") and ">= 1.083 (bound)" in pruned[0]
    assert "failed" not in rows
