"""Each tab's camera: "Top view" (the whole field from above), "Chase" (follows the truck) or
"Free" (left to the user).

In Chase the camera keeps where the user put it relative to the truck (in the truck's frame:
ahead, left, up), so an orbit or a zoom stays while the truck drives, steps or turns. The mode is
per tab; a tab starts in Chase.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from dataclasses import dataclass, field

import viser

from agv_core.sim.scenario import Scenario

CAMERA_MODES = ("Top view", "Chase", "Free")
CHASE_POSITION = (-35.0, 0.0, 28.0)  # where a chase camera starts, in the truck's frame
CHASE_LOOK_AT = (45.0, 0.0, 0.0)
SENT_KEPT = 100  # camera poses sent to a tab that its reports may still echo (5 s at 20 Hz)
ECHO_M = 0.05  # a report this close to a sent pose is its echo
TOP_MARGIN = 1.15  # the top view shows this much more than the field's extent
MOVED_M = 1e-4  # a truck that moved less than this is not followed


@dataclass(frozen=True)
class Pose:
    """The truck's planning point and heading, as the camera follows it."""

    x: float
    y: float
    psi: float


def field_box(scenario: Scenario) -> tuple[float, float, float, float]:
    """(x min, y min, x max, y max) of the start, the goal and every obstacle."""
    xs, ys = [scenario.start.x, scenario.goal.x], [scenario.start.y, scenario.goal.y]
    for polygon in scenario.world().obstacles:
        x0, y0, x1, y1 = polygon.bounds
        xs += [x0, x1]
        ys += [y0, y1]
    return min(xs), min(ys), max(xs), max(ys)


def top_view(client: viser.ClientHandle, scenario: Scenario) -> None:
    """Look straight down (north up) on the whole field."""
    x0, y0, x1, y1 = field_box(scenario)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    fov = client.camera.fov or math.radians(50.0)
    aspect = max(client.camera.aspect or 1.0, 1e-3)
    half = max((y1 - y0) / 2, (x1 - x0) / 2 / aspect, 10.0) * TOP_MARGIN
    h = half / math.tan(fov / 2)
    with client.atomic():
        client.camera.up_direction = (0.0, 0.0, 1.0)
        client.camera.position = (cx, cy - 0.01 * h, h)  # a hair south: north stays up
        client.camera.look_at = (cx, cy, 0.0)


def to_truck(point, pose: Pose) -> tuple[float, float, float]:
    """World ``point`` in the truck's frame at ``pose`` (x ahead, y left, z up)."""
    c, s = math.cos(pose.psi), math.sin(pose.psi)
    dx, dy = float(point[0]) - pose.x, float(point[1]) - pose.y
    return (c * dx + s * dy, -s * dx + c * dy, float(point[2]))


def to_world(offset: tuple[float, float, float], pose: Pose) -> tuple[float, float, float]:
    c, s = math.cos(pose.psi), math.sin(pose.psi)
    return (
        pose.x + c * offset[0] - s * offset[1],
        pose.y + s * offset[0] + c * offset[1],
        offset[2],
    )


@dataclass
class _Chase:
    """A chase camera: where it sits relative to the truck, and the poses sent to its tab.

    The tab reports its camera back late (a few frames); a report that matches a pose the
    server sent is that echo, anything else is the user's own orbit or zoom."""

    position: tuple[float, float, float]  # in the truck's frame
    look_at: tuple[float, float, float]
    sent: deque = field(default_factory=lambda: deque(maxlen=SENT_KEPT))
    pose: Pose | None = None


def _near(a, b) -> bool:
    return all(abs(float(u) - float(v)) < ECHO_M for u, v in zip(a, b, strict=True))


class Cameras:
    """The camera mode of every tab, and where each chase camera sits relative to the truck."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._modes: dict[int, str] = {}
        self._chases: dict[int, _Chase] = {}

    def mode(self, client_id: int) -> str:
        with self._lock:
            return self._modes.get(client_id, "Chase")

    def set_mode(
        self, client: viser.ClientHandle, mode: str, pose: Pose, scenario: Scenario
    ) -> None:
        """Switch a tab to ``mode`` (one of CAMERA_MODES) and place its camera for it."""
        with self._lock:
            self._modes[client.client_id] = mode
            self._chases.pop(client.client_id, None)
        if mode == "Top view":
            top_view(client, scenario)

    def follow(self, clients: dict[int, viser.ClientHandle], pose: Pose) -> None:
        """Carry every chase camera along with the truck, keeping the user's offset."""
        with self._lock:
            for gone in set(self._modes) - set(clients):
                self._modes.pop(gone, None)
            for gone in set(self._chases) - set(clients):
                self._chases.pop(gone, None)
            chasing = [
                (cid, client)
                for cid, client in clients.items()
                if self._modes.get(cid, "Chase") == "Chase"
            ]
        for cid, client in chasing:
            with self._lock:
                chase_state = self._chases.get(cid)
                if chase_state is None:
                    chase_state = self._chases[cid] = _Chase(CHASE_POSITION, CHASE_LOOK_AT)
            self._follow(client, chase_state, pose)

    def _follow(self, client: viser.ClientHandle, c: _Chase, pose: Pose) -> None:
        reported = (tuple(client.camera.position), tuple(client.camera.look_at))
        if c.pose is not None and not any(
            _near(reported[0], p) and _near(reported[1], q) for p, q in c.sent
        ):  # the user moved the camera: keep where they put it, relative to the truck
            c.position, c.look_at = to_truck(reported[0], c.pose), to_truck(reported[1], c.pose)
        if c.pose == pose and c.sent and _near(reported[0], c.sent[-1][0]):
            return
        position, look_at = to_world(c.position, pose), to_world(c.look_at, pose)
        with client.atomic():
            if c.pose is None:
                client.camera.up_direction = (0.0, 0.0, 1.0)
            client.camera.position = position
            client.camera.look_at = look_at
        c.sent.append((position, look_at))
        c.pose = pose
