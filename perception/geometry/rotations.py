"""Rotation conventions shared by the simulator, ego-motion and target geometry.

Frames: NED earth, FRD vehicle body, FRD gimbal (the camera looks along gimbal +x), and the
OpenCV optical camera frame (x right, y down, z forward). Every ``R_a_from_b`` maps vectors
expressed in frame ``b`` into frame ``a``.
"""

from __future__ import annotations

import math

import numpy as np

from perception.types import Attitude

# Optical axis (camera z) is gimbal x (forward); camera x is gimbal y (right); camera y is
# gimbal z (down). Columns are the camera axes expressed in the gimbal frame.
R_GIMBAL_FROM_CAM = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def euler_to_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Aerospace ZYX Euler angles to ``R_ned_from_body`` (MAVLink ATTITUDE convention)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cp * cy, sr * sp * cy - cr * sy, cr * sp * cy + sr * sy],
            [cp * sy, sr * sp * sy + cr * cy, cr * sp * sy - sr * cy],
            [-sp, sr * cp, cr * cp],
        ]
    )


def matrix_to_euler(R: np.ndarray) -> tuple[float, float, float]:  # noqa: N803
    """Inverse of :func:`euler_to_matrix` (roll, pitch, yaw)."""
    pitch = -math.asin(max(-1.0, min(1.0, float(R[2, 0]))))
    roll = math.atan2(float(R[2, 1]), float(R[2, 2]))
    yaw = math.atan2(float(R[1, 0]), float(R[0, 0]))
    return roll, pitch, yaw


def quat_to_matrix(q: tuple[float, float, float, float] | np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) to a rotation matrix (normalises the input)."""
    w, x, y, z = (float(v) for v in q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not math.isfinite(n) or n < 1e-9:
        raise ValueError(f"invalid quaternion {q!r}")
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(R: np.ndarray) -> tuple[float, float, float, float]:  # noqa: N803
    """Rotation matrix to a unit quaternion (w, x, y, z) with w >= 0."""
    m = np.asarray(R, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x, y, z = 0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        w, x, y, z = (m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        w, x, y, z = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        w, x, y, z = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s
    if w < 0:
        w, x, y, z = -w, -x, -y, -z
    return (float(w), float(x), float(y), float(z))


def gimbal_euler_to_quat(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Gimbal roll/pitch/yaw (ZYX, like vehicle attitude) to a quaternion (w, x, y, z)."""
    return matrix_to_quat(euler_to_matrix(roll, pitch, yaw))


def camera_rotation(att: Attitude) -> np.ndarray:
    """``R_ned_from_cam`` for an attitude sample, composing vehicle and gimbal as configured."""
    R_ned_from_body = euler_to_matrix(att.roll, att.pitch, att.yaw)  # noqa: N806
    if att.gimbal_q is None:
        # Fixed camera looking along the body x axis.
        R_ned_from_gimbal = R_ned_from_body  # noqa: N806
    else:
        Rg = quat_to_matrix(att.gimbal_q)  # noqa: N806
        if att.gimbal_frame == "body":
            R_ned_from_gimbal = R_ned_from_body @ Rg  # noqa: N806
        elif att.gimbal_frame == "earth":
            R_ned_from_gimbal = Rg  # noqa: N806
        elif att.gimbal_frame == "earth_yaw_vehicle":
            g_roll, g_pitch, g_yaw = matrix_to_euler(Rg)
            R_ned_from_gimbal = euler_to_matrix(g_roll, g_pitch, g_yaw + att.yaw)  # noqa: N806
        else:  # pragma: no cover - guarded by the Literal type and config validation
            raise ValueError(f"unknown gimbal_frame {att.gimbal_frame!r}")
    return R_ned_from_gimbal @ R_GIMBAL_FROM_CAM


def rotation_homography(K: np.ndarray, R_prev: np.ndarray, R_cur: np.ndarray) -> np.ndarray:  # noqa: N803
    """Pure-rotation homography H = K · R_cur^T · R_prev · K^-1 mapping previous to current pixels.

    ``R_prev`` and ``R_cur`` are ``R_ned_from_cam`` of the two frames. Normalised to H[2, 2] = 1
    where that is positive; a turn that puts the image's corner behind the camera keeps a positive
    scale instead, so that (H p)_z <= 0 still marks a point behind the camera.
    """
    H = K @ R_cur.T @ R_prev @ np.linalg.inv(K)  # noqa: N806
    # Scaled by a positive number only: the sign of w = (H p)_z tells which previous pixels lie in
    # front of the current camera, and H[2, 2] turns negative (or zero) in a turn of ~90 deg.
    s = H[2, 2]
    return H / s if s > 1e-6 else H / np.linalg.norm(H)


def rotation_from_homography(K: np.ndarray, H: np.ndarray) -> np.ndarray:  # noqa: N803
    """The rotation R_cur^T · R_prev nearest to a homography between two frames: the inverse of
    :func:`rotation_homography` (scale, and whatever a fitted H holds beyond a rotation, dropped)."""
    u, _, vt = np.linalg.svd(np.linalg.inv(K) @ H @ K)
    return u @ np.diag([1.0, 1.0, float(np.sign(np.linalg.det(u @ vt)))]) @ vt
