"""Conversions from gtsam's conventions to ROS's: quaternion order and covariance layouts.

gtsam's Pose3 marginal is ordered [rotation, translation], both in the body frame (right
perturbation `T -> T Exp([dθ, dt])`, so a position error is `R dt`). ROS's
`PoseWithCovariance` is [x y z roll pitch yaw]: here the translation block is rotated to the
odom frame and the rotation block stays about the body axes (the tangent of gtsam's right
perturbation, which is what small roll/pitch/yaw errors mean for a body-fixed frame).
"""

from __future__ import annotations

import gtsam
import numpy as np

from gpr_fusion.factors import skew

_TRANS_FIRST = np.array([3, 4, 5, 0, 1, 2])  # gtsam [rot, trans] -> [trans, rot]


def quat_xyzw(R: gtsam.Rot3) -> np.ndarray:
    """(4,) quaternion x, y, z, w (ROS order) of a rotation, w >= 0."""
    q = R.toQuaternion()
    out = np.array([q.x(), q.y(), q.z(), q.w()])
    return -out if out[3] < 0 else out


def symmetrize(C: np.ndarray) -> np.ndarray:
    """(n, n) -> (n, n): the symmetric part, removing round-off asymmetry."""
    return 0.5 * (C + C.T)


def pose_cov_ros(cov_pose3: np.ndarray, R_odom_body: np.ndarray) -> np.ndarray:
    """(6, 6) gtsam Pose3 marginal [rot, trans] (body) -> (6, 6) ROS [x y z (odom), roll pitch yaw]."""
    C = np.asarray(cov_pose3, dtype=float)[np.ix_(_TRANS_FIRST, _TRANS_FIRST)]
    J = np.eye(6)
    J[:3, :3] = R_odom_body
    return symmetrize(J @ C @ J.T)


def twist_cov_ros(
    cov_rot_v_odom: np.ndarray,
    cov_omega: np.ndarray,
    R_odom_body: np.ndarray,
    v_body_mps: np.ndarray,
) -> np.ndarray:
    """(6, 6) body-frame twist covariance [vx vy vz wx wy wz].

    `v_body = Rᵀ v_odom` to first order: d v_body = skew(v_body) dθ + Rᵀ dv_odom, applied to
    the (6, 6) joint marginal of [rotation, odom velocity]; `cov_omega` (3, 3) is the angular
    rate's (gyro noise over the interval plus the gyro-bias marginal); velocity and rate are
    taken as uncorrelated.
    """
    J = np.hstack([skew(np.asarray(v_body_mps, dtype=float)), R_odom_body.T])
    out = np.zeros((6, 6))
    out[:3, :3] = J @ cov_rot_v_odom @ J.T
    out[3:, 3:] = cov_omega
    return symmetrize(out)
