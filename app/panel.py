"""The GUI: run controls, cost-weight sliders, field editing, a live readout and live plots.

Callbacks only post changes to the runner (never touch the simulation) and catch every error
into a notification, so no GUI action can stop the server.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import viser
import viser.uplot

from agv_core.planning.settings import PlannerSettings
from app.runner import Runner, View

SCENARIOS = Path(__file__).resolve().parent.parent / "assets" / "scenarios"
PLOT_WINDOW_S = 30.0
PLOT_HZ = 2.0  # plot updates a second (each sends the whole window)
PLOT_EVERY = 5  # plot every 5th plant step (0.1 s)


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


def client_notifier(client: viser.ClientHandle) -> Callable[[str, str, str], None]:
    """A notification function for one browser tab: (title, body, colour)."""

    def notify(title: str, body: str, colour: str) -> None:
        client.add_notification(title, body, color=colour, auto_close_seconds=10.0)

    return notify


def guarded(notify: Callable[[str, str], None], action: Callable[..., None]) -> Callable[..., None]:
    """Wrap a GUI callback so that any error becomes a notification."""

    def run(*args) -> None:
        try:
            action(*args)
        except Exception as exc:
            notify("That did not work", f"{type(exc).__name__}: {exc}")

    return run


class Panel:
    """Every GUI handle of the server."""

    def __init__(
        self, server: viser.ViserServer, runner: Runner, actions: dict[str, Callable[..., None]]
    ) -> None:
        self.server, self.runner = server, runner
        self._showing = False
        gui = server.gui
        notify = self.notify_all
        with gui.add_folder("Run"):
            buttons = gui.add_button_group("", ("Play", "Pause", "Step", "Reset"))
            buttons.on_click(guarded(notify, lambda e: self._run_button(e.target.value)))
            self.mode = gui.add_dropdown(
                "Mode", ("variable", "constant"), initial_value=runner.sim.mode
            )
            self.mode.on_update(guarded(notify, lambda _e: runner.reset(mode=self.mode.value)))
            self.follow = gui.add_checkbox("Follow truck", True)
            self.speed = gui.add_slider("Playback speed", 0.25, 4.0, 0.25, 1.0)
            self.speed.on_update(guarded(notify, lambda _e: runner.set_speed(self.speed.value)))
        with gui.add_folder("Readout"):
            self.readout = gui.add_markdown("starting...")
        with gui.add_folder("Cost and speed threshold"):
            self.U_threshold = gui.add_slider("U_threshold [m/s]", 5.0, 29.0, 0.5, 5.0)
            self.U_threshold.value = _snapped(
                runner.sim.planner.settings.U_threshold, self.U_threshold
            )
            self.U_threshold.on_update(guarded(notify, lambda _e: self._settings_changed()))
            gui.add_markdown("Weights are set as log10 (e.g. -2 means 0.01).")
            self.weights: dict[str, viser.GuiSliderHandle] = {}
            for w in WEIGHT_SLIDERS:
                value = getattr(runner.sim.planner.settings.weights, w.name)
                handle = gui.add_slider(
                    f"log10 {w.label}", w.low, w.high, 0.1, _clamped_log(value, w)
                )
                handle.on_update(guarded(notify, lambda _e: self._settings_changed()))
                self.weights[w.name] = handle
        with gui.add_folder("Field"):
            names = sorted(p.stem for p in SCENARIOS.glob("*.toml"))
            current = runner.scenario.name if runner.scenario.name in names else None
            self.scenario = gui.add_dropdown(
                "Scenario", names or ("(none)",), initial_value=current or (names or ["(none)"])[0]
            )
            self.scenario.on_update(
                guarded(notify, lambda _e: actions["choose"](self.scenario.value))
            )
            upload = gui.add_upload_button("Upload scenario (.toml)", mime_type="*/*")
            upload.on_upload(
                guarded(
                    notify,
                    lambda e: actions["upload"](
                        upload.value.name, upload.value.content, client_notifier(e.client)
                    ),
                )
            )
            download = gui.add_button("Download field (.toml)")
            download.on_click(guarded(notify, lambda e: actions["download"](e.client)))
            add = gui.add_button("Add obstacle")
            add.on_click(guarded(notify, lambda _e: actions["add"]()))
            self.selected = gui.add_markdown("Selected obstacle: none (click one)")
            delete = gui.add_button("Delete selected obstacle")
            delete.on_click(guarded(notify, lambda _e: actions["delete"]()))
        with gui.add_folder("Plots"):
            self.plot_speed = _plot(gui, "Speed", [("U [m/s]", "red")])
            self.plot_steer = _plot(gui, "Steering angle", [("delta_f [deg]", "blue")])
            self.plot_loads = _plot(
                gui,
                "Rear tire loads",
                [("F_zrl [N]", "green"), ("F_zrr [N]", "orange"), ("1000 N", "black")],
            )
        self._plotted = (-1.0, -1)

    # -- callbacks ----------------------------------------------------------------------------
    def notify_all(self, title: str, body: str) -> None:
        for client in self.server.get_clients().values():
            client.add_notification(title, body, color="red", auto_close_seconds=8.0)

    def _run_button(self, label: str) -> None:
        actions = {
            "Play": self.runner.play,
            "Pause": self.runner.pause,
            "Step": self.runner.step,
            "Reset": self.runner.reset,
        }
        actions[label]()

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

    def _settings_changed(self) -> None:
        if not self._showing:
            self.runner.change_settings(self.planner_settings)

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

    # -- live ---------------------------------------------------------------------------------
    def update(self, view: View) -> None:
        self.readout.content = readout(view)
        key = (round(view.t * PLOT_HZ), view.cycle)
        if key == self._plotted or not view.history:
            return
        self._plotted = key
        h = [s for s in view.history if s.t >= view.t - PLOT_WINDOW_S][::PLOT_EVERY]
        t = np.array([s.t for s in h])
        self.plot_speed.data = (t, np.array([s.u for s in h]))
        self.plot_steer.data = (t, np.degrees([s.delta for s in h]))
        self.plot_loads.data = (
            t,
            np.array([s.F_z_min[2] for s in h]),
            np.array([s.F_z_min[3] for s in h]),
            np.full(len(t), 1000.0),
        )


def _plot(gui, title: str, series: list[tuple[str, str]]):
    """A live uPlot against time with one line per (label, colour)."""
    return gui.add_uplot(
        tuple(np.zeros(1) for _ in range(len(series) + 1)),
        (
            viser.uplot.Series(label="t [s]"),
            *(viser.uplot.Series(label=label, stroke=colour) for label, colour in series),
        ),
        title=title,
        scales={"x": viser.uplot.Scale(time=False, auto=True)},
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
    state = "playing" if view.playing else "paused"
    if view.lagging:
        state += " - **solving slower than real time**"
    lines.append(f"**outcome** {view.outcome} ({state})")
    return "  \n".join(lines)


__all__ = ["Panel", "readout"]
