"""The waypoint path the tracker follows, kept across camera frames (Algorithm 1's P).

The camera sees the floor from about 0.5 m ahead of the robot centre, 1.1 m
ahead of a towed chair's axle, so the stretch between the chair and the view
is only known from earlier frames. Each new frame's waypoints (in G, paper
Eq. 2-3) therefore replace the held ones from their first point on, and the
held waypoints before that point are kept until the reference point has left
them ``keep_behind_m`` behind:

    held beyond the new first point's foot on the held path -> dropped (replaced)
    held behind the reference point by more than keep_behind -> dropped (used),
      along the point's own lane direction or along the held path
    everything else                                         -> kept, then the new points

The lane direction at each waypoint comes from the waypoints themselves
(central differences), as the vision pipeline gives positions only.
"""

from __future__ import annotations

import math

import numpy as np

from protocol.geometry import FloatArray, PolylineProjector, project_onto_polyline

_WINDOW_FRACTIONS = np.linspace(0.1, 1.0, 10)  # end_curvature's fit windows, of fit_length_m
_sum = np.add.reduce


def lane_directions(points: FloatArray) -> FloatArray:
    """Direction of the lane at each waypoint: central differences, one-sided at the ends."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) < 2:
        raise ValueError(f"lane directions need at least two waypoints, got {len(pts)}")
    ahead = np.vstack([pts[1:], pts[-1:]])
    behind = np.vstack([pts[:1], pts[:-1]])
    d = ahead - behind
    return np.arctan2(d[:, 1], d[:, 0])


def median_spacing(points: FloatArray) -> float:
    """The median distance between successive points: ``np.median`` of the chord lengths
    to the bit (the middle one, or (a + b) / 2 of the two middle ones), without its
    overhead on a few dozen values."""
    ordered = sorted(np.linalg.norm(np.diff(points, axis=0), axis=1).tolist())
    half = len(ordered) // 2
    if len(ordered) % 2:
        return ordered[half]
    return (ordered[half - 1] + ordered[half]) / 2.0


def merge_waypoints(
    held_g: FloatArray,
    held_yaw_rad: FloatArray,
    new_g: FloatArray,
    new_yaw_rad: FloatArray,
    reference_xy: FloatArray,
    *,
    keep_behind_m: float,
    min_spacing_m: float,
) -> tuple[FloatArray, FloatArray]:
    """Held waypoints still useful before the new ones, then the new ones.

    Candidates are the held points before the new first waypoint's foot on the held
    path (arc length along the held path, steadier than the direction of a short new
    set seen at the edge of the view) and not more than ``keep_behind_m`` behind the
    reference point along their own lane direction. Successive frames start only a
    couple of centimetres apart, so the candidates are thinned to ``min_spacing_m``
    (keeping the older point), and new points closer than that to the last kept one
    are dropped: the memory grows at about the waypoint spacing, with no crowded
    points whose chords would make the lane direction noisy.
    """
    new_pts = np.asarray(new_g, dtype=np.float64).reshape(-1, 2)
    new_yaws = np.asarray(new_yaw_rad, dtype=np.float64).reshape(-1)
    held_pts = np.asarray(held_g, dtype=np.float64).reshape(-1, 2)
    held_yaws = np.asarray(held_yaw_rad, dtype=np.float64).reshape(-1)
    if len(new_pts) == 0:
        return held_pts, held_yaws
    if len(held_pts) < 2:
        return new_pts, new_yaws
    s_held = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(held_pts, axis=0), axis=1))])
    _, s_new, _ = project_onto_polyline(held_pts, new_pts[0])
    ref = np.asarray(reference_xy, dtype=np.float64)
    # along each held point's lane direction t_i: (p_i - ref) . t_i
    dx, dy = held_pts[:, 0] - ref[0], held_pts[:, 1] - ref[1]
    along_ref = dx * np.cos(held_yaws) + dy * np.sin(held_yaws)
    # and along the held path: past a corner of more than 90 degrees the entry leg
    # lies ahead along its own direction, though the reference left it long ago
    _, s_ref, _ = project_onto_polyline(held_pts, ref)
    behind = (along_ref > -keep_behind_m) & (s_held > s_ref - keep_behind_m)
    kept: list[int] = []
    arc: list[float] = s_held.tolist()
    for i in np.flatnonzero((s_held < s_new) & behind).tolist():
        if not kept or arc[i] - arc[kept[-1]] >= min_spacing_m:
            kept.append(i)
    if not kept:
        return new_pts, new_yaws
    last = held_pts[kept[-1]]
    first_new = 0
    while first_new < len(new_pts) - 1 and (
        float(np.linalg.norm(new_pts[first_new] - last)) < min_spacing_m
    ):
        first_new += 1
    return (
        np.vstack([held_pts[kept], new_pts[first_new:]]),
        np.concatenate([held_yaws[kept], new_yaws[first_new:]]),
    )


def held_path_offset(held_g: FloatArray, new_g: FloatArray) -> FloatArray | None:
    """The shift (2,) that moves the held path onto a new frame's waypoints where they
    overlap, across the lane only: the median signed distance of the new points from
    the held polyline (those whose foot falls inside it) along the held path's normal
    at the overlap. None without an overlap of three points.

    Successive frames see the same tape, each placed in G with the pose sensor's
    reading at its stamp; the sensor drifts (about 1 cm per sqrt(m) driven), so
    points seen a metre of travel ago sit where that older pose put them, and the
    chair, 1.15 m behind the view, would follow them. The difference between the
    newest frame and the held path over the stretch both cover is that drift's
    increment (plus the readings' white noise); along a straight lane only its
    lateral part is observable, and only it matters.
    """
    held = np.asarray(held_g, dtype=np.float64).reshape(-1, 2)
    new = np.asarray(new_g, dtype=np.float64).reshape(-1, 2)
    if len(held) < 2 or len(new) < 3:
        return None
    projector = PolylineProjector(held)
    length = float(np.sum(np.linalg.norm(np.diff(held, axis=0), axis=1)))
    offsets, headings = [], []
    for point in new:
        d, s, yaw = projector.project(point)
        if 0.0 < s < length:
            offsets.append(d)
            headings.append(yaw)
    if len(offsets) < 3:
        return None
    yaw = float(np.angle(np.mean(np.exp(1j * np.asarray(headings)))))
    return float(np.median(offsets)) * np.array([-math.sin(yaw), math.cos(yaw)])


def end_curvature(
    points_g: FloatArray, *, fit_length_m: float, residual_max_rad: float = 0.02
) -> tuple[float, float]:
    """(curvature, tangent direction) at the last point, fitted on the last chords.

    A chord's direction is the lane's tangent at the chord's midpoint, so along an
    arc the chord angles against their midpoints' arc length lie on a line of slope
    kappa; a least-squares fit averages the waypoints' noise (they come from several
    frames). The window grows from the end in steps of a tenth of ``fit_length_m``
    up to ``fit_length_m`` as long as the fit's r.m.s. residual stays within
    ``residual_max_rad``: a straight stretch before the arc would pull kappa down,
    and it shows as a residual. The tangent at the end is the line's value there.
    """
    pts = np.asarray(points_g, dtype=np.float64).reshape(-1, 2)
    chords = np.diff(pts, axis=0)
    lengths = np.linalg.norm(chords, axis=1)
    angles = np.unwrap(np.arctan2(chords[:, 1], chords[:, 0]))
    mid_s = np.cumsum(lengths) - lengths / 2.0
    end_s = float(np.sum(lengths))
    best = _line_fit(mid_s[-2:], angles[-2:])
    for window in _WINDOW_FRACTIONS * fit_length_m:
        use = mid_s >= end_s - window
        if int(np.count_nonzero(use)) < 3:
            continue
        fit = _line_fit(mid_s[use], angles[use])
        if fit[2] > residual_max_rad:
            break
        best = fit
    slope, intercept, _ = best
    return slope, intercept + slope * end_s


def _line_fit(s: FloatArray, a: FloatArray) -> tuple[float, float, float]:
    """Least-squares a = intercept + slope s: (slope, intercept, r.m.s. residual)."""
    # np.add.reduce(x) / n is np.mean(x) to the bit, without np.mean's overhead
    n = len(s)
    s_mean, a_mean = float(_sum(s)) / n, float(_sum(a)) / n
    spread = float(_sum((s - s_mean) ** 2))
    slope = float(_sum((s - s_mean) * (a - a_mean))) / spread if spread > 0 else 0.0
    intercept = a_mean - slope * s_mean
    residual = math.sqrt(float(_sum((a - intercept - slope * s) ** 2)) / n)
    return slope, intercept, residual


def extend_along_curvature(
    points_g: FloatArray,
    lane_yaw_rad: FloatArray,
    *,
    fit_length_m: float,
    extend_m: float,
    spacing_m: float,
    min_curvature_per_m: float,
) -> tuple[FloatArray, FloatArray]:
    """Continue a curving path along a circle of its final curvature, ``extend_m`` long.

    A towed chair puts the camera about 0.9 m ahead of the axle along its heading,
    so on an arc of radius ~1.25 m the tape leaves the view for most of the turn;
    the predicted waypoints carry the chair through until the camera sees the lane
    again and real waypoints replace them. A path whose end is straighter than
    ``min_curvature_per_m`` is not extended: a lane that ends there really ends
    (and the robot stops, Algorithm 1).
    """
    pts = np.asarray(points_g, dtype=np.float64).reshape(-1, 2)
    yaws = np.asarray(lane_yaw_rad, dtype=np.float64).reshape(-1)
    if len(pts) < 3 or extend_m <= 0.0:
        return pts, yaws
    kappa, tangent = end_curvature(pts, fit_length_m=fit_length_m)
    if abs(kappa) < min_curvature_per_m:
        return pts, yaws
    s = np.arange(1, int(extend_m / spacing_m) + 1) * spacing_m
    heading = tangent + kappa * s
    # the circle through the end point, tangent to the lane direction there
    x = pts[-1, 0] + (np.sin(heading) - math.sin(tangent)) / kappa
    y = pts[-1, 1] - (np.cos(heading) - math.cos(tangent)) / kappa
    return np.vstack([pts, np.column_stack([x, y])]), np.concatenate([yaws, heading])


def along_path_distance(
    points_g: FloatArray,
    from_xy: FloatArray,
    to_xy: FloatArray,
    *,
    reach_m: float,
    lateral_m: float = math.inf,
) -> float | None:
    """Distance along the waypoint polyline from one point's foot to another's.

    None when ``to_xy`` is not on the known path yet: its foot is the polyline's
    end and it lies more than ``reach_m`` from it (beyond what has been seen), or
    it lies more than ``lateral_m`` beside the path (a leg beyond a sharp corner
    that turns back past the station, 120-135 degrees: the foot on the entry leg
    is not the station).
    """
    pts = np.asarray(points_g, dtype=np.float64).reshape(-1, 2)
    if len(pts) < 2:
        return None
    target = np.asarray(to_xy, dtype=np.float64)
    off, s_to, _ = project_onto_polyline(pts, target)
    length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    if s_to >= length - 1e-9 and float(np.linalg.norm(target - pts[-1])) > reach_m:
        return None
    if s_to <= 0.0:  # before the path's start: beside the first chord's line, not its end
        off = _beside_first_chord(pts, target)
    if abs(off) > lateral_m:
        return None
    source = np.asarray(from_xy, dtype=np.float64)
    _, s_from, _ = project_onto_polyline(pts, source)
    return _before_start(pts, target, s_to) - _before_start(pts, source, s_from)


def _beside_first_chord(pts: FloatArray, point: FloatArray) -> float:
    """Distance of ``point`` from the line through the path's first chord."""
    chord = pts[1] - pts[0]
    length = float(np.linalg.norm(chord))
    if length < 1e-12:
        return float(np.linalg.norm(point - pts[0]))
    rel = point - pts[0]
    return float(chord[0] * rel[1] - chord[1] * rel[0]) / length


def _before_start(pts: FloatArray, point: FloatArray, s_m: float) -> float:
    """A foot at the path's start may lie before it: then its (negative) distance along
    the first chord. Without waypoint memory the path starts where the camera's view
    does, 1.4 m ahead of a towed chair's axle, so this is most of the way to a stop."""
    if s_m > 0.0:
        return s_m
    chord = pts[1] - pts[0]
    length = float(np.linalg.norm(chord))
    if length < 1e-12:
        return s_m
    return min(0.0, float((point - pts[0]) @ chord) / length)


def before_end(
    points: FloatArray,
    end_xy: FloatArray,
    end_yaw_rad: float,
    *,
    margin_m: float = 0.0,
    lateral_m: float = 0.05,
    near_m: float = 0.30,
) -> int:
    """How many leading points lie before a path end the robot must stop on.

    The end is a point on the tape with the tape's direction arriving there. A point
    ends the prefix once it is past the line through the end across that direction
    (more than ``-margin_m`` along), or within ``near_m`` of that line but more than
    ``lateral_m`` to the side: the tape turning a corner at the end, or the view
    reaching a tape beyond it.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    d = np.array([math.cos(end_yaw_rad), math.sin(end_yaw_rad)])
    rel = pts - np.asarray(end_xy, dtype=np.float64).reshape(2)
    along = rel @ d
    lateral = np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0])
    beyond = (along > -margin_m) | ((along > -near_m) & (lateral > lateral_m))
    hits = np.flatnonzero(beyond)
    return int(hits[0]) if len(hits) else len(pts)
