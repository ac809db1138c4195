"""CornerLatch: freeze on the arc, release on a straight lane along the exit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from vision_scenes import Plan, hsv_bgr

from protocol.geometry import Pose2D
from protocol.robot import CameraSpec
from robot_agent.vision.lane_mask import LaneColor
from robot_agent.vision.latch import CornerLatch, LatchState, LatchTransitionError
from robot_agent.vision.pipeline import LanePerception
from robot_agent.vision.settings import VisionSettings

RED = hsv_bgr(178)
VERTEX_G = np.array([3.0, 1.0])
LANE_G = np.array([[0.0, 1.0], VERTEX_G, [3.0, 4.0]])  # east, then a square left turn north
R_ARC = VisionSettings().r_arc_m


def _frame(g_T_c1: Pose2D) -> np.ndarray:
    return Plan().lane(g_T_c1.inverse().apply(LANE_G), RED).render(noise=2.0)


def _arc_pose(angle_rad: float) -> Pose2D:
    """A camera pose on the virtual arc (centre (2.5, 1.5)), heading along it."""
    centre = VERTEX_G + np.array([-R_ARC, R_ARC])
    p = centre + R_ARC * np.array([math.sin(angle_rad), -math.cos(angle_rad)])
    return Pose2D(float(p[0]), float(p[1]), angle_rad)


def test_freeze_through_the_corner_and_release_on_the_exit() -> None:
    perception, latch = LanePerception(CameraSpec()), CornerLatch()
    camera = LaneColor.named("red")
    events = []
    frozen_at = None
    # approach along the entry, 5 cm per frame, until the corner is seen
    for x in np.arange(0.8, 2.5, 0.05):
        pose = Pose2D(float(x), 1.0, 0.0)
        out = latch.update(perception.process(_frame(pose), camera), pose)
        events.append(out.event)
        if out.event == "froze":
            frozen_at = pose
            waypoints = out.waypoints_g
            break
        assert out.waypoints_g is not None and out.state is LatchState.TRACKING
    assert frozen_at is not None, f"no corner seen on the approach: {events}"
    vertex_ahead = VERTEX_G[0] - frozen_at.x_m
    assert 0.6 < vertex_ahead < 1.15, "the corner is frozen while the vertex is still in view"
    # the frozen waypoints round the corner on the virtual arc, in G
    centre = VERTEX_G + np.array([-R_ARC, R_ARC])
    assert waypoints is not None
    assert (np.abs(np.hypot(*(waypoints - centre).T) - R_ARC) < 0.02).sum() >= 5
    assert waypoints[-1][1] > VERTEX_G[1] + R_ARC  # and go on north along the exit

    # driving the arc: the image keeps showing the corner or a slanted exit: frozen
    held = [latch.update(perception.process(_frame(p), camera), p) for p in
            (_arc_pose(a) for a in np.radians([5, 20, 35, 50]))]  # fmt: skip
    assert all(o.state is LatchState.FROZEN and o.waypoints_g is None for o in held)

    # near the arc's end, turned onto the exit but before T2: a straight tape without
    # intersection, along the exit line, releases
    pose = _arc_pose(math.radians(75))
    assert pose.y_m < VERTEX_G[1] + R_ARC
    out = latch.update(perception.process(_frame(pose), camera), pose)
    assert out.event == "released" and out.state is LatchState.TRACKING
    assert out.waypoints_g is not None
    assert np.abs(out.waypoints_g[:, 0] - 3.0).max() < 0.01


def test_past_the_exit_tangent_point_any_corner_free_lane_releases() -> None:
    perception, latch = LanePerception(CameraSpec()), CornerLatch(release_heading_tol_rad=0.01)
    camera = LaneColor.named("red")
    pose = Pose2D(2.1, 1.0, 0.0)
    assert latch.update(perception.process(_frame(pose), camera), pose).event == "froze"
    beyond = Pose2D(3.02, 1.0 + R_ARC + 0.1, math.pi / 2 + 0.05)  # past T2, a little askew
    out = latch.update(perception.process(_frame(beyond), camera), beyond)
    assert out.event == "released"


def test_lost_lane_while_tracking_keeps_the_last_waypoints() -> None:
    perception, latch = LanePerception(CameraSpec()), CornerLatch()
    empty = perception.process(Plan().render(), LaneColor.named("red"))
    out = latch.update(empty, Pose2D())
    assert out.state is LatchState.TRACKING and out.waypoints_g is None


def test_illegal_transition_raises() -> None:
    with pytest.raises(LatchTransitionError, match="tracking cannot take 'release'"):
        CornerLatch()._step("release")


def test_past_the_exit_tangent_point_but_beside_the_exit_stays_frozen() -> None:
    """A towed chair's camera swinging wide of the arc passes T2 along the exit while
    half a metre beside it; the slanted tape at the edge of its view must not release."""
    perception, camera = LanePerception(CameraSpec()), LaneColor.named("red")
    pose = Pose2D(2.1, 1.0, 0.0)
    seen = perception.process(_frame(pose), camera)
    wide = Pose2D(3.5, 1.0 + R_ARC + 0.1, math.radians(135.0))  # 0.5 m east of the exit
    obs = perception.process(_frame(wide), camera)
    assert obs.lane_found and obs.corner is None
    unbounded = CornerLatch(past_offset_m=math.inf)  # past T2 anywhere (the old rule)
    assert unbounded.update(seen, pose).event == "froze"
    assert unbounded.update(obs, wide).event == "released"
    latch = CornerLatch()
    assert latch.update(seen, pose).event == "froze"
    out = latch.update(obs, wide)
    assert out.state is LatchState.FROZEN and out.waypoints_g is None
    # over the exit line, the same lane releases
    over = Pose2D(3.05, 1.0 + R_ARC + 0.1, math.pi / 2)
    assert latch.update(perception.process(_frame(over), camera), over).event == "released"


def test_the_papers_release_ends_the_freeze_mid_arc_where_ours_holds_it() -> None:
    """30 degrees into the arc the camera already sees the exit as a straight tape: the
    paper's sentence releases there (AgentSettings.corner_release = "paper"), our
    guards hold the arc until the camera has turned onto the exit."""
    perception, camera = LanePerception(CameraSpec()), LaneColor.named("red")
    pose = Pose2D(2.1, 1.0, 0.0)
    seen = perception.process(_frame(pose), camera)
    mid_arc = _arc_pose(math.radians(30.0))
    obs = perception.process(_frame(mid_arc), camera)
    assert obs.straight and obs.corner is None
    ours, paper = CornerLatch(), CornerLatch(paper_release=True)
    assert ours.update(seen, pose).event == "froze" and paper.update(seen, pose).event == "froze"
    assert ours.update(obs, mid_arc).state is LatchState.FROZEN
    released = paper.update(obs, mid_arc)
    assert released.event == "released" and released.waypoints_g is not None
