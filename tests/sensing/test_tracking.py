"""Tracking moving objects between scans and the scan shortened to where they will be."""

import itertools
import math

import numpy as np
import pytest
from shapely.geometry import Point

from agv_core.sensing import LidarParams, box, scan
from agv_core.sensing.tracking import (
    Track,
    Tracker,
    TrackingSettings,
    covered,
    earliest_arrival,
    meeting,
    pieces,
    predicted_scan,
)

SENSOR = (0.0, 0.0, math.pi / 2)  # at the origin, looking along +y
DT = 0.5  # the replanning period: one scan every 0.5 s


def crossing_box(t: float, start=(-20.0, 40.0), v=(5.0, 0.0)):
    """A 4 x 2 m box (long side along x) whose centre starts at ``start``, moving at v."""
    return box((start[0] + v[0] * t, start[1] + v[1] * t), 4.0, 2.0)


def track_box(params: LidarParams, times, **kw):
    tracker = Tracker()
    for t in times:
        seen = tracker.update(scan(SENSOR, [crossing_box(t, **kw)], params), t)
    return seen


def test_earliest_arrival_against_hand_computed_times():
    # 10 t + 1.5 t^2 = 50 gives t = (-10 + 20) / 3, and the truck is then at 20 m/s
    assert earliest_arrival(50.0, 10.0, 3.0, 20.0) == pytest.approx(10.0 / 3.0)
    # 100 m more at the top speed of 20 m/s
    assert earliest_arrival(150.0, 10.0, 3.0, 20.0) == pytest.approx(10.0 / 3.0 + 5.0)
    assert earliest_arrival(0.0, 10.0, 3.0, 20.0) == 0.0
    # from rest: t = sqrt(2 d / a)
    assert earliest_arrival(6.0, 0.0, 3.0, 20.0) == pytest.approx(2.0)


def test_meeting_times_against_hand_computed_ones():
    """Points 29 m ahead closing at 10 m/s, met within 3 m: by a truck holding 10 m/s when
    26 - 10 t = 10 t; by one from rest at 3 m/s^2 when 26 - 10 t = 1.5 t^2; never, within
    10 s, by one that stands while they move away."""
    points = np.array([[0.0, 29.0], [1.0, 29.0]])
    sensor = Point(0.0, 0.0)
    v = (0.0, -10.0)
    assert meeting(points, v, sensor, 3.0, lambda t: 10.0 * t, 10.0) == pytest.approx(1.3, abs=2e-3)
    from_rest = meeting(points, v, sensor, 3.0, lambda t: covered(t, 0.0, 3.0, 20.0), 10.0)
    assert from_rest == pytest.approx(2.0, abs=2e-3)
    assert meeting(points, (0.0, 10.0), sensor, 3.0, lambda t: 0.0, 10.0) is None
    assert covered(10.0 / 3.0, 10.0, 3.0, 20.0) == pytest.approx(50.0)


def test_a_box_in_front_of_a_wall_cuts_it_in_two_and_only_the_box_is_whole():
    """The wall reaches out of range on both sides and the box hides a stretch of it: the
    wall's two pieces end out of range and beside the nearer box."""
    wall = box((0.0, 60.0), 400.0, 2.0)
    found = pieces(scan(SENSOR, [crossing_box(0.0), wall]))
    assert len(found) == 3
    near, *far = sorted(found, key=lambda p: p.extent)
    assert near.whole and near.extent < 5.0
    assert near.centroid[1] < 41.0
    assert not any(p.whole for p in far)


def test_an_object_reaching_out_of_range_is_not_whole():
    long_box = box((0.0, 95.0), 4.0, 20.0, angle=math.pi / 2)  # from y = 93 to y = 97 ... 105
    (piece,) = pieces(scan(SENSOR, [long_box]))
    assert not piece.whole


def test_an_object_seen_once_has_no_velocity_and_does_not_move():
    (track,) = track_box(LidarParams(), [0.0])
    assert track.velocity is None
    assert not track.moving(TrackingSettings())


@pytest.mark.parametrize("resolution_deg", [0.5, 0.1])
def test_the_velocity_estimate_is_within_the_ray_spacing_bound_of_the_truth(resolution_deg):
    """The box stays left of the sensor, so the LIDAR sees the same two faces (the near one and
    the right one) all along: the centroid of what it sees keeps a fixed offset from the box's
    centre, except that each end of the seen outline lies up to one ray spacing s = r eps short
    of the corner. Each measured displacement is then off by at most 2 s, each velocity
    measurement by 2 s / DT, and the filter (a convex combination of measurements) by as much.
    """
    params = LidarParams(resolution_deg=resolution_deg)
    times = [k * DT for k in range(5)]  # the box's centre goes from x = -20 to -10
    (track,) = track_box(params, times)
    r_far = math.hypot(22.0, 41.0)  # the farthest corner seen
    bound = 2.0 * r_far * math.radians(resolution_deg) / DT
    assert track.updates == 4
    error = math.hypot(track.velocity[0] - 5.0, track.velocity[1] - 0.0)
    assert error <= bound
    assert track.moving(TrackingSettings())


def test_a_standing_box_seen_from_one_place_is_at_rest():
    (track,) = track_box(LidarParams(), [k * DT for k in range(5)], v=(0.0, 0.0))
    assert track.updates == 4 and track.velocity == pytest.approx((0.0, 0.0), abs=1e-9)
    assert not track.moving(TrackingSettings())


NEARER = box((-1.5, 20.0), 3.0, 1.0)  # seen from 90 to 98.7 deg: hides what lies behind it


def spacing_bound(r: float, params: LidarParams | None = None) -> float:
    """How far off a velocity measured from one end over DT can be [m/s]: the end falls up to
    one ray spacing r eps short of the object's corner in each of the two sightings."""
    params = params or LidarParams()
    return 2.0 * r * math.radians(params.resolution_deg) / DT


def test_a_piece_hidden_at_one_end_measures_the_velocity_by_its_uncut_end():
    """A box behind a nearer one that hides its right end: the seen part's centroid moves with
    the view, not with the box, but its left end is the box's own corner (97.3-105.7 deg at
    t = 0), which moves with the box."""
    tracker = Tracker()
    far_box = lambda t: box((-8.0 + 2.0 * t, 40.0), 6.0, 2.0)  # noqa: E731
    for t in (0.0, DT, 2 * DT):
        seen = tracker.update(scan(SENSOR, [NEARER, far_box(t)]), t)
    hidden = [p for p in pieces(scan(SENSOR, [NEARER, far_box(2 * DT)])) if p.centroid[1] > 30.0]
    assert len(hidden) == 1 and not hidden[0].whole and hidden[0].ends == (False, True)
    (far,) = [track for track in seen if track.centroid[1] > 30.0]
    error = math.hypot(far.velocity[0] - 2.0, far.velocity[1])
    assert error <= spacing_bound(math.hypot(11.0, 39.0))  # the left corner, farthest at t = 0


def test_an_oncoming_box_behind_a_nearer_one_counts_as_moving():
    """A 6 x 2 m box comes at the sensor at 8 m/s from 60 m, its right part hidden by the
    nearer box all along (as an oncoming car behind a parked one, 96-101 deg at t = 0): its
    uncut left end moves 4 m a scan."""
    tracker = Tracker()
    oncoming = lambda t: box((-9.0, 60.0 - 8.0 * t), 6.0, 2.0)  # noqa: E731
    for t in (0.0, DT, 2 * DT):
        found = [p for p in pieces(scan(SENSOR, [NEARER, oncoming(t)])) if p.centroid[1] > 30.0]
        assert len(found) == 1 and found[0].ends == (False, True)
        seen = tracker.update(scan(SENSOR, [NEARER, oncoming(t)]), t)
    (far,) = [track for track in seen if track.centroid[1] > 30.0]
    error = math.hypot(far.velocity[0], far.velocity[1] + 8.0)
    assert error <= spacing_bound(math.hypot(12.0, 59.0))  # its left corner at t = 0
    assert far.moving(TrackingSettings())


def test_a_standing_box_behind_a_nearer_one_stays_at_rest_as_the_truck_drives_on():
    """Driving on at 10 m/s, the nearer box hides more and more of a standing 12 x 2 m one: the
    seen part's centroid slides 0.9 m, then 1.6 m along it (2-3 m/s), but its uncut left end
    is the box's corner, which stays within a ray spacing: no speed, no motion."""
    standing = box((-8.0, 50.0), 12.0, 2.0)
    settings = TrackingSettings()
    tracker = Tracker(settings)
    centroids = []
    for k in range(3):
        t = k * DT
        sensed = scan((0.0, 10.0 * t, math.pi / 2), [NEARER, standing])
        (far,) = [track for track in tracker.update(sensed, t) if track.centroid[1] > 30.0]
        assert not far.moving(settings)
        centroids.append(far.centroid[0])
    assert min(abs(a - b) for a, b in itertools.pairwise(centroids)) / DT > 1.5
    assert far.updates == 2
    assert math.hypot(*far.velocity) <= spacing_bound(math.hypot(14.0, 49.0))


def test_the_predicted_scan_shortens_the_way_ahead_to_where_the_crossing_box_will_be():
    """The box's near face (y = 39) crosses the sensor's line; the truck at 10 m/s (3 m/s^2,
    at most 20 m/s) can come within the 3 m reach of the face, 39 m or more away, no sooner
    than t0 with 10 t0 + 1.5 t0^2 = 36; the face is then at x in [-22, -18] + 5 (1 + t0),
    which still lies left of the line. Holding 10 m/s the truck meets the face no sooner than
    (39 - 3) / 10 s, and the sweep lasts 10 m / 10 m/s beyond, by when the face has crossed
    the line. So
    the ray straight ahead ends on the widened face, at 39 - 0.5 m, give or take what the
    estimate's error across (its vy) moves the face by t1; and the ray to the box's
    present place keeps its own return."""
    settings = TrackingSettings()
    params = LidarParams()
    tracker = Tracker(settings)
    for t in [k * DT for k in range(3)]:
        sensed = scan(SENSOR, [crossing_box(t)], params)
        tracks = tracker.update(sensed, t)
    (track,) = tracks
    assert track.moving(settings)
    t_now = 2 * DT
    t0 = (-10.0 + math.sqrt(100.0 + 2 * 3.0 * 36.0)) / 3.0
    t1 = 36.0 / 10.0 + settings.pass_length / 10.0
    assert -22.0 + 5.0 * (t_now + t0) < 0.0 < -22.0 + 5.0 * (t_now + t1)
    predicted = predicted_scan(sensed, tracks, 10.0, 20.0, settings)
    ahead = int(np.argmin(np.abs(sensed.angles - math.pi / 2)))
    assert not sensed.hit[ahead]
    assert predicted.hit[ahead]
    drift = abs(track.velocity[1]) * t1
    assert abs(predicted.ranges[ahead] - (39.0 - settings.thickness)) <= drift + 0.02
    toward = int(np.argmin(np.abs(sensed.angles - math.atan2(39.0, -20.0 + 5.0 * t_now))))
    assert sensed.hit[toward] and predicted.ranges[toward] == sensed.ranges[toward]


def test_an_oncoming_box_is_predicted_only_until_it_comes_within_the_clearance():
    """A box coming straight at the standing sensor at 10 m/s, its face 29 m away: the truck,
    from rest at 3 m/s^2, meets it (within the 3 m reach) at t0 with 26 - 10 t0 = 1.5 t0^2,
    t0 = 2 s; at the slowest speed taken, 2 m/s, at 26 / 12 s; the sweep lasts until 10 m /
    2 m/s after that, when the face would be past the sensor; it is cut where it comes within
    ``clearance`` of the sensor, so the ray ahead ends at 3 m and no ray ends nearer."""
    settings = TrackingSettings()
    tracker = Tracker(settings)
    for t in [k * DT for k in range(3)]:
        sensed = scan(SENSOR, [crossing_box(t, start=(0.0, 40.0), v=(0.0, -10.0))])
        tracks = tracker.update(sensed, t)
    predicted = predicted_scan(sensed, tracks, 0.0, 20.0, settings)
    ahead = int(np.argmin(np.abs(sensed.angles - math.pi / 2)))
    assert predicted.ranges[ahead] == pytest.approx(settings.clearance, abs=1e-3)
    assert np.all(predicted.ranges >= settings.clearance - 1e-3)


def test_tracks_are_the_same_for_the_same_scans():
    a = track_box(LidarParams(noise_std=0.05, seed=3), [k * DT for k in range(4)])
    b = track_box(LidarParams(noise_std=0.05, seed=3), [k * DT for k in range(4)])
    assert [(t.id, t.velocity) for t in a] == [(t.id, t.velocity) for t in b]


@pytest.mark.parametrize("name", ["gap", "gain", "window", "min_speed", "keep_out_spread"])
def test_bad_tracking_settings_are_refused(name):
    with pytest.raises(ValueError, match=name):
        TrackingSettings(**{name: -1.0})


def test_a_standing_box_beside_a_fast_truck_is_not_taken_for_moving():
    """Passing a 6 x 6 m box 8 m to the side at 15 m/s the view of it turns, the faces seen
    change and its centroid shifts by more than 1 m/s x DT; its returns still lie on the outline
    seen before, so the measurement is not evident and the box does not count as moving."""
    standing = box((8.0, 30.0), 6.0, 6.0)
    settings = TrackingSettings()
    tracker = Tracker(settings)
    estimates = []
    for k in range(4):
        t = k * DT
        for track in tracker.update(scan((0.0, 15.0 * t, math.pi / 2), [standing]), t):
            assert not track.moving(settings)
            if track.velocity is not None:
                estimates.append(math.hypot(*track.velocity))
    assert max(estimates) > settings.min_speed  # the centroid alone would have said it moves


def test_a_track_predicted_on_moves_its_centroid_and_points_at_its_velocity():
    """Seen at t = 1 s with centroid (2, 3) and returns at (1, 3) and (3, 3), moving at
    (5, -2) m/s: at t = 2.5 s it is 1.5 s on, at (2 + 7.5, 3 - 3) = (9.5, 0)."""
    points = np.array([[1.0, 3.0], [3.0, 3.0]])
    track = Track(0, 1.0, (2.0, 3.0), points, velocity=(5.0, -2.0))
    later = track.at(2.5)
    assert later.t == 2.5
    assert later.centroid == pytest.approx((9.5, 0.0))
    assert later.points == pytest.approx(np.array([[8.5, 0.0], [10.5, 0.0]]))
    assert track.at(1.0) is track
    standing = Track(1, 1.0, (2.0, 3.0), points)
    assert standing.at(2.5) is standing


def test_a_moving_track_out_of_view_is_kept_and_predicted_at_its_velocity():
    """The crossing box (5 m/s along x) is tracked over three scans, then leaves the view
    (the next scans see nothing). It is kept for ``keep_moving`` after its last sighting, not
    only ``keep``; a standing box is dropped after ``keep``. Predicted to 2.5 s, 1.5 s after
    it was last seen, its centroid lies where the last seen centroid plus 1.5 s of the true
    velocity would put it, within what the estimate's error (the two-ray-spacing bound of
    ``spacing_bound``) moves it in that time."""
    settings = TrackingSettings()
    params = LidarParams()
    tracker = Tracker(settings)
    for t in [k * DT for k in range(3)]:
        tracker.update(scan(SENSOR, [crossing_box(t)], params), t)
    (seen,) = tracker.tracks
    assert seen.moving(settings)
    empty = scan(SENSOR, [], params)
    for t in (1.5, 2.0, 2.5, 3.0):
        assert tracker.update(empty, t) == ()
    (kept,) = tracker.tracks
    assert kept.id == seen.id and kept.t == 2 * DT
    predicted = kept.at(2.5)
    expected = (seen.centroid[0] + 5.0 * 1.5, seen.centroid[1])
    error = spacing_bound(math.hypot(*seen.centroid)) * 1.5
    assert math.dist(predicted.centroid, expected) <= error
    tracker.update(empty, 2 * DT + settings.keep_moving + DT)
    assert tracker.tracks == ()
    standing = Tracker(settings)
    for t in [k * DT for k in range(3)]:
        standing.update(scan(SENSOR, [crossing_box(0.0)], params), t)
    standing.update(empty, 2 * DT + settings.keep + DT)
    assert standing.tracks == ()


def test_the_predicted_scan_keeps_the_sweep_of_a_box_gone_out_of_sight_widened():
    """As in the crossing-box case above, but the box is hidden from the scan at 1.5 s (the
    scan sees nothing): the track, last seen at 1 s, is predicted 0.5 s on and its sweep,
    widened by ``thickness`` plus ``spread`` x 0.5 s, still ends the ray straight ahead at
    39 - 0.5 - 0.5 = 38 m (give or take the estimate's error across); without the time the
    predicted scan is the empty scan itself."""
    settings = TrackingSettings()
    params = LidarParams()
    tracker = Tracker(settings)
    for t in [k * DT for k in range(3)]:
        tracker.update(scan(SENSOR, [crossing_box(t)], params), t)
    empty = scan(SENSOR, [], params)
    t_now = 3 * DT
    assert tracker.update(empty, t_now) == ()
    (track,) = tracker.tracks
    t0 = (-10.0 + math.sqrt(100.0 + 2 * 3.0 * 36.0)) / 3.0
    t1 = 36.0 / 10.0 + settings.pass_length / 10.0
    assert -22.0 + 5.0 * (t_now + t0) < 0.0 < -22.0 + 5.0 * (t_now + t1)
    predicted = predicted_scan(empty, tracker.tracks, 10.0, 20.0, settings, t=t_now)
    ahead = int(np.argmin(np.abs(empty.angles - math.pi / 2)))
    assert not empty.hit[ahead] and predicted.hit[ahead]
    widened = settings.thickness + settings.spread * (t_now - track.t)
    drift = abs(track.velocity[1]) * (t_now - track.t + t1)
    assert abs(predicted.ranges[ahead] - (39.0 - widened)) <= drift + 0.02
    unmoved = predicted_scan(empty, tracker.tracks, 10.0, 20.0, settings)
    assert unmoved.ranges[ahead] >= predicted.ranges[ahead]
