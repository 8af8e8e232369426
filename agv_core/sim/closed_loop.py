"""The closed loop of paper Fig. 1: plant, LIDAR, processor, planner, driver, replan every 0.5 s.

Each cycle scans from the plant's planning point, partitions the safe region, plans from the
measured state (with U, a_x, delta_f carried over from the previous plan, Eq. 3) and executes
the plan's first ``t_exec`` seconds on the 14-DoF plant through the driver. In constant-speed
mode (the earlier algorithm) the plan only steers: the driver holds the start speed, also when
the planner falls back, since that algorithm has no speed command. Planning is treated
as instantaneous in simulated time, as in the paper; its wall time is recorded.

Obstacles may move (``World.at``): each scan sees them where they are when it is taken, and
every plant step checks the truck against them where they are then. With ``track_motion`` the
scan's objects are tracked over the cycles and the region processor reads the scan shortened to
where the moving ones may be (``sensing.tracking.predicted_scan``); without it the planner
treats each scan as standing still, as the paper does.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
import shapely

from agv_core.planning import approach, turn
from agv_core.planning.fallback import MAX_CHAINS
from agv_core.planning.footprint import body_circles
from agv_core.planning.halfplanes import union_test
from agv_core.planning.keep_out import KeepOut, MovingObstacle
from agv_core.planning.plan import Goal, Plan, PlanningState
from agv_core.planning.planner import Planner
from agv_core.planning.room import BrakingRoom
from agv_core.planning.settings import Mode, PlannerSettings, Weights
from agv_core.planning.solver_cache import SolverCache
from agv_core.plant.background import compile_plant_in_background
from agv_core.plant.driver import Driver, Reference
from agv_core.plant.params import PlantParams
from agv_core.plant.plant import Plant, PlantInputs, PlantState
from agv_core.regions.processor import process, safe_area
from agv_core.regions.sequences import direction_score, shortest_paths
from agv_core.regions.settings import RegionSettings
from agv_core.regions.turn_corridor import corridor
from agv_core.regions.types import RegionSequence, SafeRegion, SubRegion
from agv_core.sensing.dropout import fill_dropouts
from agv_core.sensing.lidar import ObstacleSet, Scan, scan
from agv_core.sensing.tracking import (
    Track,
    Tracker,
    TrackingSettings,
    predicted_scan,
    widening,
)
from agv_core.sim.scenario import Scenario
from agv_core.sim.trace import STEP_COLUMNS, ReplanRecord, Trace, summary
from agv_core.sim.truck import vehicle_region_settings
from agv_core.sim.world import World, footprint
from agv_core.vehicle.params import VehicleParams

Outcome = Literal["running", "reached", "collision", "lift_off", "timeout", "stuck"]
STOPPED_SPEED = 0.3
STUCK_TIME = 2.0  # [s]: stood this long with the planner falling back, the run is stuck
SLOWER_SPEEDS = (0.75, 0.5, 0.3)
POCKET_DEPTH_TOL = 5.0  # [m]: closed sub-regions this close to the deepest count as as deep


_CACHES: dict[VehicleParams, SolverCache] = {}


def _nowhere(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.zeros(np.shape(np.atleast_1d(x)), dtype=bool)


def with_slower(region: SafeRegion, slower: SafeRegion, cap: int) -> SafeRegion:
    """``region`` (the scan partitioned at the current speed) with, after its own sequences and
    up to ``cap`` in all, those of ``slower`` (the same scan at a lower speed) that point better
    towards the goal than its best one (so none it has already: a sequence's score is its
    opening's direction); their openings count as feasible."""
    sequences = list(region.sequences)
    bar = max((q.score for q in sequences), default=-math.inf)
    for q in slower.sequences:
        if len(sequences) < cap and q.score > bar:
            sequences.append(q)
    ends = {q.opening for q in sequences}
    subs = tuple(
        replace(sub, feasible=sub.feasible or sub.index in ends) for sub in region.sub_regions
    )
    return replace(region, sub_regions=subs, sequences=tuple(sequences))


def _unit(target: tuple[float, float], region: SafeRegion) -> np.ndarray:
    """The unit vector from the region's sensor towards ``target``."""
    d = np.asarray(target, float) - np.array(region.sensor[:2])
    return d / max(float(np.hypot(*d)), 1e-9)


def _reach(sub: SubRegion, sensor: np.ndarray, toward: np.ndarray) -> float:
    """How far a sub-region reaches from the sensor along the unit vector ``toward``."""
    return float(np.max((sub.vertices - sensor) @ toward))


def with_pocket(region: SafeRegion, goal: tuple[float, float], cap: int) -> SafeRegion:
    """``region`` with a sequence into the closed sub-region (a triangle, bounded by a seen
    obstacle) that reaches farthest towards the goal, ranked first, if it reaches farther
    than the opening of every sequence offered (at most ``cap`` sequences in all).

    A gap whose far side is closed by another obstacle within the range leads to no opening:
    behind the first wall of a chicane the scan sees the second wall through the first gap, and
    the second gap hides behind the first wall. The sequence into that pocket lets the OCP plan
    to slow down in front of what it sees (its plan must end where the truck can stop before
    the far side, ``planning.planner.far_lines``) instead of choosing among openings that
    lead away. Of the closed sub-regions within POCKET_DEPTH_TOL of the deepest, the one
    with the fewest sub-regions to it, then the largest, is taken.
    """
    if region.first is None:
        return region
    sensor, toward = np.array(region.sensor[:2]), _unit(goal, region)
    subs = region.sub_regions
    bar = max((_reach(subs[q.opening], sensor, toward) for q in region.sequences), default=-np.inf)
    paths = shortest_paths([sub.neighbours for sub in subs], region.first)
    closed = {i: _reach(subs[i], sensor, toward) for i in paths if subs[i].kind != "opening"}
    if not closed or max(closed.values()) <= bar:
        return region
    deep = [i for i, r in closed.items() if r >= max(closed.values()) - POCKET_DEPTH_TOL]
    pocket = min(deep, key=lambda i: (len(paths[i]), -subs[i].area, i))
    score = direction_score(subs[pocket].centroid - sensor, toward)
    sequences = (RegionSequence(paths[pocket], score), *region.sequences)
    return replace(region, sequences=sequences[:cap])


def with_target(
    region: SafeRegion, target: tuple[float, float], tolerance: float, cap: int
) -> SafeRegion:
    """``region`` with, ranked first, the fewest-phase sequence into the sub-region nearest the
    target (the goal itself, not the aim point beyond it), if that sub-region lies within the
    goal's ``tolerance`` of it and no sequence offered passes through it (at most ``cap``
    sequences in all).

    The OCP aims at a point one LIDAR range beyond the target (``Simulation.goal``): a plan
    that ends 50 m ahead 2 m to one side is 0.02 m farther from it, so the sequences' end
    sub-regions decide on which side the truck passes the target. On a road that ends a
    little past the goal, the pocket (``with_pocket``) is the deepest closed sub-region, which
    may lie across the road from a target on the edge of the safe area: the truck passes the
    goal outside its tolerance and stops at the road's end. Of sub-regions as near, the one
    with the fewest sub-regions to it, then the largest, is taken."""
    if region.first is None:
        return region
    subs = region.sub_regions
    paths = shortest_paths([sub.neighbours for sub in subs], region.first)
    point = shapely.Point(*target)
    near = {i: shapely.Polygon(subs[i].vertices).distance(point) for i in paths}
    best = min(near.values())
    if best > tolerance:
        return region
    close = [i for i, d in near.items() if d <= best + 1e-6]
    i = min(close, key=lambda i: (len(paths[i]), -subs[i].area, i))
    if any(i in q.indices for q in region.sequences):
        return region
    score = direction_score(subs[i].centroid - np.array(region.sensor[:2]), _unit(target, region))
    sequences = (RegionSequence(paths[i], score), *region.sequences)
    return replace(region, sequences=sequences[:cap])


def with_corridor(
    region: SafeRegion, subs: tuple[SubRegion, ...], target: tuple[float, float], cap: int
) -> SafeRegion:
    """``region`` with the corridor ``subs`` towards ``target`` (``regions.turn_corridor``, indexed
    after the region's own sub-regions) added, and its sequence ranked first (at most ``cap``
    sequences in all)."""
    if not subs:
        return region
    sensor = np.array(region.sensor[:2])
    score = direction_score(subs[-1].centroid - sensor, _unit(target, region))
    sequence = RegionSequence(tuple(sub.index for sub in subs), score)
    return replace(
        region,
        sub_regions=(*region.sub_regions, *subs),
        sequences=(sequence, *region.sequences)[:cap],
    )


def braking_room(region: SafeRegion, cap: int = MAX_CHAINS) -> BrakingRoom:
    """Where a braking fallback may go: all of the region's sub-regions and, as chains to
    follow, the sequences, then the fewest-phase paths to the sub-regions that reach farthest
    from the sensor (``cap`` chains in all, none twice): with no sequence, or none the truck
    can still brake along, it follows the free corridor as far as the scan sees it."""
    subs = region.sub_regions
    chains = [seq.indices for seq in region.sequences]
    if region.first is not None:
        sensor = np.array(region.sensor[:2])
        paths = shortest_paths([sub.neighbours for sub in subs], region.first)
        reach = {i: float(np.max(np.hypot(*(subs[i].vertices - sensor).T))) for i in paths}
        for i in sorted(paths, key=lambda i: (-reach[i], i)):
            if len(chains) >= cap:
                break
            if paths[i] not in chains:
                chains.append(paths[i])
    return BrakingRoom.of(subs, [[subs[i] for i in chain] for chain in chains[:cap]])


def shared_cache(vehicle: VehicleParams) -> SolverCache:
    """One solver cache per vehicle for the whole process: a new run builds no solver again."""
    if vehicle not in _CACHES:
        _CACHES[vehicle] = SolverCache(vehicle)
    return _CACHES[vehicle]


@dataclass(frozen=True)
class Frame:
    """A snapshot of the loop after a cycle (immutable: safe to hand to a drawing thread)."""

    t: float
    t_start: float  # when the cycle scanned and planned
    state: PlantState
    scan: Scan
    region: SafeRegion
    plan: Plan
    outcome: Outcome
    clearance: float
    tracks: tuple[Track, ...] = ()  # the objects tracked in this cycle's scan


class Simulation:
    """One run of a scenario in one mode; ``cycle()`` advances one replanning period."""

    def __init__(
        self,
        scenario: Scenario,
        mode: Mode = "variable",
        *,
        plant_params: PlantParams | None = None,
        planner_settings: PlannerSettings | None = None,
        region_settings: RegionSettings | None = None,
        track_motion: bool = True,
        tracking: TrackingSettings | None = None,
    ) -> None:
        if mode not in ("variable", "constant"):
            raise ValueError(f"mode must be 'variable' or 'constant', got {mode!r}")
        self.scenario = scenario
        self.mode: Mode = mode
        settings = replace(scenario.planner_settings(planner_settings), mode=mode)
        self.plant = Plant(plant_params, codegen=settings.codegen)
        if settings.codegen == "background" and not self.plant.compiled:
            compile_plant_in_background(shared_cache(self.plant.params.vehicle).libraries,
                                        self.plant.params)  # fmt: skip
        self.vehicle = self.plant.params.vehicle
        self.planner = Planner(settings, self.vehicle, cache=shared_cache(self.vehicle))
        self.planner.warm_up()
        self.region_settings = scenario.region_settings(
            vehicle_region_settings(self.vehicle, region_settings)
        )
        self.driver = Driver(self.vehicle)
        self.world = scenario.world()
        self.track_motion = track_motion
        self.tracker = Tracker(tracking)
        self.reset()

    # -- state ------------------------------------------------------------------------------
    def reset(self) -> None:
        s = self.scenario.start
        self.plant.reset(s.x, s.y, s.psi, s.speed)
        self.driver.reset()
        self.planner.reset()
        self.trace = Trace()
        self.outcome: Outcome = "running"
        self.time_to_goal: float | None = None
        self.frame: Frame | None = None
        self._obstacles = ObstacleSet.from_polygons(self.world.obstacles)
        self._last_inputs = PlantInputs()
        self._stalled = 0.0  # how long the truck has stood while the planner fell back [s]
        self.tracker.reset()

    def set_world(self, world: World) -> None:
        """Use new obstacles from the next scan on (the planner sees them only through it).

        An obstacle placed onto the truck ends the run as a collision at once.
        """
        self.world = world
        self._obstacles = ObstacleSet.from_polygons(world.obstacles)
        s = self.plant.state
        if self.outcome == "running" and world.at(s.t).colliding(
            footprint(s.front_x, s.front_y, s.psi, self.vehicle)
        ):
            self.outcome = "collision"

    def set_planner_settings(self, settings: PlannerSettings) -> None:
        """New weights, U_threshold, ... from the next replan on (no solver is rebuilt)."""
        self.planner.settings = replace(settings, mode=self.mode)

    @property
    def t(self) -> float:
        return self.plant.state.t

    @property
    def goal(self) -> Goal:
        """The goal the planner aims at now (``planning.approach.aim``): a point one step
        range (``step_settings.R_lidar``) beyond the target, the target itself once the truck
        has passed it."""
        s = self.plant.state
        return approach.aim(self.scenario.goal, s.front_x, s.front_y, s.psi, self.step_settings)

    @property
    def step_settings(self) -> PlannerSettings:
        """The settings the next plan is solved with: the weights of the final approach
        (``planning.approach.weights``), a sharp turn's speed and range
        (``planning.turn.settings_for``)."""
        s = self.plant.state
        target = self.scenario.goal
        settings = turn.settings_for(target, s.front_x, s.front_y, s.psi, self.planner.settings)
        weights = approach.weights(target, s.front_x, s.front_y, s.psi, settings)
        return replace(settings, weights=weights)

    @property
    def weights(self) -> Weights:
        """The cost weights the next plan is solved with (``planning.approach.weights``)."""
        return self.step_settings.weights

    # -- one cycle ---------------------------------------------------------------------------
    def cycle(self, on_step: Callable[[PlantState], None] | None = None) -> Frame:
        """Scan, partition, plan, and execute ``t_exec`` seconds (or until the run ends)."""
        if self.outcome != "running":
            return self.frame
        state = self.plant.state
        sensed = self._scan(state)
        perceived = self._perceived(sensed)
        predicted, tracks = self._predicted(perceived, state)
        region = self._partition(predicted, max(state.u, 0.0))
        keep_out = None if predicted is perceived else self._keep_out(perceived, state.t)
        plan = self._plan(state, region, keep_out)
        self._record_replan(plan)
        self._execute(plan, on_step)
        # a moving track kept out of view still sweeps the predicted scan (``_predicted``)
        waiting = self.track_motion and any(
            track.moving(self.tracker.settings) for track in self.tracker.tracks
        )
        stopped = self.plant.state.u < STOPPED_SPEED and plan.is_fallback and not waiting
        self._stalled = self._stalled + self.planner.settings.t_exec if stopped else 0.0
        if self.outcome == "running" and self._stalled >= STUCK_TIME - 1e-9:
            self.outcome = "stuck"
        self.frame = Frame(
            self.t,
            state.t,
            self.plant.state,
            sensed,
            region,
            plan,
            self.outcome,
            self.trace.rows[-1][STEP_COLUMNS.index("clearance")],
            tracks,
        )
        return self.frame

    def run(self, progress: Callable[[Frame], None] | None = None) -> dict[str, object]:
        """Cycle until the run ends; returns the summary (see ``trace.summary``)."""
        start = time.perf_counter()
        while self.outcome == "running":
            frame = self.cycle()
            if progress is not None:
                progress(frame)
        return self.summary(time.perf_counter() - start)

    def summary(self, wall_time: float) -> dict[str, object]:
        return summary(
            self.trace,
            self.scenario.name,
            self.mode,
            self.outcome,
            self.time_to_goal,
            wall_time,
            self.planner.settings.budget,
        )

    # -- parts ------------------------------------------------------------------------------
    def _scan(self, state: PlantState) -> Scan:
        """The LIDAR's scan from the planning point, of the obstacles where they are now."""
        obstacles = self._obstacles
        if self.world.moving:
            obstacles = ObstacleSet.from_polygons(self.world.at(state.t).obstacles)
        pose = (state.front_x, state.front_y, state.psi)
        return scan(pose, obstacles, self.scenario.lidar, index=len(self.trace.replans))

    def _predicted(self, perceived: Scan, state: PlantState) -> tuple[Scan, tuple[Track, ...]]:
        """With ``track_motion``: the scan's objects tracked, and the scan shortened to where
        the moving ones may be when the truck gets there (``predicted_scan``; the truck
        accelerates up to U_threshold, or holds its speed in constant mode)."""
        if not self.track_motion:
            return perceived, ()
        tracks = self.tracker.update(perceived, state.t)
        U = max(state.u, 0.0)
        top = max(self.planner.settings.U_threshold if self.mode == "variable" else U, U)
        kept = self.tracker.tracks  # also the moving ones out of view, predicted to state.t
        return predicted_scan(perceived, kept, U, top, self.tracker.settings, state.t), tracks

    def _keep_out(self, perceived: Scan, t: float) -> KeepOut:
        """The moving tracks predicted from ``t`` on, and the safe area of the scan before the
        sweeps (``keep_out.KeepOut``): a plan that leaves the swept region may still keep out
        of both at each of its times. The widening is the sweeps' (``tracking.widening``),
        and grows by ``keep_out_spread`` per second ahead; the body is covered as by the
        body footprint (``body_circles`` circles)."""
        s = self.tracker.settings
        moving = tuple(
            MovingObstacle(track.at(t).points, track.velocity, widening(track, t, s))
            for track in self.tracker.tracks
            if track.moving(s)
        )
        return KeepOut(
            moving,
            safe_area(perceived, self.region_settings),
            body_circles(self.vehicle, self.planner.settings.body_circles),
            self.region_settings.margin_buffer,
            s.keep_out_spread,
            self.planner.settings.max_region_violation,
        )

    def _perceived(self, sensed: Scan) -> Scan:
        """The scan the region processor reads: with dropped returns filled where the gap they
        leave is narrower than the truck with its margins (``fill_dropouts``)."""
        if self.scenario.lidar.dropout == 0.0:
            return sensed
        return fill_dropouts(sensed, 2.0 * self.region_settings.margin)

    def _partition(self, sensed: Scan, U: float) -> SafeRegion:
        """The safe region with the openings feasible at speed U (paper section 2).

        The variable-speed planner can slow down, so while fewer than ``max_sequences``
        sequences lead to openings feasible at U, it is also offered those feasible at 0.75,
        0.5 and 0.3 U that point better towards the goal (``with_slower``), ranked after them
        (the OCP's lift-off and envelope constraints then decide whether braking into one of
        them works); and, first, the sequence into the closed sub-region that reaches farthest
        towards the goal, if it reaches farther than all their openings (``with_pocket``);
        and, before all, the sequence into the sub-region at the target, once one lies within
        the goal's tolerance of it and no sequence passes through it (``with_target``). During
        a sharp turn (``planning.turn``), and near the target on the final approach, the
        corridor towards the target comes first of all (``with_corridor``).
        """
        goal = (self.goal.x, self.goal.y)
        previous = self.planner.previous
        accel = 0.0 if previous is None or self.mode == "constant" else previous.carry_over()[1]
        region = process(sensed, self.region_settings, goal=goal, speed=U, accel=accel)
        if self.mode == "constant":
            return region
        for f in SLOWER_SPEEDS:
            if len(region.sequences) >= self.region_settings.max_sequences:
                break
            slower = process(sensed, self.region_settings, goal=goal, speed=U * f, accel=accel)
            region = with_slower(region, slower, self.region_settings.max_sequences)
        region = with_pocket(region, goal, self.region_settings.max_sequences)
        g = self.scenario.goal
        cap = self.region_settings.max_sequences
        region = with_target(region, (g.x, g.y), g.tolerance, cap)
        s = self.plant.state
        if not self._corridor_wanted(s):
            return region
        area = safe_area(sensed, self.region_settings)
        subs = corridor(area, (s.front_x, s.front_y), (g.x, g.y), len(region.sub_regions))
        return with_corridor(region, subs, (g.x, g.y), cap)

    def _corridor_wanted(self, s: PlantState) -> bool:
        """Whether to offer the corridor towards the target (``regions.turn_corridor``): during
        a sharp turn (``planning.turn``), and on the final approach within
        ``approach.CORRIDOR_RANGE`` of the target, where the fan of the partition puts off a
        move across the lane to a plan's far end."""
        g, settings = self.scenario.goal, self.planner.settings
        if turn.turning(g, s.front_x, s.front_y, s.psi, settings) is not None:
            return True
        near = math.hypot(g.x - s.front_x, g.y - s.front_y) < approach.CORRIDOR_RANGE
        return near and approach.on_final_approach(g, s.front_x, s.front_y, s.psi, settings)

    def _plan(self, state: PlantState, region: SafeRegion, keep_out: KeepOut | None) -> Plan:
        previous = self.planner.previous
        if previous is None:
            U0 = self.scenario.start.speed if self.mode == "constant" else state.u
            initial = PlanningState.first(
                state.front_x, state.front_y, state.psi, U0, state.v, state.r, state.delta
            )
        else:
            initial = PlanningState.measured(
                state.front_x, state.front_y, state.psi, state.u, state.v, state.r, previous
            )
        if self.mode == "constant":
            initial = replace(initial, U_carry=self.scenario.start.speed, a_x_carry=0.0)
        sequences = [[region.sub_regions[i] for i in seq.indices] for seq in region.sequences]
        labels = [seq.indices for seq in region.sequences]
        closed = [region.sub_regions[seq.opening].kind != "opening" for seq in region.sequences]
        # With no way on (no feasible opening) the rest of the previous plan leads nowhere: brake.
        safe = union_test(region.sub_regions) if sequences else _nowhere
        return self.planner.plan(
            initial, sequences, self.goal, safe_region=safe, labels=labels, closed=closed,
            room=braking_room(region), keep_out=keep_out, settings=self.step_settings,
        )  # fmt: skip

    def _execute(self, plan: Plan, on_step: Callable[[PlantState], None] | None) -> None:
        t0 = self.t
        c = plan.commands
        reference = Reference(c.t + t0, c.delta_f, c.U, c.a_x)
        dt = self.plant.params.control_period
        for _ in range(round(self.planner.settings.t_exec / dt)):
            state = self.plant.state
            if self.mode == "constant":
                delta_f = reference.at(state.t)[0]
                inputs = self.driver.cruise(self.scenario.start.speed, delta_f, state, dt)
            else:
                inputs = self.driver.follow(reference, state.t, state, dt)
            self._last_inputs = inputs
            new = self.plant.step(inputs)
            self._record_step(new, inputs)
            if on_step is not None:
                on_step(new)
            if self.outcome != "running":
                return

    def _record_step(self, s: PlantState, inputs: PlantInputs) -> None:
        body = footprint(s.front_x, s.front_y, s.psi, self.vehicle)
        world = self.world.at(s.t)
        clearance = world.clearance(body)
        self.trace.rows.append(
            (
                s.t,
                s.front_x,
                s.front_y,
                s.psi,
                s.u,
                s.v,
                s.r,
                s.delta,
                inputs.throttle,
                inputs.brake,
                *s.F_z_min,
                s.a_x,
                s.a_y,
                clearance,
                s.gear,
                len(self.trace.replans) - 1,
            )
        )
        g = self.scenario.goal
        if world.colliding(body):
            self.outcome = "collision"
        elif s.lifted_off:
            self.outcome = "lift_off"
        elif math.hypot(s.front_x - g.x, s.front_y - g.y) <= g.tolerance:
            self.outcome = "reached"
            self.time_to_goal = s.t
        elif s.t >= self.scenario.max_time - 1e-9:
            self.outcome = "timeout"

    def _record_replan(self, plan: Plan) -> None:
        best = plan.best
        self.trace.replans.append(
            ReplanRecord(
                t=self.t,
                step_time_s=plan.step_time_s,
                step_work_s=plan.step_work_s,
                candidates=len(plan.candidates),
                succeeded=sum(c.success for c in plan.candidates),
                chosen=None if best is None else best.sequence,
                is_fallback=plan.is_fallback,
                reason=plan.reason,
                cost=float("nan") if best is None else best.cost,
                iterations=0 if best is None else best.iterations,
                T_p=plan.trajectory.T_p,
                U_end=float(plan.trajectory.U[-1]),
            )
        )


__all__ = ["Frame", "Outcome", "Simulation"]
