"""Image -> BEV -> C1 -> C2 -> G (paper Eq. 1-4).

    p_C1 = s p_BEV + b                          (Eq. 1, ``BevGrid.bev_to_c1``)
    G~p_i = G_T_C2 * C2_T_C1 * C1~p_i           (Eq. 2-3)
    G_T_C2 = [[cos psi, -sin psi, x], [sin psi, cos psi, y], [0, 0, 1]]  (Eq. 4)

C2_T_C1 is fixed by the robot description: both sensors are mounted on the
robot, so C2_T_C1 = (R_T_C2)^-1 R_T_C1. G_T_C2 is the pose sensor's drifting
reading; the agent never sees the true pose.
"""

from __future__ import annotations

from protocol.geometry import FloatArray, Pose2D
from protocol.robot import CameraSpec, PoseSensorSpec, RobotSpec
from robot_agent.vision.bev import BevGrid, image_to_ground


def c2_T_c1(robot: RobotSpec) -> Pose2D:
    """The camera C1 seen from the pose sensor C2: (R_T_C2)^-1 R_T_C1."""
    return c2_T_c1_from(robot.pose_sensor, robot.camera)


def c2_T_c1_from(pose_sensor: PoseSensorSpec, camera: CameraSpec) -> Pose2D:
    return pose_sensor.robot_T_c2().inverse().compose(camera.robot_T_c1())


def g_T_c1(g_T_c2: Pose2D, c2_T_c1_pose: Pose2D) -> Pose2D:
    """Eq. 3's product G_T_C2 * C2_T_C1: where the camera frame sits in G."""
    return g_T_c2.compose(c2_T_c1_pose)


def c1_to_global(points_c1: FloatArray, g_T_c2: Pose2D, c2_T_c1_pose: Pose2D) -> FloatArray:
    """Eq. 2-3 for an (N, 2) array of C1 points."""
    return g_T_c1(g_T_c2, c2_T_c1_pose).apply(points_c1)


def global_to_c1(points_g: FloatArray, g_T_c2: Pose2D, c2_T_c1_pose: Pose2D) -> FloatArray:
    """The inverse of Eq. 2-3: G points seen from C1 (frozen waypoints re-drawn in a view)."""
    return g_T_c1(g_T_c2, c2_T_c1_pose).inverse().apply(points_g)


def bev_to_global(
    p_bev: FloatArray, grid: BevGrid, g_T_c2: Pose2D, c2_T_c1_pose: Pose2D
) -> FloatArray:
    """Eq. 1 then Eq. 2-3: (row, col) BEV pixels to G metres."""
    return c1_to_global(grid.bev_to_c1(p_bev), g_T_c2, c2_T_c1_pose)


def image_to_c1(uv: FloatArray, camera: CameraSpec) -> FloatArray:
    """Camera pixels (u, v) to floor points in C1 through the calibration homography."""
    return image_to_ground(camera, uv)
