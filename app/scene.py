"""The 3D scene: truck, obstacles with drag gizmos, LIDAR rays, sub-regions, trajectories, goal.

A moving obstacle is drawn where it is at the shown time (``View.t``: live, or the cycle the
Timeline replays) by setting its node's position, with its velocity arrow (ARROW_S of travel)
on top; the planner's tracked estimates are thinner arrows. With Edit field on, every obstacle
stands where it is at t = 0, the position a drag edits; in the ``velocity`` mode a gizmo at each
arrow's tip (at the centre of a standing obstacle) sets the velocity.

Built once per field; ``update(view)`` changes handles in place (``.points``, ``.position``,
``.vertices``) and only touches what changed since the last call. A gizmo's drop and a click
report the obstacle as drawn; a drop the server refuses puts the gizmo back, and the refusal
goes to the tab that dropped it.

viser 1.1 reports clicks on meshes, not on line segments: each candidate trajectory of the
shown cycle also gets a transparent band (``geometry.ribbon``) whose click names the
candidate by its run, cycle and place in the plan (``CandidateKey``), never by what is drawn
when the click arrives.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import viser
import viser.transforms as vtf

from agv_core.planning.plan import Trajectory
from agv_core.sensing.tracking import Track, TrackingSettings
from agv_core.sim.scenario import Obstacle, Scenario
from app import geometry as geo
from app import style
from app.refusal import Notifier, Notify, RefusedError, guarded
from app.runner import View
from app.style import ARROW_S, REGION_STYLE, TRAJECTORY_STYLE
from app.truck import Truck

# the gizmos: hidden, x/y arrows and square, yaw ring, x/y arrows at each velocity arrow's tip
EDIT_MODES = ("off", "move", "turn", "velocity")
GIZMO_SCALE = 10.0
TIP_SCALE = 6.0
NODE_Z = geo.OBSTACLE_HEIGHT + 0.5  # [m] an obstacle's node (gizmo, arrow, tip) over its top
PATH_PERIOD_S = 0.5  # the driven path is resent at most this often
ObstacleMoved = Callable[[Obstacle, tuple[float, float], float], None]
ObstacleClicked = Callable[[Obstacle], None]
ObstacleVelocity = Callable[[Obstacle, tuple[float, float]], None]
PICK_HALF_WIDTH = 1.5  # [m] half the width of a candidate's clickable band
PICK_Z = 0.5  # [m] the bands' height; each next candidate's 1 cm higher (no coplanar faces)


@dataclass(frozen=True)
class CandidateKey:
    """A candidate as it was drawn: the run, the recorded cycle and its place in that plan."""

    run: int
    cycle: int
    index: int


CandidateClicked = Callable[[viser.ClientHandle, CandidateKey], None]


class Scene:
    """Owns every scene handle of the server (shared by all browser tabs)."""

    def __init__(
        self,
        server: viser.ViserServer,
        on_moved: ObstacleMoved,
        on_clicked: ObstacleClicked,
        notifier: Notifier,
        on_candidate: CandidateClicked = lambda _client, _key: None,
        on_velocity: ObstacleVelocity = lambda _obstacle, _velocity: None,
    ) -> None:
        self.server = server
        self.on_moved, self.on_clicked, self.notifier = on_moved, on_clicked, notifier
        self.on_candidate, self.on_velocity = on_candidate, on_velocity
        scene = server.scene
        self.truck = Truck(server)
        self.rays = self._lines("/lidar/rays", (200, 200, 200), 1.0)
        self.hits = scene.add_point_cloud(
            "/lidar/hits",
            np.zeros((1, 3), dtype=np.float32),
            style.RAY_HIT,
            point_size=0.8,
            point_shape="circle",
            precision="float32",
        )
        self.ray_choice = "some"  # one of geometry.RAY_CHOICES
        self.edit_mode = "off"  # one of EDIT_MODES
        self.regions = {
            key: scene.add_mesh_simple(
                f"/regions/{key}",
                np.zeros((3, 3)),
                np.array([[0, 1, 2]]),
                color=colour,
                opacity=opacity,
                side="double",
                cast_shadow=False,
                receive_shadow=False,
            )
            for key, (colour, opacity) in REGION_STYLE.items()
        }
        self.outlines = self._lines("/regions/outlines", style.OUTLINE, 1.0)
        self.candidates = {
            key: self._lines(f"/trajectories/{key}", colour, width)
            for key, (colour, width) in TRAJECTORY_STYLE.items()
        }
        self.picks: list[viser.MeshHandle] = []  # the shown cycle's candidates, clickable
        self._picked_of: tuple[int, int] | None = None  # (run, cycle) of the picks
        self._clicked: dict[int, viser.LineSegmentsHandle] = {}  # client id: its highlight
        self._clicked_lock = threading.Lock()
        self.tracked = self._lines("/tracks/velocity", style.TRACKED, style.TRACKED_WIDTH)
        self.path = self._lines("/path", style.PATH, 2.0)
        self.ghost = self._lines("/baseline/path", style.GHOST, 2.5)
        self._ghost_of = None  # the baseline drawn
        self.obstacles: list[
            tuple[viser.TransformControlsHandle | viser.FrameHandle, viser.MeshHandle]
        ] = []
        self.origins: list[tuple[float, float]] = []  # each obstacle's centroid at t = 0
        self.arrows: dict[int, viser.LineSegmentsHandle] = {}  # obstacle index: its arrow
        self.tips: dict[int, viser.TransformControlsHandle] = {}  # in the velocity mode
        self._moved_t: float | None = None  # the time the moving obstacles are drawn at
        self.drawn: tuple[Obstacle, ...] = ()
        self.ground = None
        self.goal = None
        self._drawn_cycle: tuple[int, int, bool] | None = None  # (run, cycle, replay)
        self._path_t = -1.0
        self._field_key: tuple | None = None

    def _lines(self, name: str, colour: tuple[int, int, int], width: float):
        return self.server.scene.add_line_segments(
            name, np.zeros((1, 2, 3)), colour, thickness=width, thickness_units="screen"
        )

    # -- field --------------------------------------------------------------------------------
    def show_field(self, scenario: Scenario) -> None:
        """(Re)draw ground, goal and obstacles when the field differs from what is drawn."""
        key = (scenario.name, scenario.goal, scenario.obstacles, self.edit_mode)
        if key == self._field_key:
            return
        self._field_key = key
        scene = self.server.scene
        with self.server.atomic():
            for handle in (*self.arrows.values(), *self.tips.values()):
                handle.remove()
            for gizmo, prism in self.obstacles:
                prism.remove()
                gizmo.remove()
            self.obstacles, self.origins, self.arrows, self.tips = [], [], {}, {}
            self._moved_t = None
            self.drawn = scenario.obstacles
            s, g = scenario.start, scenario.goal
            cx, cy, size = geo.ground((s.x, s.y), (g.x, g.y))
            self.ground = scene.add_grid(
                "/ground",
                size,
                size,
                plane="xy",
                cell_size=10.0,
                section_size=50.0,
                position=(cx, cy, 0.0),
            )
            self.goal = scene.add_line_segments(
                "/goal/arrow",
                geo.goal_arrow(g.x, g.y, g.phi_g),
                style.GOAL,
                thickness=5.0,
                thickness_units="screen",
            )
            scene.add_icosphere(
                "/goal/marker",
                radius=g.tolerance,
                color=style.GOAL,
                position=(g.x, g.y, 0.0),
                opacity=0.35,
            )
            scene.add_label("/goal/label", "goal", position=(g.x, g.y, 3.0))
            for i, (obstacle, polygon) in enumerate(
                zip(scenario.obstacles, scenario.world().obstacles, strict=True)
            ):
                self._add_obstacle(i, obstacle, polygon)

    def _add_obstacle(self, i: int, obstacle: Obstacle, polygon) -> None:
        c = polygon.centroid
        at = (c.x, c.y, NODE_Z)
        mode = self.edit_mode
        if mode in ("off", "velocity"):  # no gizmo: a plain frame holds the prism
            gizmo = self.server.scene.add_frame(f"/obstacles/o{i}", show_axes=False, position=at)
        else:
            gizmo = self.server.scene.add_transform_controls(
                f"/obstacles/o{i}",
                scale=GIZMO_SCALE,
                active_axes=(True, True, False),
                disable_rotations=mode != "turn",
                disable_axes=mode == "turn",
                disable_sliders=mode == "turn",
                depth_test=False,
                position=at,
            )
        vertices, faces = geo.prism(polygon, (c.x, c.y))
        vertices[:, 2] -= NODE_Z
        prism = self.server.scene.add_mesh_simple(
            f"/obstacles/o{i}/prism", vertices, faces, color=style.OBSTACLE
        )
        self.origins.append((c.x, c.y))
        drawn = (gizmo, obstacle, at)

        def dropped(_notify: Notify, event) -> None:
            # The gizmos go at the next redraw after Edit field is set to off; a drop before
            # then must not move the obstacle.
            if getattr(event, "phase", "end") == "end" and self.edit_mode != "off":
                self._drop(*drawn)

        if mode in ("move", "turn"):
            gizmo.on_update(guarded(self.notifier, dropped))
        prism.on_click(guarded(self.notifier, lambda _notify, _e: self.on_clicked(obstacle)))
        self.obstacles.append((gizmo, prism))
        vx, vy = obstacle.velocity
        if obstacle.moving:
            self.arrows[i] = self.server.scene.add_line_segments(
                f"/obstacles/o{i}/velocity",
                geo.velocity_arrow(0.0, 0.0, vx, vy, 0.0, ARROW_S),
                style.VELOCITY,
                thickness=style.VELOCITY_WIDTH,
                thickness_units="screen",
            )
        if mode == "velocity":
            self._add_tip(i, obstacle)

    def _add_tip(self, i: int, obstacle: Obstacle) -> None:
        """A gizmo at the tip of obstacle ``i``'s arrow (its centre when it stands)."""
        vx, vy = obstacle.velocity
        tip = self.server.scene.add_transform_controls(
            f"/obstacles/o{i}/tip",
            scale=TIP_SCALE,
            active_axes=(True, True, False),
            disable_rotations=True,
            depth_test=False,
            position=(vx * ARROW_S, vy * ARROW_S, 0.0),
        )

        def dropped(_notify: Notify, event) -> None:
            if getattr(event, "phase", "end") == "end" and self.edit_mode == "velocity":
                self._drop_tip(tip, obstacle)

        tip.on_update(guarded(self.notifier, dropped))
        self.tips[i] = tip

    def drop_tip(self, i: int) -> None:
        """Obstacle ``i``'s velocity gizmo was let go, as at the end of its drag."""
        self._drop_tip(self.tips[i], self.drawn[i])

    def _drop_tip(self, tip, obstacle: Obstacle) -> None:
        """Report the velocity the tip's place gives; put the tip back if that raises."""
        vx, vy = obstacle.velocity
        try:
            with np.errstate(all="ignore"):  # a client's pose can be anything: checked later
                p = np.asarray(tip.position, dtype=float)
                velocity = (float(p[0]) / ARROW_S, float(p[1]) / ARROW_S)
            self.on_velocity(obstacle, velocity)
        except Exception:
            tip.position = (vx * ARROW_S, vy * ARROW_S, 0.0)
            raise

    def position_at(self, i: int, t: float) -> tuple[float, float, float]:
        """Where obstacle ``i``'s node is drawn at time ``t``: its centroid at t = 0 moved by
        its velocity times t (a standing one stays)."""
        x0, y0 = self.origins[i]
        vx, vy = self.drawn[i].velocity
        return (x0 + vx * t, y0 + vy * t, NODE_Z)

    def _move_obstacles(self, t: float) -> None:
        """Put the moving obstacles where they are at ``t`` (with Edit field off; on, each
        stays at its t = 0 position, which a drag edits)."""
        if self.edit_mode != "off" or not self.arrows or t == self._moved_t:
            return
        self._moved_t = t
        for i in self.arrows:
            self.obstacles[i][0].position = self.position_at(i, t)

    def drop(self, i: int) -> None:
        """Obstacle ``i``'s gizmo was let go, as at the end of its drag."""
        x0, y0 = self.origins[i]
        self._drop(self.obstacles[i][0], self.drawn[i], (x0, y0, NODE_Z))

    def _drop(self, gizmo, obstacle: Obstacle, origin: tuple[float, float, float]) -> None:
        """Report the gizmo's shift and turn since it was drawn; put it back if that raises."""
        try:
            with np.errstate(all="ignore"):  # a client's pose can be anything: checked later
                p = np.asarray(gizmo.position, dtype=float)
                wxyz = np.asarray(gizmo.wxyz, dtype=float)
                if wxyz.shape != (4,) or not abs(np.linalg.norm(wxyz) - 1.0) < 1e-3:
                    raise RefusedError("Move refused", "the gizmo's turn is not a rotation")
                yaw = float(vtf.SO3(wxyz).as_rpy_radians().yaw)
                shift = (float(p[0] - origin[0]), float(p[1] - origin[1]))
            self.on_moved(obstacle, shift, yaw)
        except Exception:
            gizmo.position, gizmo.wxyz = origin, (1.0, 0.0, 0.0, 0.0)
            raise

    def set_rays(self, choice: str) -> None:
        """Draw the rays ``choice`` (one of geometry.RAY_CHOICES) shows, from the next update."""
        self.ray_choice = choice
        self._drawn_cycle = None

    def set_edit(self, mode: str) -> None:
        """Show the gizmos for ``mode`` (one of EDIT_MODES), from the next update."""
        self.edit_mode = mode

    # -- live ---------------------------------------------------------------------------------
    def update(self, view: View) -> None:
        with self.server.atomic():
            self.truck.show(view.state, view.pose, view.t)
            self._move_obstacles(view.t)
            if len(view.path) > 1 and abs(view.t - self._path_t) >= PATH_PERIOD_S:
                self._path_t = view.t
                self.path.points = geo.path_segments(np.array(view.path), 0.15)
        if view.baseline is not self._ghost_of:
            self._ghost_of = view.baseline
            path = view.baseline.path if view.baseline is not None else ()
            self.ghost.points = geo.path_segments(np.array(path, dtype=float).reshape(-1, 2), 0.12)
        # The run too: a new run (Reset, a scenario) counts its cycles from 0 again.
        drawn = (view.run, view.cycle, view.replay)
        if view.frame is not None and drawn != self._drawn_cycle:
            self._drawn_cycle = drawn
            self._show_frame(view)

    def _show_frame(self, view: View) -> None:
        frame = view.frame
        plan = frame.plan
        chosen = plan.best.sequence if plan.best is not None else None
        meshes = geo.region_meshes(frame.region, chosen)
        rays, colours = geo.ray_segments(frame.scan, self.ray_choice)
        hits = geo.hit_points(frame.scan, self.ray_choice)
        others = [
            c.trajectory
            for i, c in enumerate(plan.candidates)
            if c.success and i != plan.chosen and c.trajectory is not None
        ]
        failed = [
            c.trajectory for c in plan.candidates if not c.success and c.trajectory is not None
        ]
        with self.server.atomic():
            self.rays.points = rays
            self.rays.colors = colours
            self.hits.points = hits
            self.hits.colors = np.broadcast_to(np.array(style.RAY_HIT, np.uint8), hits.shape)
            for key, (vertices, faces) in meshes.items():
                self.regions[key].vertices = vertices
                self.regions[key].faces = faces
            self.outlines.points = geo.outline_segments(frame.region)
            self.tracked.points = tracked_arrows(frame.tracks)
            chosen_segments = geo.trajectory_segments([plan.trajectory], 0.4)
            self.candidates["chosen"].points = chosen_segments
            if len(plan.trajectory.x) > 1:  # coloured by its planned speed (Legend: scale)
                self.candidates["chosen"].colors = geo.speed_segment_colours(plan.trajectory)
            else:
                self.candidates["chosen"].colors = np.zeros(chosen_segments.shape, np.uint8)
            self.candidates["other"].points = geo.trajectory_segments(others, 0.35)
            self.candidates["failed"].points = geo.trajectory_segments(failed, 0.3)
        self._show_picks(view)

    # -- clicking a candidate -------------------------------------------------------------------
    def _show_picks(self, view: View) -> None:
        """A clickable band over each candidate of the shown cycle, when it is another one
        than drawn; the old ones go, and so does every tab's highlight of a clicked candidate."""
        shown = None if view.record is None else (view.run, view.record.index)
        if shown == self._picked_of:
            return
        self._picked_of = shown
        for pick in self.picks:
            pick.remove()
        self.picks = []
        self.clear_highlights()
        if view.record is None:
            return
        for k, c in enumerate(view.frame.plan.candidates):
            if c.trajectory is None:
                continue
            vertices, faces = geo.ribbon(c.trajectory, PICK_HALF_WIDTH, PICK_Z + 0.01 * k)
            pick = self.server.scene.add_mesh_simple(
                f"/trajectories/pick/c{k}",
                vertices,
                faces,
                color=style.CLICKED,
                opacity=0.0,
                side="double",
                cast_shadow=False,
                receive_shadow=False,
            )
            key = CandidateKey(view.run, view.record.index, k)
            pick.on_click(
                guarded(self.notifier, lambda _n, e, key=key: self.on_candidate(e.client, key))
            )
            self.picks.append(pick)

    def highlight(self, client: viser.ClientHandle, trajectory: Trajectory) -> None:
        """Draw ``trajectory`` (a clicked candidate's) in ``client``'s tab only, until the
        scene shows another cycle."""
        segments = geo.trajectory_segments([trajectory], 0.45)
        with self._clicked_lock:
            old = self._clicked.pop(client.client_id, None)
            if old is not None:
                old.remove()
            self._clicked[client.client_id] = client.scene.add_line_segments(
                "/why/clicked",
                segments,
                style.CLICKED,
                thickness=style.CLICKED_WIDTH,
                thickness_units="screen",
            )

    def clear_highlights(self) -> None:
        with self._clicked_lock:
            clicked, self._clicked = self._clicked, {}
        for handle in clicked.values():
            handle.remove()

    def forget_client(self, client_id: int) -> None:
        """A tab has gone: its highlight with it."""
        with self._clicked_lock:
            self._clicked.pop(client_id, None)


def tracked_arrows(tracks: tuple[Track, ...]) -> np.ndarray:
    """The arrows of the tracks the planner counts as moving (default TrackingSettings): from
    each track's centroid to where its estimated velocity takes it in ARROW_S, just above the
    true arrows."""
    settings = TrackingSettings()
    z = NODE_Z + 0.3
    arrows = [
        geo.velocity_arrow(*track.centroid, *track.velocity, z, ARROW_S)
        for track in tracks
        if track.moving(settings)
    ]
    return np.concatenate(arrows) if arrows else np.zeros((1, 2, 3), dtype=np.float32)
