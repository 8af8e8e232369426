"""Moving obstacles in the web planner, in-process: drawn where they are at the shown time,
their velocity set by dragging an arrow's tip (checked, undone), kept by Download and Upload.

The crossing field (assets/scenarios/crossing.toml): one 4 x 2 m box, corners (-42, 79) and
(-38, 81), so its centroid is (-40, 80) at t = 0, travelling at (5, 0) m/s.
"""

import math

import numpy as np
import pytest
import viser

from agv_core.sensing.tracking import Track, TrackingSettings
from agv_core.sim.scenario import dumps, load, parse
from app import geometry as geo
from app.catalogue import SCENARIOS
from app.refusal import RefusedError
from app.scene import tracked_arrows
from app.server import PlannerApp, with_settings
from tests.app.test_app_inprocess import wait_for
from tests.app.test_timeline import steps

CROSSING = SCENARIOS / "crossing.toml"
TOP = geo.OBSTACLE_HEIGHT + 0.5  # the height of an obstacle's node


@pytest.fixture
def app():
    planner = PlannerApp(load(CROSSING), port=0)
    planner.start()
    yield planner
    planner.stop()


def drawn_at(app, x: float, y: float) -> bool:
    drawn = app.scene.obstacles  # empty while the draw thread redraws the field
    return bool(drawn) and np.allclose(drawn[0][0].position, (x, y, TOP), atol=1e-6)


def arrow_ends_at(app, i: int, end: tuple[float, float, float]) -> bool:
    """Obstacle i's velocity arrow ends at `end` (False while the draw thread redraws)."""
    arrow = app.scene.arrows.get(i)
    return arrow is not None and np.allclose(arrow.points[0][1], end)


def move_gizmo(app):
    """Obstacle 0's move gizmo, once the draw thread has drawn it (None before)."""
    drawn = app.scene.obstacles
    if drawn and isinstance(drawn[0][0], viser.TransformControlsHandle):
        return drawn[0][0]
    return None


def velocity_mode(app):
    app.scene.set_edit("velocity")
    wait_for(lambda: 0 in app.scene.tips, what="the velocity gizmos")
    return app.scene.tips[0]


def test_velocity_arrow_runs_one_second_of_travel_with_a_head():
    arrow = geo.velocity_arrow(10.0, 20.0, 4.0, 0.0, 1.0, 1.0)
    assert arrow.shape == (3, 2, 3)
    np.testing.assert_allclose(arrow[0], [[10.0, 20.0, 1.0], [14.0, 20.0, 1.0]])
    # each head stroke: a quarter of the 4 m shaft, back from the tip at 25 deg either side
    back = (-math.cos(math.radians(25.0)), math.sin(math.radians(25.0)))
    ends = sorted(tuple(stroke[1][:2]) for stroke in arrow[1:])
    assert ends[0] == pytest.approx((14.0 + back[0], 20.0 - back[1]), abs=1e-5)
    assert ends[1] == pytest.approx((14.0 + back[0], 20.0 + back[1]), abs=1e-5)


def test_only_tracks_counted_as_moving_get_an_estimate_arrow():
    seen = np.zeros((0, 2))
    moving = Track(
        1, 0.5, (10.0, 20.0), seen, (4.0, 3.0), 1, measured=((4.0, 3.0),), evident=(True,)
    )
    slow = Track(2, 0.5, (0.0, 0.0), seen, (0.5, 0.0), 1, measured=((0.5, 0.0),), evident=(True,))
    unmeasured = Track(3, 0.5, (5.0, 5.0), seen)
    arrows = tracked_arrows((moving, slow, unmeasured))
    assert arrows.shape == (3, 2, 3)  # one arrow: a shaft and two head strokes
    np.testing.assert_allclose(arrows[0][:, :2], [[10.0, 20.0], [14.0, 23.0]])
    assert arrows[0][0][2] > geo.OBSTACLE_HEIGHT  # above the walls
    assert not tracked_arrows((slow, unmeasured)).any()


def test_the_planners_estimate_of_the_box_is_drawn_near_its_true_velocity(app):
    steps(app, 2)
    frame = app.runner.view().frame
    moving = [tr for tr in frame.tracks if tr.moving(TrackingSettings())]
    assert len(moving) == 1  # the box, seen from 80 m at the second scan
    (vx, vy), (cx, cy) = moving[0].velocity, moving[0].centroid
    assert (
        math.hypot(vx - 5.0, vy) < 1.5
        and math.hypot(cx + 40.0 - 5.0 * frame.t_start, cy - 80.0) < 3.0
    )
    wait_for(
        lambda: np.allclose(app.scene.tracked.points[0][:, :2], [[cx, cy], [cx + vx, cy + vy]]),
        what="the estimate's arrow",
    )


def test_a_moving_obstacle_is_drawn_where_it_is_live_and_on_the_timeline(app):
    assert drawn_at(app, -40.0, 80.0)  # t = 0
    np.testing.assert_allclose(app.scene.arrows[0].points[0], [[0, 0, 0], [5.0, 0, 0]], atol=1e-6)
    t = steps(app, 2)
    assert t > 0.0
    wait_for(lambda: drawn_at(app, -40.0 + 5.0 * t, 80.0), what="the box 5 m/s * t along x")
    r = app.runner.records()[1]
    assert r.t > 0.0
    app.runner.show_record(1)  # the second cycle
    wait_for(lambda: drawn_at(app, -40.0 + 5.0 * r.t, 80.0), what="the box at the replayed t")
    app.runner.show_record(None)
    wait_for(lambda: drawn_at(app, -40.0 + 5.0 * t, 80.0), what="the box back at live t")
    app.scene.set_edit("move")  # editing: the box stands where it is at t = 0
    wait_for(lambda: drawn_at(app, -40.0, 80.0), what="the box at its t = 0 position")


def test_dragging_the_tip_sets_the_velocity_and_undo_takes_it_back(app):
    tip = velocity_mode(app)
    assert tuple(tip.position) == pytest.approx((5.0, 0.0, 0.0))
    tip.position = (0.0, -3.0, 0.0)  # 3 m in 1 s of arrow: 3 m/s towards -y
    app.scene.drop_tip(0)
    assert app.runner.scenario.obstacles[0].velocity == (0.0, -3.0)
    wait_for(lambda: app.runner.sim.world.velocities == ((0.0, -3.0),), what="the world")
    app.editor.undo()
    assert app.runner.scenario.obstacles[0].velocity == (5.0, 0.0)
    wait_for(lambda: app.runner.sim.world.velocities == ((5.0, 0.0),), what="the undone world")


def test_a_standing_obstacle_gets_a_velocity_from_its_centre(app):
    app.editor.add()
    assert not app.runner.scenario.obstacles[1].moving
    velocity_mode(app)
    wait_for(lambda: 1 in app.scene.tips, what="the added square's gizmo")
    tip = app.scene.tips[1]
    assert tuple(tip.position) == pytest.approx((0.0, 0.0, 0.0))
    assert 1 not in app.scene.arrows  # a standing obstacle has no arrow
    tip.position = (3.0, 4.0, 0.0)
    app.scene.drop_tip(1)
    assert app.runner.scenario.obstacles[1].velocity == (3.0, 4.0)
    wait_for(lambda: 1 in app.scene.arrows, what="its arrow")
    assert math.hypot(*app.scene.arrows[1].points[0][1][:2]) == pytest.approx(5.0)


@pytest.mark.parametrize(
    ("dragged", "why"),
    [
        ((math.nan, 0.0), "finite"),
        ((math.inf, 1.0), "finite"),
        ((30.0, 40.01), "faster than an obstacle may be \\(50 m/s\\)"),  # |v| = 50.008
    ],
)
def test_a_bad_velocity_is_refused_and_changes_nothing(app, dragged, why):
    tip = velocity_mode(app)
    before, world = app.runner.scenario, app.runner.sim.world
    tip.position = (*dragged, 0.0)
    with pytest.raises(RefusedError, match=why):
        app.scene.drop_tip(0)
    assert app.runner.scenario is before and app.runner.sim.world is world
    assert tuple(tip.position) == pytest.approx((5.0, 0.0, 0.0))  # put back
    with pytest.raises(RefusedError, match="no edit to undo"):
        app.editor.undo()


def test_the_fastest_allowed_velocity_is_taken(app):
    tip = velocity_mode(app)
    tip.position = (30.0, 40.0, 0.0)  # |v| = 50 m/s, LIMITS.obstacle_speed
    app.scene.drop_tip(0)
    assert app.runner.scenario.obstacles[0].velocity == (30.0, 40.0)


def test_moving_growing_and_downloading_keep_the_velocity_and_an_upload_moves(app):
    gizmo_mode = app.scene.set_edit
    gizmo_mode("move")
    wait_for(lambda: move_gizmo(app) is not None, what="the move gizmo")
    gizmo = move_gizmo(app)
    gizmo.position = (-40.0, 90.0, TOP)  # 10 m towards +y
    app.scene.drop(0)
    app.editor.select(app.runner.scenario.obstacles[0])
    app.editor.resize(grow=True)
    moved = app.runner.scenario.obstacles[0]
    assert moved.velocity == (5.0, 0.0)
    c = moved.polygon().centroid
    assert (c.x, c.y) == pytest.approx((-40.0, 90.0))
    assert moved.polygon().area == pytest.approx(4.0 * 2.0 * 1.25**2)
    text = dumps(with_settings(app.runner.scenario, app.runner.settings))  # what Download sends
    assert "velocity = [5.0, 0.0]" in text
    back = parse(text, "downloaded.toml", "downloaded")
    assert back.obstacles == app.runner.scenario.obstacles
    # Uploaded with another velocity, the box moves with it (edit off: it is drawn moving).
    gizmo_mode("off")
    notes: list = []
    uploaded = text.replace("velocity = [5.0, 0.0]", "velocity = [0.0, -2.0]")
    assert app.upload("up.toml", uploaded.encode(), lambda *a: notes.append(a))
    wait_for(lambda: app.runner.scenario.obstacles[0].velocity == (0.0, -2.0), what="the load")
    wait_for(lambda: arrow_ends_at(app, 0, (0.0, -2.0, 0.0)), what="the uploaded box's arrow")
    t = steps(app, 2)
    wait_for(lambda: drawn_at(app, -40.0, 90.0 - 2.0 * t), what="the uploaded box at t")


def test_a_velocity_that_brings_the_box_onto_the_truck_now_is_refused(app):
    t = steps(app, 4)
    s = app.runner.view().state
    # the box's centroid onto the truck's front axle at the shown time: (-40, 80) + v t
    velocity = ((s.front_x + 40.0) / t, (s.front_y - 80.0) / t)
    assert math.hypot(*velocity) < 50.0  # allowed as a speed: only where it takes the box is not
    tip = velocity_mode(app)
    before = app.runner.scenario
    tip.position = (*velocity, 0.0)
    with pytest.raises(RefusedError, match="on the truck"):
        app.scene.drop_tip(0)
    assert app.runner.scenario is before
