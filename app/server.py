"""The web planner: a viser server showing the live closed loop, with controls and editing.

agv serve [SCENARIO.toml] [--host 127.0.0.1] [--port 8080] [--mode variable|constant]
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import viser
from shapely import affinity

from agv_core.sim.scenario import Obstacle, Scenario, ScenarioError, dumps, load, parse
from app.panel import SCENARIOS, Panel
from app.runner import Runner
from app.scene import Scene

DEFAULT_SCENARIO = SCENARIOS / "paper_s1.toml"
UPDATE_HZ = 20.0
Notify = Callable[[str, str, str], None]


def moved(obstacle: Obstacle, shift: tuple[float, float], yaw: float) -> Obstacle:
    """The obstacle turned by ``yaw`` about its centroid, then shifted."""
    if obstacle.center is not None:
        return Obstacle(
            center=(obstacle.center[0] + shift[0], obstacle.center[1] + shift[1]),
            radius=obstacle.radius,
        )
    polygon = affinity.rotate(obstacle.polygon(), yaw, origin="centroid", use_radians=True)
    polygon = affinity.translate(polygon, *shift)
    return Obstacle(vertices=tuple((float(x), float(y)) for x, y in polygon.exterior.coords[:-1]))


def chase_camera(
    client: viser.ClientHandle,
    x: float,
    y: float,
    psi: float,
    behind: float = 35.0,
    height: float = 28.0,
    ahead: float = 45.0,
) -> None:
    """Put a tab's camera behind and above (x, y), looking ahead along heading psi."""
    c, s = math.cos(psi), math.sin(psi)
    client.camera.up_direction = (0.0, 0.0, 1.0)
    client.camera.position = (x - behind * c, y - behind * s, height)
    client.camera.look_at = (x + ahead * c, y + ahead * s, 0.0)


class PlannerApp:
    """Server, runner, scene and panel wired together."""

    def __init__(
        self,
        scenario: Scenario,
        mode: str = "variable",
        host: str = "127.0.0.1",
        port: int = 8080,
        budget: str | None = None,
    ) -> None:
        self.budget = budget  # the command line's --budget: it overrides every scenario's
        scenario = self._budgeted(scenario)
        self.server = viser.ViserServer(host=host, port=port)
        self.server.gui.configure_theme(show_share_button=False, control_width="large")
        self.runner = Runner(scenario, mode, on_error=self._notify)
        self.selected: int | None = None
        self.errors: list[str] = []
        self.updates = 0
        self.scene = Scene(self.server, self._moved, self._clicked)
        self.panel = Panel(
            self.server,
            self.runner,
            {
                "choose": self.choose,
                "upload": self.upload,
                "download": self.download,
                "add": self.add_obstacle,
                "delete": self.delete_obstacle,
            },
        )
        self.scene.show_field(scenario)
        self.server.on_client_connect(self._camera)
        self._stop = threading.Event()
        self._display = threading.Thread(target=self._draw_loop, name="agv-display", daemon=True)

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
            except Exception as exc:  # drawing must never stop the loop
                self._notify(f"drawing failed: {type(exc).__name__}: {exc}")
            self._stop.wait(max(0.0, period - (time.perf_counter() - start)))

    def draw(self) -> None:
        view = self.runner.view()
        self.scene.show_field(view.scenario)
        self.scene.update(view)
        self.panel.update(view)
        if self.panel.follow.value and view.playing:
            s = view.state
            for client in self.server.get_clients().values():
                chase_camera(client, s.front_x, s.front_y, s.psi)
        self.updates += 1

    def _camera(self, client: viser.ClientHandle) -> None:
        s = self.runner.view().state
        chase_camera(client, s.front_x, s.front_y, s.psi)

    def _notify(self, message: str) -> None:
        """Log an error and show it in every browser tab."""
        self.errors.append(message)
        if hasattr(self, "panel"):
            self.panel.notify_all("Planner", message)

    # -- field edits --------------------------------------------------------------------------
    def _moved(self, index: int, shift: tuple[float, float], yaw: float) -> None:
        """A gizmo was dropped: obstacle ``index`` of the field drawn is shifted and turned."""

        def edit(field: Scenario) -> Scenario:
            obstacles = list(field.obstacles)
            obstacles[index] = moved(obstacles[index], shift, yaw)
            return replace(field, obstacles=tuple(obstacles))

        self.runner.edit_field(edit)

    def _clicked(self, index: int) -> None:
        self.selected = index
        self.panel.selected.content = f"Selected obstacle: {index}"

    def add_obstacle(self) -> None:
        s = self.runner.view().state
        x = s.front_x + 60.0 * math.cos(s.psi) + 15.0 * math.sin(s.psi)
        y = s.front_y + 60.0 * math.sin(s.psi) - 15.0 * math.cos(s.psi)
        square = ((x - 5, y - 5), (x + 5, y - 5), (x + 5, y + 5), (x - 5, y + 5))
        self._rebuild(lambda obstacles: [*obstacles, Obstacle(vertices=square)])

    def delete_obstacle(self) -> None:
        if self.selected is None:
            self._notify("click an obstacle first, then delete it")
            return
        index, self.selected = self.selected, None
        self.panel.selected.content = "Selected obstacle: none (click one)"
        self._rebuild(lambda obstacles: [o for i, o in enumerate(obstacles) if i != index])

    def _rebuild(self, change) -> None:
        """Change the obstacle list itself: the gizmos are redrawn for the new list."""

        def edit(field: Scenario) -> Scenario:
            return replace(field, obstacles=tuple(change(list(field.obstacles))))

        self.runner.edit_field(edit)

    # -- scenarios ----------------------------------------------------------------------------
    def choose(self, name: str) -> None:
        path = SCENARIOS / f"{name}.toml"
        if path.exists() and name != self.runner.scenario.name:
            self._load(load(path))

    def upload(self, name: str, content: bytes, notify: Notify) -> bool:
        """Load an uploaded scenario file; a bad one is refused with a notification."""
        try:
            scenario = parse(content.decode("utf-8"), name, Path(name).stem)
        except UnicodeDecodeError:
            notify("Scenario refused", f"{name}: not a UTF-8 text file", "red")
            return False
        except ScenarioError as exc:
            notify("Scenario refused", str(exc), "red")
            return False
        self._load(scenario)
        notify("Scenario loaded", scenario.name, "green")
        return True

    def download(self, client: viser.ClientHandle) -> None:
        scenario = self.runner.scenario
        client.send_file_download(f"{scenario.name}.toml", dumps(scenario).encode("utf-8"))

    def _budgeted(self, scenario: Scenario) -> Scenario:
        return scenario if self.budget is None else scenario.with_planner(budget=self.budget)

    def _load(self, scenario: Scenario) -> None:
        scenario = self._budgeted(scenario)
        self.selected = None
        self.runner.load(scenario)
        self.panel.show_settings(scenario.planner_settings())


def serve(
    scenario_path: Path | None, host: str, port: int, mode: str, budget: str | None = None
) -> None:
    """Start the planner and block until interrupted."""
    scenario = load(scenario_path or DEFAULT_SCENARIO)
    app = PlannerApp(scenario, mode, host, port, budget)
    app.start()
    kind = app.runner.sim.planner.settings.budget
    print(
        f"agv serve: {scenario.name} ({mode} speed, {kind} budget) at http://{host}:{app.port}",
        flush=True,
    )
    try:
        while True:
            time.sleep(1.0)
    finally:
        app.stop()
