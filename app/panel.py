"""The GUI: run controls, cost-weight sliders, field editing, a live readout and live plots.

Callbacks only post changes to the runner (never touch the simulation). A value a browser sends
is checked against what the server offers (the sliders' ranges, the dropdowns' options, the
buttons' labels), never against the element's own properties; a value outside them is put back
and refused. Every error becomes a notification for the tab whose action it was, so no GUI
action can stop the server.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
import viser
import viser.uplot
from viser._messages import GuiSliderMark

from agv_core.planning.plan import PRUNED
from agv_core.planning.settings import PlannerSettings
from app import style
from app.camera import CAMERA_MODES
from app.geometry import RAY_CHOICES
from app.legend import U_THRESHOLD_HINT, legend_html, weight_hint
from app.refusal import Notifier, Notify, RefusedError, guarded
from app.runner import Runner, View
from app.scene import EDIT_MODES
from app.timeline import Record, describe

PLOT_WINDOW_S = 30.0
PLOT_HZ = 2.0  # plot updates a second (each sends the whole window)
PLOT_EVERY = 5  # plot every 5th plant step (0.1 s)
MODES = ("variable", "constant")
RUN_BUTTONS = ("Play", "Pause", "Step", "Reset")
RESIZE_BUTTONS = ("Shrink", "Grow")
SPEED_RANGE = (0.25, 4.0, 0.25)  # playback speed: low, high, step
U_THRESHOLD_RANGE = (5.0, 29.0, 0.5)
SPEED_HINT = (
    "Simulated seconds per wall-clock second: 2 plays the run twice as fast, as far as the "
    "planner keeps up (the readout says when it does not). Default 1."
)
RAYS_HINT = (
    "some: every 8th ray, and a dot where a ray hits; all: every ray; hits: the rays that hit; "
    "off: none"
)
EDIT_HINT = (
    "off: obstacles cannot be dragged, moving ones move; move: drag an obstacle (where it is "
    "at t = 0) by its arrows or square; turn: turn it by its ring; velocity: drag the gizmo at "
    "its velocity arrow's tip (1 s of travel; a standing obstacle's is at its centre)"
)
CAMERA_HINT = (
    "Top view: the whole field from above (for editing); Chase: follow the truck, keeping "
    "your own orbit and zoom; Free: the camera stays where you leave it. For this tab only."
)
TIMELINE_HINT = (
    "Every recorded replanning cycle of this run (the newest 240): move left to see the truck, "
    "scan, sub-regions, candidates, plots and readout at that cycle; the right end is live. "
    "Marks: C collision, L lift-off, F fallback."
)
MARK_LETTERS = {"collision": "C", "lift_off": "L", "fallback": "F"}
MARKS_LISTED = 12
PLAY_HINT = "**Press Play** to start the run (or **Step** for one replanning cycle)."
SHORTCUTS = (  # (command, key as viser names it, key as the page shows it, what it does)
    ("Play / Pause", "space", "Space", "Play or Pause"),
    ("Step", "S", "S", "Step"),
    ("Reset", "R", "R", "Reset"),
)
KEYS_HELP = (
    "Keys: "
    + ", ".join(f"**{shown}** {does}" for _c, _k, shown, does in SHORTCUTS)
    + " (not while typing in a field); Ctrl+K lists them."
)
CLICK_HINT = "Click a candidate's trajectory in the scene for its cost terms."
NO_SELECTION = "Selected obstacle: none (click one)"


@dataclass(frozen=True)
class PanelActions:
    """What the panel's controls ask of the server (the runner's own controls aside).

    Each is called with a value the panel has checked against what it offers; a RefusedError
    it raises becomes a notification for the tab whose action it was.
    """

    choose: Callable[[str, Notify], None]  # a Scenario dropdown label
    upload: Callable[[str, bytes, Notify], bool]  # file name, content
    download: Callable[[viser.ClientHandle], None]  # the field, to that tab
    download_run: Callable[[viser.ClientHandle, Notify], None]  # the run, to that tab
    keep_baseline: Callable[[Notify], None]
    clear_baseline: Callable[[Notify], None]
    camera: Callable[[viser.ClientHandle, str], None]  # one of CAMERA_MODES, for that tab
    rays: Callable[[str], None]  # one of RAY_CHOICES
    edit_mode: Callable[[str], None]  # one of EDIT_MODES
    undo: Callable[[], None]
    add: Callable[[], None]
    resize: Callable[[bool], None]  # True: grow, False: shrink
    delete: Callable[[], None]


@dataclass(frozen=True)
class WeightSlider:
    """A slider over log10 of a weight of paper Eq. (26) or (31)."""

    name: str
    label: str
    low: float
    high: float


WEIGHT_SLIDERS = (
    WeightSlider("w_goal", "w_goal (s_T/s_0)", -3.0, 2.0),
    WeightSlider("w_psi", "w_psi (heading)", -5.0, 1.0),
    WeightSlider("w_t", "w_t (horizon T_p)", -4.0, 1.0),
    WeightSlider("w_I1", "w_I1 (lift-off I1)", -4.0, 2.0),
    WeightSlider("w_I2", "w_I2 (approach I2)", -8.0, -1.0),
    WeightSlider("w_I3", "w_I3 (effort I3)", -3.0, 2.0),
    WeightSlider("w_delta", "w_delta (steer)", -4.0, 1.0),
    WeightSlider("w_s", "w_s (steer rate)", -3.0, 2.0),
    WeightSlider("w_J", "w_J (jerk)", -5.0, 1.0),
)


def in_range(label: str, value: float, low: float, high: float) -> float:
    """``value`` if it is a number within [low, high]; RefusedError otherwise."""
    if isinstance(value, (int, float)) and math.isfinite(value) and low <= value <= high:
        return float(value)
    raise RefusedError("Value refused", f"{label}: {value!r} is not within {low:g}..{high:g}")


def one_of(label: str, value: object, offered: tuple[str, ...]) -> str:
    """``value`` if it is one of ``offered``; RefusedError otherwise."""
    if isinstance(value, str) and value in offered:
        return value
    raise RefusedError("Value refused", f"{label}: {str(value)[:60]!r} is not offered")


class Panel:
    """Every GUI handle of the server."""

    def __init__(
        self,
        server: viser.ViserServer,
        runner: Runner,
        actions: PanelActions,
        notifier: Notifier,
        scenarios: tuple[str, ...],
        current: str,
    ) -> None:
        self.server, self.runner, self.notifier = server, runner, notifier
        self._showing = False
        gui = server.gui
        with gui.add_folder("Run"):
            self.hint = gui.add_markdown(PLAY_HINT)
            buttons = gui.add_button_group("", RUN_BUTTONS)
            buttons.on_click(self._on(lambda n, e: self._run_button(e.target.value, n)))
            self.keys_help = gui.add_markdown(KEYS_HELP)
            self.shortcuts = self._shortcuts(gui)
            self.mode = gui.add_dropdown("Mode", MODES, initial_value=runner.sim.mode)
            self._checked(
                self.mode,
                lambda v: one_of("Mode", v, MODES),
                lambda n, v: None if self._showing else runner.reset(v, on_error=_as_error(n)),
            )
            keep = gui.add_button(
                "Keep as baseline",
                hint="Keep this run: later runs draw its path as a ghost, its speed in the speed "
                "plot, and the readout compares the times to goal",
            )
            keep.on_click(self._on(lambda n, _e: actions.keep_baseline(n)))
            clear = gui.add_button(
                "Clear baseline",
                hint="Forget the kept baseline: later runs are drawn alone",
            )
            clear.on_click(self._on(lambda n, _e: actions.clear_baseline(n)))
            run = gui.add_button(
                "Download run (.zip)",
                hint="This run's trace.csv, summary.json and figures.png, as agv simulate writes",
            )
            run.on_click(self._on(lambda n, e: actions.download_run(e.client, n)))
            self.speed = gui.add_slider("Playback speed", *SPEED_RANGE, 1.0, hint=SPEED_HINT)
            self._checked(
                self.speed,
                lambda v: in_range("Playback speed", v, *SPEED_RANGE[:2]),
                lambda _n, v: runner.set_speed(v),
            )
        with gui.add_folder("Timeline"):
            self.timeline = gui.add_slider(
                "Replanning cycle", 0, 1, 1, 0, disabled=True, hint=TIMELINE_HINT
            )
            self._timeline_n = 0
            self._checked(
                self.timeline,
                lambda v: _whole(in_range("Timeline", v, 0, self._timeline_n)),
                lambda _n, v: self._scrub(v),
            )
            self.timeline_note = gui.add_markdown("**live**")
            self.pause_on_events = gui.add_checkbox(
                "Pause on events",
                True,
                hint="Pause the run at a collision, a lift-off or a fallback",
            )
        with gui.add_folder("View"):
            camera = gui.add_button_group("Camera", CAMERA_MODES, hint=CAMERA_HINT)
            camera.on_click(
                self._on(
                    lambda _n, e: actions.camera(
                        e.client, one_of("Camera", e.target.value, CAMERA_MODES)
                    )
                )
            )
            self.camera = camera
            self.rays = gui.add_dropdown(
                "LIDAR rays", RAY_CHOICES, initial_value="some", hint=RAYS_HINT
            )
            self._checked(
                self.rays,
                lambda v: one_of("LIDAR rays", v, RAY_CHOICES),
                lambda _n, v: actions.rays(v),
            )
        with gui.add_folder("Legend", expand_by_default=False):
            self.legend = gui.add_html(legend_html())
        with gui.add_folder("Readout"):
            self.readout = gui.add_markdown("starting...")
        with gui.add_folder("Cost and speed threshold"):
            settings = runner.settings
            self.U_threshold = gui.add_slider(
                "U_threshold [m/s]", *U_THRESHOLD_RANGE, 5.0, hint=U_THRESHOLD_HINT
            )
            self.U_threshold.value = _snapped(settings.U_threshold, self.U_threshold)
            self._checked(
                self.U_threshold,
                lambda v: in_range("U_threshold", v, *U_THRESHOLD_RANGE[:2]),
                lambda n, _v: self._settings_changed(n),
            )
            gui.add_markdown("Weights are set as log10 (e.g. -2 means 0.01).")
            self.weights: dict[str, viser.GuiSliderHandle] = {}
            for w in WEIGHT_SLIDERS:
                value = getattr(settings.weights, w.name)
                handle = gui.add_slider(
                    f"log10 {w.label}",
                    w.low,
                    w.high,
                    0.1,
                    _clamped_log(value, w),
                    hint=weight_hint(w.name),
                )
                self._checked(
                    handle,
                    lambda v, w=w: in_range(f"log10 {w.name}", v, w.low, w.high),
                    lambda n, _v: self._settings_changed(n),
                )
                self.weights[w.name] = handle
        with gui.add_folder("Field"):
            self._choosing, self.current, self._scenario_lock = False, current, threading.RLock()
            self.edited: str | None = None  # the "NAME (edited)" label shown after an edit
            self._labels = scenarios
            self.edit = gui.add_dropdown(
                "Edit field", EDIT_MODES, initial_value="off", hint=EDIT_HINT
            )
            self._checked(
                self.edit,
                lambda v: one_of("Edit field", v, EDIT_MODES),
                lambda _n, v: actions.edit_mode(v),
            )
            self.scenario = gui.add_dropdown("Scenario", scenarios, initial_value=current)
            self.scenario.on_update(self._on(lambda n, _e: self._chosen(actions.choose, n)))
            upload = gui.add_upload_button("Upload scenario (.toml)", mime_type="*/*")
            upload.on_upload(
                self._on(lambda n, _e: actions.upload(upload.value.name, upload.value.content, n))
            )
            self.upload = upload
            download = gui.add_button("Download field (.toml)")
            download.on_click(self._on(lambda _n, e: actions.download(e.client)))
            undo = gui.add_button(
                "Undo last edit",
                hint="Take back the last move, turn, velocity, resize, "
                "addition or deletion (the newest 20, since the field was loaded)",
            )
            undo.on_click(self._on(lambda _n, _e: actions.undo()))
            add = gui.add_button("Add obstacle")
            add.on_click(self._on(lambda _n, _e: actions.add()))
            self.selected = gui.add_markdown(NO_SELECTION)
            resize = gui.add_button_group("Resize selected", RESIZE_BUTTONS)
            resize.on_click(
                self._on(
                    lambda _n, e: actions.resize(
                        one_of("Resize selected", e.target.value, RESIZE_BUTTONS) == "Grow"
                    )
                )
            )
            delete = gui.add_button("Delete selected obstacle")
            delete.on_click(self._on(lambda _n, _e: actions.delete()))
        with gui.add_folder("Why this plan", expand_by_default=False) as why:
            self.why = why
            self.candidates = gui.add_markdown("no replan yet")
            self._candidates_of: tuple[int, bool] | None = None
            self._clicked: dict[int, viser.GuiMarkdownHandle] = {}  # client id: its details
            self._clicked_lock = threading.Lock()
        with gui.add_folder("Plots"):
            self.plot_speed = _plot(
                gui,
                "Speed",
                [
                    ("U [m/s]", "red"),
                    ("baseline U [m/s]", _css(style.GHOST)),
                    ("planned U [m/s]", _css(style.TRAJECTORY_STYLE["chosen"][0])),
                ],
                "U [m/s]",
                # fixed: uPlot's autorange reads a series' first value, and the baseline's and
                # the plan's start with NaN (no data there), which blanked the whole plot
                y_range=style.SPEED_SCALE,
            )
            self.plot_steer = _plot(
                gui, "Steering angle", [("delta_f [deg]", "blue")], "delta_f [deg]"
            )
            self.plot_loads = _plot(
                gui,
                "Rear tire loads",
                [("F_zrl [N]", "green"), ("F_zrr [N]", "orange"), ("1000 N", "black")],
                "F_z [N]",
            )
        self._plotted = (-1.0, -1)

    # -- callbacks ----------------------------------------------------------------------------
    def _on(self, action: Callable[[Notify, object], None]) -> Callable[[object], None]:
        return guarded(self.notifier, action)

    def _checked(
        self,
        handle,
        check: Callable[[object], object],
        then: Callable[[Notify, object], None],
    ) -> None:
        """On an update of ``handle``: ``then(notify, value)`` with a value ``check`` accepts;
        any other value is put back to the last accepted one and refused."""
        accepted, putting_back, lock = [handle.value], [False], threading.RLock()

        def update(notify: Notify, _event) -> None:
            with lock:  # callbacks run on a thread pool; putting back calls this one again
                if putting_back[0]:
                    return
                try:
                    value = check(handle.value)
                except RefusedError:
                    putting_back[0] = True
                    try:
                        handle.value = accepted[0]
                    finally:
                        putting_back[0] = False
                    raise
                accepted[0] = value
                then(notify, value)

        handle.on_update(self._on(update))

    def _run_button(self, label: object, notify: Notify) -> None:
        label = one_of("Run", label, RUN_BUTTONS)
        if label == "Reset":
            self.runner.reset(on_error=_as_error(notify))
            return
        {"Play": self.runner.play, "Pause": self.runner.pause, "Step": self.runner.step}[label]()

    def _shortcuts(self, gui: viser.GuiApi) -> tuple[viser.CommandHandle, ...]:
        """viser's command palette commands with hotkeys: Space, S and R do what Play/Pause,
        Step and Reset do (the viser client ignores them while a text field has focus)."""
        commands = []
        for label, key, _shown, does in SHORTCUTS:
            command = gui.add_command(label, description=does, hotkey=key)
            command.on_trigger(self._on(lambda n, _e, label=label: self._shortcut(label, n)))
            commands.append(command)
        return tuple(commands)

    def _shortcut(self, label: str, notify: Notify) -> None:
        if label == "Play / Pause":
            label = "Pause" if self.runner.playing else "Play"
        self._run_button(label, notify)

    # -- a clicked candidate ------------------------------------------------------------------
    def show_candidate(self, client: viser.ClientHandle, text: str) -> None:
        """Show ``text`` (``candidate_details``) in the Why folder of ``client``'s tab only."""
        with self._clicked_lock:
            handle = self._clicked.get(client.client_id)
            if handle is not None:
                handle.content = text
                return
            with self.why:  # a tab's own element inside the shared folder (viser 1.1 allows)
                self._clicked[client.client_id] = client.gui.add_markdown(
                    text, order=self.candidates.order - 0.5
                )

    def forget_client(self, client_id: int) -> None:
        with self._clicked_lock:
            self._clicked.pop(client_id, None)

    def _chosen(self, choose: Callable[[str, Notify], None], notify: Notify) -> None:
        """A scenario was picked; a value not offered puts the dropdown back."""
        with self._scenario_lock:
            if self._choosing:
                return
            try:
                choose(self.scenario.value, notify)
            except Exception:
                edited = self.edited
                self.offer_scenarios(self._labels, self.current)
                if edited is not None:
                    self.show_edited()
                raise

    def offer_scenarios(self, labels: tuple[str, ...], current: str) -> None:
        """Show ``labels`` in the Scenario dropdown with ``current`` picked (picking nothing)."""
        with self._scenario_lock:  # setting the value calls _chosen on this thread
            self._choosing, self.current, self.edited, self._labels = True, current, None, labels
            try:
                self.scenario.options = labels
                self.scenario.value = current
            finally:
                self._choosing = False

    def show_edited(self) -> None:
        """Show "NAME (edited)" in the Scenario dropdown, so that picking NAME reloads it."""
        with self._scenario_lock:
            if self.edited is not None:
                return
            edited = f"{self.current} (edited)"
            while edited in self._labels:
                edited += "*"
            self._choosing = True
            try:
                self.scenario.options = (*self._labels, edited)
                self.scenario.value = edited
                self.edited = edited
            finally:
                self._choosing = False

    def show_selected(self, index: int | None) -> None:
        """Name the selected obstacle (its index in the field; None: nothing selected)."""
        self.selected.content = NO_SELECTION if index is None else f"Selected obstacle: {index}"

    def show_mode(self, mode: str) -> None:
        """Show a loaded scenario's own mode in the Mode dropdown (posting nothing)."""
        self._showing = True
        try:
            self.mode.value = mode
        finally:
            self._showing = False

    def planner_settings(self, base: PlannerSettings) -> PlannerSettings:
        """The settings the sliders show, on top of ``base``.

        A slider that still shows ``base``'s value (to its 0.1 step in log10) leaves that
        value as it is: moving the sliders to a loaded scenario's settings must not round them.
        """
        weights = {
            w.name: 10.0 ** self.weights[w.name].value
            for w in WEIGHT_SLIDERS
            if self.weights[w.name].value != _clamped_log(getattr(base.weights, w.name), w)
        }
        U_threshold = float(self.U_threshold.value)
        if U_threshold == _snapped(base.U_threshold, self.U_threshold):
            U_threshold = base.U_threshold
        return replace(base, U_threshold=U_threshold, weights=replace(base.weights, **weights))

    def _settings_changed(self, notify: Notify) -> None:
        if not self._showing:
            self.runner.change_settings(self.planner_settings, _as_error(notify))

    def show_settings(self, settings: PlannerSettings) -> None:
        """Move the sliders to ``settings`` (after loading a scenario with its own).

        viser calls a slider's update callback when the server sets its value; these moves
        only show the loaded settings and post nothing.
        """
        self._showing = True
        try:
            self.U_threshold.value = _snapped(settings.U_threshold, self.U_threshold)
            for w in WEIGHT_SLIDERS:
                self.weights[w.name].value = _clamped_log(getattr(settings.weights, w.name), w)
        finally:
            self._showing = False

    # -- timeline ---------------------------------------------------------------------------
    def _scrub(self, value: int) -> None:
        """The Timeline slider was moved: show that record (the end: live)."""
        if self._showing:
            return
        n = len(self.runner.records())
        try:
            self.runner.show_record(None if value >= n else value)
        except ValueError:
            raise RefusedError(
                "Timeline", "the run has started over; move the slider again"
            ) from None

    def _show_timeline(self, view: View) -> None:
        records = self.runner.records()
        n = len(records)
        live = self.runner.replaying is None
        if n != self._timeline_n:
            self._showing = True
            try:
                growing = n > self._timeline_n
                self._timeline_n = n
                if growing:
                    self.timeline.max = max(n, 1)
                if live or not growing:
                    self.timeline.value = n
                if not growing:
                    self.timeline.max = max(n, 1)
                self.timeline.disabled = n == 0
                self.timeline._marks = timeline_marks(records)
            finally:
                self._showing = False
        note = (
            "**live**"
            if not view.replay
            else (
                f"**replaying** cycle {view.cycle} at t = {view.t:.1f} s: Play, Step or the "
                "slider's right end go back to live"
            )
        )
        events = [describe(r) for r in records if r.events][-MARKS_LISTED:]
        if events:
            note += "  \nEvents: " + "; ".join(events)
        if self.timeline_note.content != note:
            self.timeline_note.content = note

    # -- live ---------------------------------------------------------------------------------
    def update(self, view: View) -> None:
        self.readout.content = readout(view)
        if view.frame is not None and (view.cycle, view.replay) != self._candidates_of:
            self._candidates_of = (view.cycle, view.replay)
            self.candidates.content = candidates_table(view)
        self._show_timeline(view)
        at_start = view.t == 0.0 and view.cycle == 0 and not view.playing
        if self.hint.visible != at_start:
            self.hint.visible = at_start
        key = (round(view.t * PLOT_HZ), view.cycle, view.baseline)
        if key == self._plotted or not view.history:
            return
        self._plotted = key
        h = [s for s in view.history if s.t >= view.t - PLOT_WINDOW_S][::PLOT_EVERY]
        t = np.array([s.t for s in h])
        u = np.array([s.u for s in h])
        planned_t, planned_u = planned_speed(view)
        ahead = planned_t > (t[-1] if len(t) else -np.inf)
        t_all = np.concatenate([t, planned_t[ahead]])
        self.plot_speed.data = (
            t_all,
            np.concatenate([u, np.full(int(ahead.sum()), np.nan)]),
            baseline_speed(view.baseline, t_all),
            _on_span(t_all, planned_t, planned_u),
        )
        self.plot_steer.data = (t, np.degrees([s.delta for s in h]))
        self.plot_loads.data = (
            t,
            np.array([s.F_z_min[2] for s in h]),
            np.array([s.F_z_min[3] for s in h]),
            np.full(len(t), 1000.0),
        )


def planned_speed(view: View) -> tuple[np.ndarray, np.ndarray]:
    """The chosen plan's speed profile against time (empty without a plan)."""
    if view.frame is None or len(view.frame.plan.trajectory.t) < 2:
        return np.zeros(0), np.zeros(0)
    traj = view.frame.plan.trajectory
    t = view.frame.t_start + np.asarray(traj.t, dtype=float)
    return t[:: max(1, len(t) // 40)], np.asarray(traj.U, dtype=float)[:: max(1, len(t) // 40)]


def _on_span(t: np.ndarray, span_t: np.ndarray, span_v: np.ndarray) -> np.ndarray:
    if len(span_t) < 2:
        return np.full(len(t), np.nan)
    v = np.interp(t, span_t, span_v)
    v[(t < span_t[0]) | (t > span_t[-1])] = np.nan
    return v


def candidates_table(view: View) -> str:
    """Every candidate of the shown replan: why the chosen one was chosen (lowest cost J of
    the successful ones, Eq. 26-31)."""
    plan = view.frame.plan
    rows = [
        "| | sequence | status | cost J | iterations | solve |",
        "|---|---|---|---|---|---|",
    ]
    for i, c in enumerate(plan.candidates):
        mark = "**chosen**" if i == plan.chosen else ("ok" if c.success else "failed")
        cost = f"{c.cost:.4g}" if np.isfinite(c.cost) else "-"
        if c.status == PRUNED:  # not solved: its bound on J is above the chosen J
            mark, cost = "pruned", f">= {c.lower_bound:.4g} (bound)"
        rows.append(
            f"| {mark} | {'-'.join(map(str, c.sequence))} | {c.status} | {cost} | "
            f"{c.iterations} | {c.solve_time_s * 1e3:.0f} ms |"
        )
    head = f"Replan at t = {view.frame.t_start:.1f} s: " + (
        f"fallback ({plan.reason})" if plan.is_fallback else "the successful candidate of lowest J"
    )
    return head + "\n\n" + "\n".join(rows) + "\n\n" + CLICK_HINT


def candidate_mark(plan, index: int) -> str:
    c = plan.candidates[index]
    return "chosen" if index == plan.chosen else ("successful" if c.success else "failed")


def candidate_details(record: Record | None, cycle: int, index: int) -> str:
    """What the Why folder says of a clicked candidate: its sequence, status, iterations,
    solve time and the weighted terms of its cost J (Eq. 26-31), or why it cannot."""
    if record is None:
        return (
            f"**Clicked candidate**: cycle {cycle} is no longer recorded (the run started "
            "over, or it is older than the Timeline keeps); click one in the scene again."
        )
    plan = record.frame.plan
    if not 0 <= index < len(plan.candidates):
        return f"**Clicked candidate**: cycle {cycle} has no candidate {index}."
    c = plan.candidates[index]
    lines = [
        f"**Clicked candidate {'-'.join(map(str, c.sequence))}** ({candidate_mark(plan, index)}; "
        f"cycle {cycle}, replan at t = {record.t:.1f} s)  ",
        f"IPOPT {c.status}, {c.iterations} iterations, {c.solve_time_s * 1e3:.0f} ms",
    ]
    cost = record.costs[index] if index < len(record.costs) else None
    if cost is None or cost.terms is None:
        return "\n".join([*lines, "", "No solution, so no cost terms."])
    rows = ["| term of J | paper | weighted |", "|---|---|---|"]
    rows += [f"| {t.name} | {t.equation} | {_term(t.value)} |" for t in cost.terms]
    rows.append(f"| **sum: J** | Eq. (26) | **{cost.total:.6g}** |")
    note = (
        f"IPOPT's J: {c.cost:.6g}. s_T, s_0 are distances to the point the planner aims at, one "
        "LIDAR range beyond the goal."
    )
    return "\n".join([*lines, "", *rows, "", note])


def _term(value: float) -> str:
    return "< 1e-9" if abs(value) < 1e-9 else f"{value:.4g}"


def baseline_speed(baseline, t: np.ndarray) -> np.ndarray:
    """The baseline run's speed at times ``t`` (NaN where it has none: no line there)."""
    if baseline is None or len(baseline.t) < 2:
        return np.full(len(t), np.nan)
    bt, bu = np.array(baseline.t), np.array(baseline.u)
    u = np.interp(t, bt, bu)
    u[(t < bt[0]) | (t > bt[-1])] = np.nan
    return u


def _css(colour: tuple[int, int, int]) -> str:
    return "rgb({}, {}, {})".format(*colour)


def _whole(value: float) -> int:
    if value != int(value):
        raise RefusedError("Value refused", f"Timeline: {value!r} is not a whole cycle")
    return int(value)


def timeline_marks(records) -> tuple[GuiSliderMark, ...]:
    """Marks under the Timeline at the newest MARKS_LISTED cycles with events."""
    marked = [(k, r) for k, r in enumerate(records) if r.events][-MARKS_LISTED:]
    return tuple(GuiSliderMark(float(k), MARK_LETTERS[r.events[-1]]) for k, r in marked)


def _as_error(notify: Notify) -> Callable[[str], None]:
    """An ``on_error`` for the runner that notifies as ``notify`` does."""
    return lambda message: notify("That did not work", message, "red")


def _plot(
    gui,
    title: str,
    series: list[tuple[str, str]],
    y_label: str,
    y_range: tuple[float, float] | None = None,
):
    """A live uPlot against time with one line per (label, colour); axes labelled; the y
    axis over ``y_range``, else fitted to the data (then no series may start with NaN)."""
    scales = {"x": viser.uplot.Scale(time=False, auto=True)}
    if y_range is not None:
        scales["y"] = viser.uplot.Scale(auto=False, range=tuple(map(float, y_range)))
    return gui.add_uplot(
        tuple(np.zeros(1) for _ in range(len(series) + 1)),
        (
            viser.uplot.Series(label="t [s]"),
            *(viser.uplot.Series(label=label, stroke=colour) for label, colour in series),
        ),
        title=title,
        scales=scales,
        axes=(viser.uplot.Axis(label="t [s]"), viser.uplot.Axis(label=y_label)),
        aspect=2.0,
    )


def _snapped(value: float, slider: viser.GuiSliderHandle) -> float:
    """``value`` as ``slider`` shows it: within its range, on its step grid."""
    steps = round((min(max(value, slider.min), slider.max) - slider.min) / slider.step)
    return float(slider.min + steps * slider.step)


def _clamped_log(value: float, w: WeightSlider) -> float:
    if value <= 0:
        return w.low
    return float(min(max(round(math.log10(value), 1), w.low), w.high))


BUDGET_NOTES = {
    "work": "**budget** work: solves capped by IPOPT iterations, the same run on any machine",
    "wall": "**budget** wall: solves capped by wall-clock time, the run depends on the machine",
}


def readout(view: View) -> str:
    s = view.state
    lines = [
        f"**t** {view.t:6.1f} s &nbsp; **U** {s.u:5.2f} m/s &nbsp; "
        f"**delta_f** {math.degrees(s.delta):5.1f} deg",
        f"**min rear F_z** {min(s.F_z_min[2:]):6.0f} N &nbsp; **mode** {view.mode}",
    ]
    if view.frame is not None:
        plan = view.frame.plan
        best = plan.best
        status = "fallback: " + plan.reason if plan.is_fallback else (best.status if best else "")
        lines.append(
            f"**last solve** {plan.step_time_s * 1e3:4.0f} ms, {len(plan.candidates)} "
            f"candidates; {status}"
        )
    lines.append(BUDGET_NOTES[view.settings.budget])
    if view.baseline is not None:
        lines.append(baseline_line(view))
    state = "playing" if view.playing else "paused"
    if view.lagging:
        state += " - **solving slower than real time**"
    lines.append(f"**outcome** {view.outcome} ({state})")
    return "  \n".join(lines)


def baseline_line(view: View) -> str:
    """The readout's comparison with the baseline run."""
    b = view.baseline
    kept = f"reached the goal at {b.time_to_goal:.1f} s" if b.time_to_goal else b.outcome
    line = f"**baseline** ({b.scenario}, {b.mode}): {kept}"
    if view.time_to_goal is not None and b.time_to_goal:
        diff = view.time_to_goal - b.time_to_goal
        line += f"; this run {view.time_to_goal:.1f} s ({diff:+.1f} s)"
    return line
