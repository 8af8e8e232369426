"""The run's recorded replanning cycles, for the Timeline: what the page showed at each of them.

The runner records one ``Record`` per cycle: the cycle's frame (scan, sub-regions, candidates,
plan), a thinned copy of its plant states (for the plots and the driven path) and what happened
in it (a collision, a lift-off, a fallback). The records are bounded (``MAX_RECORDS``, the
oldest dropped first) and start over when the run does (Reset, Mode, a new scenario).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from agv_core.plant.plant import PlantState
from agv_core.sim.closed_loop import Frame
from app.why import CandidateCost

MAX_RECORDS = 240  # cycles kept: 120 s of run at 0.5 s a cycle (a scenario runs 60 s by default)
STATES_EVERY = 5  # a record keeps every 5th plant state (0.1 s), as the plots show them
EVENT_LABELS = {"collision": "collision", "lift_off": "lift-off", "fallback": "fallback"}


@dataclass(frozen=True)
class Record:
    """One replanning cycle as it was: its frame, some of its plant states, its events and
    the cost terms of its candidates (``app.why``, in the order of ``frame.plan.candidates``)."""

    index: int  # the cycle's number in the run, from 0
    frame: Frame
    states: tuple[PlantState, ...]  # every STATES_EVERY-th plant state of the cycle
    events: tuple[str, ...]  # keys of EVENT_LABELS
    costs: tuple[CandidateCost, ...] = ()

    @property
    def t(self) -> float:
        """When the cycle scanned and planned."""
        return self.frame.t_start


def events_of(frame: Frame, states: Sequence[PlantState]) -> tuple[str, ...]:
    """What happened in a cycle: the plan fell back, a tire lifted off, the truck collided."""
    events = []
    if frame.plan.is_fallback:
        events.append("fallback")
    if frame.outcome == "lift_off" or any(s.lifted_off for s in states):
        events.append("lift_off")
    if frame.outcome == "collision":
        events.append("collision")
    return tuple(events)


def record(
    index: int,
    frame: Frame,
    states: Sequence[PlantState],
    costs: tuple[CandidateCost, ...] = (),
) -> Record:
    return Record(index, frame, tuple(states[::STATES_EVERY]), events_of(frame, states), costs)


def describe(r: Record) -> str:
    """``"fallback, lift-off at t = 12.5 s"``."""
    return ", ".join(EVENT_LABELS[e] for e in r.events) + f" at t = {r.t:.1f} s"


def states_until(records: Iterable[Record], upto: int) -> list[PlantState]:
    """The recorded plant states of records[0..upto] (thinned), in time order."""
    return [s for r in itertools.islice(records, upto + 1) for s in r.states]


@dataclass(frozen=True)
class Baseline:
    """A run kept for comparison ("Keep as baseline"): its driven path and speed, how it ended."""

    scenario: str
    mode: str
    outcome: str
    time_to_goal: float | None
    path: tuple[tuple[float, float], ...]  # front axle, every STATES_EVERY-th plant state
    t: tuple[float, ...]
    u: tuple[float, ...]


def baseline_of(
    records: Iterable[Record],
    start: tuple[float, float],
    scenario: str,
    mode: str,
    outcome: str,
    time_to_goal: float | None,
) -> Baseline:
    states = [s for r in records for s in r.states]
    return Baseline(
        scenario,
        mode,
        outcome,
        time_to_goal,
        (start, *((s.front_x, s.front_y) for s in states)),
        tuple(s.t for s in states),
        tuple(s.u for s in states),
    )
