"""The background simulation thread of the web planner and the snapshots it publishes.

The runner owns the ``Simulation``. GUI callbacks never touch it: they ``post`` a change that the
runner applies between cycles. A field edit is checked first: the field is always one the
scenario loader accepts. The runner keeps about one replanning cycle of plant states ahead
of what is shown; ``view(now)`` gives the display thread the truck's pose at the current display
time (interpolated between plant steps) and the newest cycle's frame, so the scene keeps moving
while the planner solves. Nothing that a posted change raises stops the thread: the error is
reported to the change's own ``on_error`` (the tab that asked for it) or the runner's, and the
run goes on.
"""

from __future__ import annotations

import bisect
import math
import queue
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, replace

from agv_core.planning.settings import PlannerSettings
from agv_core.plant.plant import PlantState
from agv_core.sim.closed_loop import Frame, Simulation
from agv_core.sim.scenario import Scenario, ScenarioError, dumps, parse
from agv_core.sim.world import footprint
from app.archive import RunCopy
from app.memory import release_freed_memory
from app.timeline import MAX_RECORDS, Baseline, Record, baseline_of, record, states_until
from app.why import candidate_cost

Change = Callable[[Simulation], None]
OnError = Callable[[str], None]
LOOKAHEAD_S = 0.5
HISTORY_S = 30.0  # plant states kept for the live plots
PATH_STEP_S = 0.1  # the driven path keeps a point this often
KEPT_FRAMES = 3
# The web planner compiles the NLP functions in a background process while the interpreted ones
# serve (agv_core.codegen); the plans are the same either way (docs/decisions.md).
WEB_PLANNER = PlannerSettings(codegen="background")
TRUCK_CHECK_EVERY = 5  # an edit is checked against every 5th buffered plant state (0.1 s)
TRIM_EVERY_S = 10.0  # wall seconds between handing freed heap memory back (app.memory)


@dataclass(frozen=True)
class View:
    """What the display thread draws at one instant."""

    t: float
    state: PlantState
    pose: tuple[float, float, float, float, float, float]  # X, Y, z, roll, pitch, yaw at t
    frame: Frame | None
    outcome: str
    playing: bool
    lagging: bool
    path: tuple[tuple[float, float], ...]
    history: tuple[PlantState, ...]
    scenario: Scenario
    mode: str
    settings: PlannerSettings
    cycle: int
    replay: bool = False  # a recorded cycle shown by the Timeline, not the live run
    baseline: Baseline | None = None
    time_to_goal: float | None = None
    run: int = 0  # which run of this server (Reset, Mode and loads start a new one)
    record: Record | None = None  # the recorded cycle whose frame is shown


class Runner:
    """Steps planner and plant paced to the wall clock, one cycle ahead of the display."""

    def __init__(
        self,
        scenario: Scenario,
        mode: str = "variable",
        on_error: Callable[[str], None] | None = None,
    ) -> None:
        self._queue: queue.Queue[tuple[Change, OnError | None]] = queue.Queue()
        self._lock = threading.Lock()
        self._on_error = on_error or (lambda message: None)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.playing = False
        self.speed = 1.0
        self.scenario = scenario
        self.sim = Simulation(scenario, mode, planner_settings=WEB_PLANNER)
        self.baseline: Baseline | None = None  # kept across runs until replaced
        self.run = 0  # counts the runs: each _restart_timeline starts one
        self._restart_timeline()

    # -- thread -----------------------------------------------------------------------------
    def start(self) -> None:
        self._thread = threading.Thread(target=self._loop, name="agv-runner", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)

    def post(self, change: Change, on_error: OnError | None = None) -> None:
        """Apply ``change(sim)`` on the runner thread before its next cycle.

        An error it raises goes to ``on_error`` (default: the runner's).
        """
        self._queue.put((change, on_error))

    def _loop(self) -> None:
        trimmed = time.perf_counter()
        while not self._stop.is_set():
            self._apply_changes()
            if self._wants_cycle():
                self._run_cycle()
            else:
                self._stop.wait(0.01)
            if time.perf_counter() - trimmed > TRIM_EVERY_S:
                release_freed_memory()
                trimmed = time.perf_counter()

    def _apply_changes(self) -> None:
        while True:
            try:
                change, on_error = self._queue.get_nowait()
            except queue.Empty:
                return
            try:
                change(self.sim)
            except Exception as exc:  # a bad change is reported, never fatal
                self._report(exc, on_error)

    def _report(self, exc: BaseException, on_error: OnError | None = None) -> None:
        traceback.print_exception(exc)
        (on_error or self._on_error)(f"{type(exc).__name__}: {exc}")

    def _wants_cycle(self) -> bool:
        if self.sim.outcome != "running":
            return False
        with self._lock:
            if self._step_requested:
                return True
            return (
                self.playing
                and self._buffer_end() - self._display_t(time.perf_counter()) < LOOKAHEAD_S
            )

    def _run_cycle(self) -> None:
        with self._lock:
            stepped, self._step_requested = self._step_requested, False
        states: list[PlantState] = []
        sim = self.sim
        # What the cycle's candidates are scored with: the planner's aim point and weights now.
        goal, weights, vehicle = sim.goal, sim.weights, sim.planner.vehicle
        try:
            frame = sim.cycle(on_step=states.append)
        except KeyboardInterrupt:  # Ctrl-C arrived during a solve: the server is stopping
            self._stop.set()
            return
        except Exception as exc:  # the planner never raises; anything else is reported
            self._report(exc)
            with self._lock:
                self.playing = False
            return
        costs = tuple(candidate_cost(c, goal, weights, vehicle) for c in frame.plan.candidates)
        with self._lock:
            self._records.append(record(self._cycles, frame, states, costs))
            self._states.extend(states)
            self._times.extend(s.t for s in states)
            self._frames = [*self._frames[-(KEPT_FRAMES - 1) :], frame]
            self._forget(self._display_t(time.perf_counter()))
            self._cycles += 1
            if stepped and not self.playing:  # Step shows its cycle; a paused lookahead not
                self._anchor(self._buffer_end())

    # -- timeline ---------------------------------------------------------------------------
    def _restart_timeline(self) -> None:
        start = self.sim.plant.state
        self._states: list[PlantState] = [start]
        self._times: list[float] = [start.t]
        self._frames: list[Frame] = []
        self._path: list[tuple[float, float]] = [(start.front_x, start.front_y)]
        self._path_t = start.t
        self._cycles = 0
        self.run += 1
        self._run_started = time.perf_counter()
        self._records: deque[Record] = deque(maxlen=MAX_RECORDS)
        self.replaying: int | None = None  # the record the Timeline shows, None: live
        self._step_requested = False
        self._anchor_wall = time.perf_counter()
        self._anchor_t = start.t

    def _forget(self, shown_t: float) -> None:
        """Drop plant states older than the plots show, keeping the driven path (thinned)."""
        for state in self._states:
            if state.t > self._path_t + PATH_STEP_S and state.t <= shown_t:
                self._path.append((state.front_x, state.front_y))
                self._path_t = state.t
        cut = bisect.bisect_left(self._times, shown_t - HISTORY_S) - 1
        if cut > 0:
            del self._states[:cut]
            del self._times[:cut]

    def _buffer_end(self) -> float:
        return self._times[-1]

    def _anchor(self, t: float) -> None:
        self._anchor_wall, self._anchor_t = time.perf_counter(), t

    def _display_t(self, now: float) -> float:
        if not self.playing:
            return min(self._anchor_t, self._buffer_end())
        return self._anchor_t + (now - self._anchor_wall) * self.speed

    def _pose(self, i: int, t: float) -> tuple[float, float, float, float, float, float]:
        """The sprung mass's pose at time t, linear between the plant steps around it."""
        a = self._states[i]
        b = self._states[min(i + 1, len(self._states) - 1)]
        span = b.t - a.t
        w = 0.0 if span <= 0 else min(max((t - a.t) / span, 0.0), 1.0)
        dpsi = math.atan2(math.sin(b.psi - a.psi), math.cos(b.psi - a.psi))
        return (
            a.X + w * (b.X - a.X),
            a.Y + w * (b.Y - a.Y),
            a.z_s + w * (b.z_s - a.z_s),
            a.phi + w * (b.phi - a.phi),
            a.theta + w * (b.theta - a.theta),
            a.psi + w * dpsi,
        )

    def keep_baseline(self) -> Baseline:
        """Keep this run (as recorded so far) as the baseline that later runs are drawn with."""
        with self._lock:
            sim = self.sim
            self.baseline = baseline_of(
                self._records,
                self._path[0],
                sim.scenario.name,
                sim.mode,
                sim.outcome,
                sim.time_to_goal,
            )
            return self.baseline

    def clear_baseline(self) -> bool:
        """Forget the kept baseline (later runs are drawn alone); False if none was kept."""
        with self._lock:
            kept, self.baseline = self.baseline is not None, None
            return kept

    @property
    def settings(self) -> PlannerSettings:
        """The planner's settings as the runner thread last set them (its current run's)."""
        with self._lock:
            return self.sim.planner.settings

    def records(self) -> tuple[Record, ...]:
        """The recorded cycles of this run, oldest first (at most MAX_RECORDS)."""
        with self._lock:
            return tuple(self._records)

    def record_of(self, run: int, index: int) -> Record | None:
        """Cycle ``index`` of run ``run`` if it is still recorded, else None."""
        with self._lock:
            if run != self.run:
                return None
            return next((r for r in reversed(self._records) if r.index == index), None)

    def show_record(self, k: int | None) -> None:
        """Pause and show record ``k`` (0: the oldest kept), or go back to live (None).

        ValueError for a record that is not kept (the Timeline checks first)."""
        with self._lock:
            if k is not None and not 0 <= k < len(self._records):
                raise ValueError(f"no record {k} (there are {len(self._records)})")
            if k is not None and self.playing:
                self._anchor(min(self._display_t(time.perf_counter()), self._buffer_end()))
                self.playing = False
            self.replaying = k

    def _replay_view(self, k: int) -> View:
        r = self._records[k]
        first = r.states[0] if r.states else r.frame.state
        shown = [*states_until(self._records, k - 1), first]  # up to the truck as shown
        path = [self._path[0], *((s.front_x, s.front_y) for s in shown)]
        return View(
            t=r.t,
            state=first,
            pose=(first.X, first.Y, first.z_s, first.phi, first.theta, first.psi),
            frame=r.frame,
            outcome=r.frame.outcome,
            playing=False,
            lagging=False,
            path=tuple(path),
            history=tuple(s for s in shown if s.t >= r.t - HISTORY_S),
            scenario=self.scenario,
            mode=self.sim.mode,
            settings=self.sim.planner.settings,
            cycle=r.index,
            replay=True,
            baseline=self.baseline,
            run=self.run,
            record=r,
        )

    def view(self, now: float | None = None) -> View:
        """The scene at wall time ``now``: pose interpolated, the newest frame already reached;
        or the recorded cycle the Timeline shows."""
        now = time.perf_counter() if now is None else now
        with self._lock:
            if self.replaying is not None and self.replaying < len(self._records):
                return self._replay_view(self.replaying)
            wanted = self._display_t(now)
            end = self._buffer_end()
            lagging = self.playing and wanted > end and self.sim.outcome == "running"
            t = min(wanted, end)
            if lagging:
                self._anchor(end)
            elif self.playing and wanted >= end and self.sim.outcome != "running":
                self._anchor(end)  # the run is over and shown to its end: Play is offered again
                self.playing = False
            i = bisect.bisect_right(self._times, t) - 1
            state = self._states[max(i, 0)]
            pose = self._pose(max(i, 0), t)
            frame = next((f for f in reversed(self._frames) if f.t_start <= t + 1e-9), None)
            shown = self._states[: max(i, 0) + 1]
            path = [*self._path, (state.front_x, state.front_y)]
            view = View(
                t=t,
                state=state,
                pose=pose,
                frame=frame,
                outcome=self.sim.outcome if t >= end - 1e-9 else "running",
                playing=self.playing,
                lagging=lagging,
                path=tuple(path),
                history=tuple(shown),
                scenario=self.scenario,
                mode=self.sim.mode,
                settings=self.sim.planner.settings,
                cycle=self._cycles,
                baseline=self.baseline,
                time_to_goal=self.sim.time_to_goal if t >= end - 1e-9 else None,
                run=self.run,
                record=next((r for r in reversed(self._records) if r.frame is frame), None),
            )
        return view

    # -- controls (called from GUI threads) -------------------------------------------------
    def play(self) -> None:
        with self._lock:
            self.replaying = None
            if not self.playing:
                self._anchor(min(self._anchor_t, self._buffer_end()))
                self.playing = True

    def pause(self, at: float | None = None) -> None:
        """Stop the display where it is, or back at time ``at`` if it has passed it."""
        with self._lock:
            if self.playing:
                shown = min(self._display_t(time.perf_counter()), self._buffer_end())
                self._anchor(shown if at is None else min(shown, at))
                self.playing = False

    def step(self) -> None:
        """Pause, show everything computed so far, and run one more replanning cycle."""
        self.pause()
        with self._lock:
            self.replaying = None
            self._anchor(self._buffer_end())
            self._step_requested = True

    def set_speed(self, speed: float) -> None:
        with self._lock:
            self._anchor(min(self._display_t(time.perf_counter()), self._buffer_end()))
            self.speed = speed

    def reset(
        self, mode: str | None = None, play: bool = False, on_error: OnError | None = None
    ) -> None:
        """Start over on the current field (paused unless ``play``); keeps the GUI's settings."""

        def apply(sim: Simulation) -> None:
            new = Simulation(self.scenario, mode or sim.mode, planner_settings=WEB_PLANNER)
            self._replace_sim(new, sim.planner.settings)
            if play:
                self.play()

        self.post(apply, on_error)

    def load(
        self, scenario: Scenario, on_error: OnError | None = None, mode: str | None = None
    ) -> None:
        """Switch to another scenario (its own settings), paused at its start; in ``mode``, or
        the current one."""

        def apply(sim: Simulation) -> None:
            new = Simulation(scenario, mode or sim.mode, planner_settings=WEB_PLANNER)
            with self._lock:
                self.scenario = scenario
            self._replace_sim(new, None)

        self.post(apply, on_error)

    def _replace_sim(self, new: Simulation, settings: PlannerSettings | None) -> None:
        if settings is not None:
            new.set_planner_settings(replace(settings, mode=new.mode))
        with self._lock:
            self.sim = new
            self.scenario = new.scenario
            self.playing = False
            self._restart_timeline()

    def copy_run(self, then: Callable[[RunCopy], None], on_error: OnError | None = None) -> None:
        """``then(a copy of the run)`` on a thread of its own, the copy taken between cycles."""

        def apply(sim: Simulation) -> None:
            copy = RunCopy(
                scenario=sim.scenario,
                mode=sim.mode,
                outcome=sim.outcome,
                time_to_goal=sim.time_to_goal,
                budget=sim.planner.settings.budget,
                wall_time=time.perf_counter() - self._run_started,
                rows=tuple(sim.trace.rows),
                replans=tuple(sim.trace.replans),
            )

            def build() -> None:
                try:
                    then(copy)
                except Exception as exc:  # reported to the tab that asked
                    self._report(exc, on_error)

            threading.Thread(target=build, name="agv-archive", daemon=True).start()

        self.post(apply, on_error)

    def edit_field(self, edit: Callable[[Scenario], Scenario]) -> Scenario:
        """Change the obstacles (``edit`` maps the field to a new one); seen at the next scan.

        Raises ScenarioError, and changes nothing, when the scenario loader would refuse the
        edited field (``loadable``) or when an obstacle would touch the truck where it is now
        (shown or already simulated ahead); ``edit`` may raise to refuse, too. Returns the
        field as it was before.
        """
        with self._lock:
            field = loadable(edit(self.scenario))
            shown = bisect.bisect_right(self._times, self._display_t(time.perf_counter())) - 1
            trucks = [*self._states[max(shown, 0) :: TRUCK_CHECK_EVERY], self.sim.plant.state]
            world = field.world()
            for state in trucks:  # a moving obstacle: where it is when the truck is there
                hit = world.at(state.t).colliding(
                    footprint(state.front_x, state.front_y, state.psi, self.sim.vehicle)
                )
                if hit:
                    raise ScenarioError(
                        "the edited field", f"obstacles[{hit[0]}]", "it would be on the truck"
                    )
            before, self.scenario = self.scenario, field
        self.post(lambda sim: sim.set_world(world))
        return before

    def change_settings(
        self,
        change: Callable[[PlannerSettings], PlannerSettings],
        on_error: OnError | None = None,
    ) -> None:
        """Give the planner ``change(its settings)`` before the next cycle, read then: a load
        or reset queued before it is applied first."""
        self.post(lambda sim: sim.set_planner_settings(change(sim.planner.settings)), on_error)


def loadable(scenario: Scenario) -> Scenario:
    """``scenario`` as the scenario loader reads it back from its file; ScenarioError if the
    loader would refuse it (so Download always writes a file that loads)."""
    return parse(dumps(scenario), "the edited field", scenario.name)
