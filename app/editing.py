"""Field editing in the web planner: move, turn, resize, add and delete obstacles, set their
velocities, and undo.

Every edit is a function of the field that the runner applies under its own lock
(``Runner.edit_field``): it is applied only when the scenario loader accepts the edited field and
no obstacle touches the truck, so the field is always one that loads. A refused edit raises
``RefusedError`` titled after the action ("Move refused", ...) and changes nothing; the GUI's
``guarded`` callbacks turn it into a notification for the tab that asked.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import replace

from shapely import affinity

from agv_core.sim.limits import LIMITS
from agv_core.sim.scenario import Obstacle, Scenario, ScenarioError
from app import geometry as geo
from app.refusal import RefusedError
from app.runner import Runner

Edit = Callable[[Scenario], Scenario]
# [m] where Add obstacle tries, in turn: (ahead of, to the right of) the truck's front axle centre
ADD_SPOTS = ((60.0, 15.0), (60.0, -15.0), (60.0, 0.0), (90.0, 15.0), (90.0, -15.0), (40.0, 15.0))
ADD_SIDE = 10.0  # [m] Add obstacle adds a square this wide
ADD_CLEARANCE = 3.0  # [m] an added obstacle keeps this far from the others
RESIZE_FACTOR = 1.25  # Grow multiplies an obstacle's size by this, Shrink divides
UNDO_KEPT = 20  # field edits that Undo can take back


def moved(obstacle: Obstacle, shift: tuple[float, float], yaw: float) -> Obstacle:
    """The obstacle turned by ``yaw`` about its centroid, then shifted; coordinates to 1 mm
    (so a downloaded field reads 392.0, not 391.99999999999994). Its velocity stays (a turn
    turns the shape, not the direction it travels)."""
    v = obstacle.velocity
    if obstacle.center is not None:
        return Obstacle(
            center=(_mm(obstacle.center[0] + shift[0]), _mm(obstacle.center[1] + shift[1])),
            radius=obstacle.radius,
            velocity=v,
        )
    polygon = affinity.rotate(obstacle.polygon(), yaw, origin="centroid", use_radians=True)
    polygon = affinity.translate(polygon, *shift)
    return Obstacle(
        vertices=tuple((_mm(x), _mm(y)) for x, y in polygon.exterior.coords[:-1]), velocity=v
    )


def resized(obstacle: Obstacle, factor: float) -> Obstacle:
    """The obstacle scaled by ``factor`` about its centroid (a circle: its radius)."""
    v = obstacle.velocity
    if obstacle.center is not None:
        return Obstacle(center=obstacle.center, radius=_mm(obstacle.radius * factor), velocity=v)
    polygon = affinity.scale(obstacle.polygon(), factor, factor, origin="centroid")
    return Obstacle(
        vertices=tuple((_mm(x), _mm(y)) for x, y in polygon.exterior.coords[:-1]), velocity=v
    )


def with_velocity(field: Scenario, obstacle: Obstacle, velocity: tuple[float, float]) -> Scenario:
    """``field`` with ``obstacle`` travelling at ``velocity`` [m/s, world frame, to 1 mm/s] from
    t = 0; RefusedError unless it is finite and no faster than LIMITS.obstacle_speed.

    (The runner then checks that the scenario loader accepts the new field.)
    """
    if len(velocity) != 2 or not all(math.isfinite(v) for v in velocity):
        raise RefusedError("Velocity refused", "the velocity is not a pair of finite numbers")
    vx, vy = (_mm(v) for v in velocity)
    speed, bound = math.hypot(vx, vy), LIMITS.obstacle_speed
    if speed > bound:
        raise RefusedError(
            "Velocity refused", f"{speed:.3g} m/s is faster than an obstacle may be ({bound:g} m/s)"
        )
    if obstacle not in field.obstacles:
        raise RefusedError(
            "Velocity refused", "the field changed during the drag; drag the arrow again"
        )
    return replaced(field, obstacle, replace(obstacle, velocity=(vx, vy)))


def _mm(value: float) -> float:
    return round(float(value), 3) + 0.0  # + 0.0: no -0.0


def moved_in(
    field: Scenario, obstacle: Obstacle, shift: tuple[float, float], yaw: float
) -> Scenario:
    """``field`` with ``obstacle`` turned and shifted; RefusedError unless it stays on the ground.

    (The runner then checks that the scenario loader accepts the new field.)
    """
    if not all(math.isfinite(v) for v in (*shift, yaw)):
        raise RefusedError("Move refused", "the gizmo's pose is not a finite number")
    if obstacle not in field.obstacles:
        raise RefusedError(
            "Move refused", "the field changed during the drag; drag the obstacle again"
        )
    c = obstacle.polygon().centroid
    s, g = field.start, field.goal
    square = geo.ground((s.x, s.y), (g.x, g.y))
    if not geo.on_ground(c.x + shift[0], c.y + shift[1], square):
        cx, cy, side = square
        raise RefusedError(
            "Move refused",
            f"the obstacle would leave the ground (x {cx - side / 2:g}..{cx + side / 2:g} m, "
            f"y {cy - side / 2:g}..{cy + side / 2:g} m)",
        )
    return replaced(field, obstacle, moved(obstacle, shift, yaw))


def replaced(field: Scenario, old: Obstacle, new: Obstacle | None) -> Scenario:
    """``field`` with ``old`` replaced by ``new`` (None: removed); ``old`` must be in it."""
    obstacles = list(field.obstacles)
    i = obstacles.index(old)
    obstacles[i : i + 1] = [] if new is None else [new]
    return replace(field, obstacles=tuple(obstacles))


def square_at(x: float, y: float) -> Obstacle:
    """The ADD_SIDE square centred on (x, y), sides along the axes."""
    h = ADD_SIDE / 2
    return Obstacle(vertices=((x - h, y - h), (x + h, y - h), (x + h, y + h), (x - h, y + h)))


class FieldEditor:
    """The field edits the panel and the scene's gizmos ask for, and their Undo.

    One edit at a time (GUI callbacks run on a thread pool): the selection and the Undo history
    (the fields before the newest UNDO_KEPT edits) always match the runner's field.
    ``on_edited`` is called after every applied edit, ``on_selected`` with the selected
    obstacle's index whenever the selection changes (None: nothing selected).

    ``on_edited`` runs once the editor's lock is released: it takes the panel's Scenario lock,
    which a scenario load holds while it calls ``forget``.
    """

    def __init__(
        self,
        runner: Runner,
        on_edited: Callable[[], None],
        on_selected: Callable[[int | None], None],
    ) -> None:
        self.runner = runner
        self._on_edited, self._on_selected = on_edited, on_selected
        self._undo: deque[Scenario] = deque(maxlen=UNDO_KEPT)
        self._selected: Obstacle | None = None
        self._lock = threading.Lock()

    @property
    def selected(self) -> Obstacle | None:
        return self._selected

    def select(self, obstacle: Obstacle) -> None:
        """An obstacle (as drawn) was clicked: select it, if it is still in the field."""
        with self._lock:
            field = self.runner.scenario
            if obstacle not in field.obstacles:
                return
            self._selected = obstacle
            self._on_selected(field.obstacles.index(obstacle))

    def move(self, obstacle: Obstacle, shift: tuple[float, float], yaw: float) -> None:
        """A gizmo was dropped: ``obstacle`` (as drawn) is turned by ``yaw`` about its centroid
        and shifted, if allowed."""
        with self._lock:
            self._apply("Move refused", lambda field: moved_in(field, obstacle, shift, yaw))
        self._on_edited()

    def set_velocity(self, obstacle: Obstacle, velocity: tuple[float, float]) -> None:
        """A velocity arrow was dropped: ``obstacle`` (as drawn) travels at ``velocity`` from
        t = 0, if allowed."""
        with self._lock:
            self._apply("Velocity refused", lambda field: with_velocity(field, obstacle, velocity))
            if self._selected == obstacle:
                self._deselect()
        self._on_edited()

    def add(self) -> None:
        """An ADD_SIDE square ahead of the truck, in the first of ADD_SPOTS clear of every
        obstacle by ADD_CLEARANCE; refused when none is."""
        s = self.runner.view().state
        with self._lock:
            world = self.runner.scenario.world()
            c, n = math.cos(s.psi), math.sin(s.psi)
            for ahead, right in ADD_SPOTS:
                square = square_at(
                    s.front_x + ahead * c + right * n, s.front_y + ahead * n - right * c
                )
                if not world.colliding(square.polygon().buffer(ADD_CLEARANCE)):
                    self._apply(
                        "Add refused", lambda f, o=square: replace(f, obstacles=(*f.obstacles, o))
                    )
                    break
            else:
                raise RefusedError(
                    "Add refused",
                    f"no free space ahead of the truck for a {ADD_SIDE:g} m square",
                )
        self._on_edited()

    def resize(self, grow: bool) -> None:
        """Grow (or shrink) the selected obstacle about its centroid by RESIZE_FACTOR."""
        with self._lock:
            chosen = self._selected
            if chosen is None:
                raise RefusedError("Resize refused", "click an obstacle first, then resize it")
            bigger = resized(chosen, RESIZE_FACTOR if grow else 1.0 / RESIZE_FACTOR)
            title = "Resize refused"
            self._apply(title, lambda field: self._swap(title, field, chosen, bigger))
            self._selected = bigger
        self._on_edited()

    def delete(self) -> None:
        """Delete the selected obstacle (the selection goes, whether the field allows it or not)."""
        with self._lock:
            chosen, self._selected = self._selected, None
            if chosen is None:
                raise RefusedError("Delete refused", "click an obstacle first, then delete it")
            self._on_selected(None)
            title = "Delete refused"
            self._apply(title, lambda field: self._swap(title, field, chosen, None))
        self._on_edited()

    def undo(self) -> None:
        """Put the field back as it was before the last edit (refused if that is not allowed
        now, e.g. the truck is where the obstacle was)."""
        with self._lock:
            if not self._undo:
                raise RefusedError("Undo refused", "no edit to undo since the field was loaded")
            previous = self._undo[-1]
            self._deselect()
            self._apply("Undo refused", lambda _field: previous, undoing=True)
            self._undo.pop()
        self._on_edited()

    def forget(self) -> None:
        """Another field was loaded: nothing selected, nothing to undo."""
        with self._lock:
            self._undo.clear()
            self._deselect()

    def _deselect(self) -> None:
        if self._selected is not None:
            self._selected = None
            self._on_selected(None)

    @staticmethod
    def _swap(title: str, field: Scenario, chosen: Obstacle, new: Obstacle | None) -> Scenario:
        if chosen not in field.obstacles:
            raise RefusedError(title, "the selected obstacle has changed; click it again")
        return replaced(field, chosen, new)

    def _apply(self, title: str, edit: Edit, undoing: bool = False) -> None:
        """Apply ``edit`` (the lock held); the loader's objection to the edited field becomes a
        refusal titled ``title``. The field before it is kept for Undo."""
        try:
            before = self.runner.edit_field(edit)
        except ScenarioError as exc:
            where = f"{exc.where}: " if exc.where else ""
            raise RefusedError(title, f"{where}{exc.problem}") from None
        if not undoing:
            self._undo.append(before)
