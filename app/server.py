"""The web planner: a viser server showing the live closed loop, with controls and editing.

agv serve [SCENARIO.toml] [--host 127.0.0.1] [--port 8080] [--mode variable|constant]
[--budget work|wall] [--allow-origin ORIGIN ...] [--share]

What the server exposes, and to whom: docs/web.md, "What the server exposes".
"""

from __future__ import annotations

import re
import sys
import threading
import time
from collections import deque
from pathlib import Path

import viser

from agv_core.planning.settings import PlannerSettings
from agv_core.sim.scenario import Scenario, ScenarioError, dumps, load, parse
from app.archive import RunCopy, run_archive
from app.camera import Cameras, Pose
from app.catalogue import DEFAULT_SCENARIO, Catalogue
from app.editing import FieldEditor
from app.exposure import (
    MAX_UPLOAD_BYTES,
    WILDCARD_HOSTS,
    OriginPolicy,
    UploadLimit,
    accept_value_updates_only,
    allowed_origin,
    check_listen,
    is_loopback,
    refuse_share_requests,
    start_viser,
)
from app.page import LOADING
from app.panel import WEIGHT_SLIDERS, Panel, PanelActions, candidate_details
from app.refusal import Notify, RefusedError
from app.runner import Runner, View
from app.scene import CandidateKey, Scene
from app.timeline import describe

UPDATE_HZ = 20.0
ERRORS_KEPT = 200  # the newest error messages kept in PlannerApp.errors
ORIGINS_LOGGED = 32  # distinct refused origins printed on the console


def with_settings(scenario: Scenario, settings: PlannerSettings) -> Scenario:
    """``scenario`` whose ``[planner]`` holds what the panel sets: every weight a slider
    shows, U_threshold and the mode (and the budget), so that it loads back to ``settings``."""
    weights = {w.name: getattr(settings.weights, w.name) for w in WEIGHT_SLIDERS}
    return scenario.with_planner(
        **weights, U_threshold=settings.U_threshold, mode=settings.mode, budget=settings.budget
    )


class PlannerApp:
    """Server, runner, field editor, scene and panel wired together."""

    def __init__(
        self,
        scenario: Scenario,
        mode: str = "variable",
        host: str = "127.0.0.1",
        port: int = 8080,
        budget: str | None = None,
        allow_origins: tuple[str, ...] = (),
        share: bool = False,
        upload_limit: int = MAX_UPLOAD_BYTES,
    ) -> None:
        self.budget = budget  # the command line's --budget: it overrides every scenario's
        self.upload_limit = upload_limit
        self.errors: deque[str] = deque(maxlen=ERRORS_KEPT)
        self._origins_logged: set[str] = set()
        self._last_draw_error = ""
        check_listen(host, port)
        policy = OriginPolicy(host, frozenset(allowed_origin(o) for o in allow_origins))
        self.server = start_viser(host, port, policy, self._origin_refused)
        try:
            self._guard(share)
        except Exception:  # an unguarded server must not stay up
            self.server.stop()
            raise
        self.ready = threading.Event()  # set once the first scene has been drawn
        self._loading = self.server.gui.add_markdown(f"**{LOADING}**")
        self.catalogue = Catalogue()
        label = self.catalogue.label_of(scenario) or self.catalogue.add_given(scenario)
        scenario = self._budgeted(scenario)
        self.runner = Runner(scenario, mode, on_error=self._report)
        self.cameras = Cameras()
        self._event_run, self._announced = 0, -1  # the run and its last event paused for
        self.updates = 0
        self._drawing = threading.Lock()  # one draw at a time: the display thread's or a caller's
        # The editor and the panel each call the other: the panel is made just below.
        self.editor = FieldEditor(
            self.runner,
            on_edited=lambda: self.panel.show_edited(),
            on_selected=lambda index: self.panel.show_selected(index),
        )
        self.scene = Scene(
            self.server,
            self.editor.move,
            self.editor.select,
            self._notifier,
            on_candidate=self.candidate_clicked,
            on_velocity=self.editor.set_velocity,
        )
        self.panel = Panel(
            self.server,
            self.runner,
            PanelActions(
                choose=self.choose,
                upload=self.upload,
                download=self.download,
                download_run=self.download_run,
                keep_baseline=self.keep_baseline,
                clear_baseline=self.clear_baseline,
                camera=self.set_camera,
                rays=self.scene.set_rays,
                edit_mode=self.scene.set_edit,
                undo=self.editor.undo,
                add=self.editor.add,
                resize=self.editor.resize,
                delete=self.editor.delete,
            ),
            self._notifier,
            self.catalogue.labels(),
            label,
        )
        self.scene.show_field(scenario)
        self.server.on_client_connect(self._camera)
        self.server.on_client_disconnect(self._forget_client)
        self._stop = threading.Event()
        self._display = threading.Thread(target=self._draw_loop, name="agv-display", daemon=True)

    def _guard(self, share: bool) -> None:
        """The checks on what clients send (app/exposure.py)."""
        self.server.gui.configure_theme(show_share_button=share, control_width="large")
        if not share:
            refuse_share_requests(self.server, self._share_refused)
        self.uploads = UploadLimit(self.server, self._upload_refused, self.upload_limit)
        accept_value_updates_only(self.server)

    @property
    def port(self) -> int:
        return self.server.get_port()

    def start(self) -> None:
        self.runner.start()
        self._display.start()

    def stop(self) -> None:
        self._stop.set()
        self.runner.stop()
        self._display.join(timeout=5.0)
        self.server.stop()

    # -- drawing ------------------------------------------------------------------------------
    def _draw_loop(self) -> None:
        period = 1.0 / UPDATE_HZ
        while not self._stop.is_set():
            start = time.perf_counter()
            try:
                self.draw()
                self._last_draw_error = ""
            except Exception as exc:  # drawing must never stop the loop
                message = f"drawing failed: {type(exc).__name__}: {exc}"
                if message != self._last_draw_error:  # once, not 20 times a second
                    self._report(message)
                self._last_draw_error = message
            self._stop.wait(max(0.0, period - (time.perf_counter() - start)))

    def draw(self) -> None:
        """Draw the runner's present view; the scene's state is the display thread's, so a
        draw from elsewhere waits for the one under way."""
        with self._drawing:
            self._draw()

    def _draw(self) -> None:
        view = self.runner.view()
        self.scene.show_field(view.scenario)
        self.scene.update(view)
        self.panel.update(view)
        if not self.ready.is_set():
            self._loading.remove()
            self.ready.set()
        self.cameras.follow(self.server.get_clients(), truck_pose(view))
        if not view.replay:
            self._pause_on_events(view)
        self.updates += 1

    def _pause_on_events(self, view: View) -> None:
        """Pause (when Pause on events is on) once the display reaches a cycle with an event."""
        run = view.run
        if run != self._event_run:
            self._event_run, self._announced = run, -1
        for r in self.runner.records():
            if r.index <= self._announced or not r.events:
                continue
            if r.t > view.t:
                break
            self._announced = r.index
            if view.playing and self.panel.pause_on_events.value:
                self.runner.pause(at=r.t)  # the cycle with the event, however late this draw
                self._notifier(None)(
                    "Paused",
                    f"{describe(r)} (cycle {r.index}, marked on the Timeline); Play goes on",
                    "yellow",
                )
                break

    def candidate_clicked(self, client: viser.ClientHandle, key: CandidateKey) -> None:
        """A tab clicked a candidate: its details in that tab's Why folder, and the candidate
        drawn in that tab, if its cycle is still recorded."""
        record = self.runner.record_of(key.run, key.cycle)
        self.panel.show_candidate(client, candidate_details(record, key.cycle, key.index))
        if record is not None and key.index < len(record.frame.plan.candidates):
            trajectory = record.frame.plan.candidates[key.index].trajectory
            if trajectory is not None:
                self.scene.highlight(client, trajectory)

    def _forget_client(self, client: viser.ClientHandle) -> None:
        self.panel.forget_client(client.client_id)
        self.scene.forget_client(client.client_id)

    def _camera(self, client: viser.ClientHandle) -> None:
        self.cameras.follow({client.client_id: client}, truck_pose(self.runner.view()))

    def set_camera(self, client: viser.ClientHandle, mode: str) -> None:
        """A tab's camera button: Top view, Chase or Free (for that tab only)."""
        view = self.runner.view()
        self.cameras.set_mode(client, mode, truck_pose(view), view.scenario)

    # -- notifications ------------------------------------------------------------------------
    def _notifier(self, client: viser.ClientHandle | None) -> Notify:
        """Notifications for one tab (for every tab when ``client`` is None); errors (red) are
        also kept in ``errors``."""

        def notify(title: str, body: str, colour: str) -> None:
            if colour == "red":
                self.errors.append(f"{title}: {body}")
            tabs = [client] if client is not None else self.server.get_clients().values()
            for tab in tabs:
                tab.add_notification(title, body, color=colour, auto_close_seconds=10.0)

        return notify

    def _report(self, message: str) -> None:
        """An error no tab caused (the planner, the display): shown in every tab."""
        self._notifier(None)("Planner", message, "red")

    def _tab(self, client_id: int) -> Notify:
        client = self.server.get_clients().get(client_id)
        return self._notifier(client) if client is not None else lambda *_note: None

    def _share_refused(self, client_id: int) -> None:
        self._tab(client_id)(
            "Share refused",
            "share URLs are off; start the server with --share to allow them",
            "red",
        )

    def _upload_refused(self, client_id: int, problem: str) -> None:
        self._tab(client_id)("Upload refused", problem, "red")

    def _origin_refused(self, origin: str) -> None:
        if len(self._origins_logged) < ORIGINS_LOGGED and origin not in self._origins_logged:
            self._origins_logged.add(origin)
            print(
                f"agv serve: refused a connection from Origin {origin[:100]!r} "
                "(allow it with --allow-origin)",
                file=sys.stderr,
                flush=True,
            )

    # -- scenarios ----------------------------------------------------------------------------
    def choose(self, label: str, notify: Notify | None = None) -> None:
        """Load the scenario offered as ``label``; RefusedError for anything not offered.

        After an edit the dropdown shows "NAME (edited)": picking NAME again reloads it.
        """
        edited = self.panel.edited
        if label == edited or (label == self.panel.current and edited is None):
            return
        self._load(self.catalogue.get(label), label, notify)

    def upload(self, name: str, content: bytes, notify: Notify) -> bool:
        """Load and offer an uploaded scenario; a bad one is refused with a notification."""
        try:
            if len(content) > self.upload_limit:
                raise RefusedError(
                    "Scenario refused", f"{name}: over the {self.upload_limit} byte upload limit"
                )
            scenario = parse(content.decode("utf-8"), name, Path(name).stem)
        except UnicodeDecodeError:
            notify("Scenario refused", f"{name}: not a UTF-8 text file", "red")
            return False
        except ScenarioError as exc:
            notify("Scenario refused", str(exc), "red")
            return False
        except RefusedError as exc:
            notify(exc.title, exc.problem, "red")
            return False
        label = self.catalogue.add_upload(scenario)
        self._load(scenario, label, notify)
        notify("Scenario loaded", label, "green")
        return True

    def download(self, client: viser.ClientHandle) -> None:
        """The field and the planner's current settings as a scenario file."""
        scenario = with_settings(self.runner.scenario, self.runner.settings)
        stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", scenario.name).strip("._") or "scenario"
        client.send_file_download(
            f"{stem}.toml", dumps(scenario).encode("utf-8"), save_immediately=True
        )

    def keep_baseline(self, notify: Notify) -> None:
        b = self.runner.keep_baseline()
        notify("Baseline kept", f"{b.scenario}, {b.mode}: {b.outcome}", "green")

    def clear_baseline(self, notify: Notify) -> None:
        if self.runner.clear_baseline():
            notify("Baseline cleared", "later runs are drawn alone", "green")
        else:
            notify("Clear baseline", "no baseline is kept", "yellow")

    def download_run(self, client: viser.ClientHandle, notify: Notify) -> None:
        """The run so far as agv simulate writes it (trace.csv, summary.json, figures.png)."""
        notify("Download run", "writing the run's files...", "blue")

        def send(run: RunCopy) -> None:
            stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", run.scenario.name).strip("._") or "run"
            client.send_file_download(
                f"{stem}-{run.mode}-run.zip", run_archive(run), save_immediately=True
            )

        self.runner.copy_run(send, lambda m: notify("Download run failed", m, "red"))

    def _budgeted(self, scenario: Scenario) -> Scenario:
        return scenario if self.budget is None else scenario.with_planner(budget=self.budget)

    def _load(self, scenario: Scenario, label: str, notify: Notify | None) -> None:
        scenario = self._budgeted(scenario)
        self.editor.forget()
        on_error = None if notify is None else lambda m: notify("Load failed", m, "red")
        mode = dict(scenario.planner).get("mode")
        self.runner.load(scenario, on_error, mode)
        if mode is not None:
            self.panel.show_mode(mode)
        self.panel.show_settings(scenario.planner_settings())
        self.panel.offer_scenarios(self.catalogue.labels(), label)


def truck_pose(view: View) -> Pose:
    """The pose the cameras follow: the truck as drawn (interpolated) at the view's time."""
    X, Y, _z, _roll, _pitch, yaw = view.pose
    return Pose(X, Y, yaw)


def url(host: str, port: int) -> str:
    """The address to open in a browser on this machine."""
    if host in WILDCARD_HOSTS:
        host = "::1" if host == "::" else "127.0.0.1"
    return f"http://[{host}]:{port}" if ":" in host else f"http://{host}:{port}"


def serve(
    scenario_path: Path | None,
    host: str,
    port: int,
    mode: str,
    budget: str | None = None,
    allow_origins: tuple[str, ...] = (),
    share: bool = False,
) -> None:
    """Start the planner and block until interrupted; ServeError or ScenarioError for bad input."""
    addresses = check_listen(host, port)
    for origin in allow_origins:
        allowed_origin(origin)
    if not is_loopback(addresses):
        print(
            f"agv serve: warning: --host {host} is reachable from other machines and the planner "
            "has no authentication: anyone who can reach the port can drive it and read its "
            "scenarios (a browser elsewhere also needs --allow-origin http://NAME:PORT)",
            file=sys.stderr,
            flush=True,
        )
    scenario = load(scenario_path or DEFAULT_SCENARIO)
    app = PlannerApp(scenario, mode, host, port, budget, allow_origins, share)
    app.start()
    app.ready.wait()
    kind = app.runner.settings.budget
    print(
        f"agv serve: {scenario.name} ({mode} speed, {kind} budget) at {url(host, app.port)}",
        flush=True,
    )
    try:
        while True:
            time.sleep(1.0)
    finally:
        app.stop()
