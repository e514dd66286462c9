import numpy as np

from perception.geometry.rotations import euler_to_matrix, rotation_from_homography, rotation_homography
from perception.types import CameraIntrinsics


def test_rotation_from_homography_inverts_rotation_homography_at_any_scale():
    K = CameraIntrinsics.from_hfov(360, 360, 0.6).K  # noqa: N806
    R_prev = euler_to_matrix(0.05, -0.2, 0.4)  # noqa: N806
    R_cur = euler_to_matrix(-0.1, 0.3, 1.1)  # noqa: N806
    H = rotation_homography(K, R_prev, R_cur)  # noqa: N806
    for scale in (1.0, 0.01, 37.0):
        np.testing.assert_allclose(rotation_from_homography(K, scale * H), R_cur.T @ R_prev, atol=1e-9)
