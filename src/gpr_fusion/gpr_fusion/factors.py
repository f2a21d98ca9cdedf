"""Custom factors on the body-frame velocity, with analytic Jacobians.

Both sensor factors constrain the body-frame velocity `u = R_odom_bodyᵀ v_odom` of the state
at the measurement's time, linearly interpolated between the two keyframes `a`, `b` that bound
the keyframe interval holding the measurement:

    u(t) = (1 - alpha) u_a + alpha u_b,     alpha = (t - t_a) / (t_b - t_a) in [0, 1]

- wheel factor: 3-D, `u(t) - [v_wheel, 0, 0]` with sigmas (forward, lateral, vertical); the zero
  lateral and vertical components are the non-holonomic constraint;
- GPR factor: 1-D, `u_x(t) - v_gpr`.

Interpolation stays inside one keyframe interval (never across a GPR gap); for a linear speed
profile it is exact, which keeps a noise-free run exact.

Jacobians, with gtsam's right perturbation `R -> R Exp(dθ)` of Pose3 tangent `[dθ, dt]` and an
additive velocity: `du/dθ = skew(u)`, `du/dt = 0`, `du/dv = Rᵀ`, each weighted by its
interpolation weight.
"""

from __future__ import annotations

from collections.abc import Sequence

import gtsam
import numpy as np

_ALL_ROWS = (0, 1, 2)


def skew(w: np.ndarray) -> np.ndarray:
    """The (3, 3) cross-product matrix of a (3,) vector: skew(w) @ x == np.cross(w, x)."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def interpolation_alpha(t_ns: int, t_a_ns: int, t_b_ns: int) -> float:
    """alpha in [0, 1] of a stamp inside the keyframe interval [t_a, t_b] (clipped)."""
    if t_b_ns <= t_a_ns:
        raise ValueError(f"empty keyframe interval [{t_a_ns}, {t_b_ns}]")
    return min(1.0, max(0.0, (t_ns - t_a_ns) / (t_b_ns - t_a_ns)))


def body_velocity_error(
    R_odom_body: Sequence[np.ndarray],
    v_odom_mps: Sequence[np.ndarray],
    weights: Sequence[float],
    measured: np.ndarray,
    rows: Sequence[int] = _ALL_ROWS,
    *,
    with_jacobians: bool = False,
) -> tuple[np.ndarray, list[np.ndarray]]:
    """Error of the interpolated body velocity, and its Jacobians when asked.

    Shapes: `R_odom_body` (3, 3), `v_odom_mps` (3,) and `weights` have one entry per state;
    the error and `measured` are (m,) with m = len(rows). The Jacobians alternate per state:
    d/dpose (m, 6) in gtsam's Pose3 tangent [rot, trans], d/dvelocity (m, 3).
    """
    rows = tuple(rows)
    if rows != tuple(range(rows[0], rows[0] + len(rows))) or not 0 <= rows[0] <= rows[-1] <= 2:
        raise ValueError(f"rows must be contiguous components of a 3-vector, got {rows}")
    full = len(rows) == 3
    index = slice(rows[0], rows[-1] + 1)  # a slice keeps the selection a cheap view
    error = -np.asarray(measured, dtype=float)
    jacobians: list[np.ndarray] = []
    for R, v, w in zip(R_odom_body, v_odom_mps, weights, strict=True):
        Rt = R.T
        u_body = Rt @ v
        error = error + (w * u_body if full else w * u_body[index])
        if with_jacobians:
            J_pose = np.zeros((3, 6))
            wu0, wu1, wu2 = (w * u_body).tolist()
            J_pose[0, 1], J_pose[0, 2] = -wu2, wu1
            J_pose[1, 0], J_pose[1, 2] = wu2, -wu0
            J_pose[2, 0], J_pose[2, 1] = -wu1, wu0
            J_vel = w * Rt
            jacobians += [J_pose, J_vel] if full else [J_pose[index], J_vel[index]]
    return error, jacobians


def body_velocity_factor(
    pose_keys: Sequence[int],
    velocity_keys: Sequence[int],
    weights: Sequence[float],
    measured: np.ndarray,
    sigmas: np.ndarray,
    rows: Sequence[int] = _ALL_ROWS,
    robust: tuple[str, float] | None = None,
) -> gtsam.CustomFactor:
    """A `gtsam.CustomFactor` on selected rows of the interpolated body velocity.

    States with zero weight are left out of the factor's keys. Shapes: `measured`, `sigmas` (m,)
    with m = len(rows). `robust`: (kernel, threshold k in sigmas) wraps the Gaussian noise in that
    M-estimator (`robust_noise`); None or kernel ``"none"`` keeps it Gaussian.
    """
    terms = [
        (kp, kv, float(w)) for kp, kv, w in zip(pose_keys, velocity_keys, weights, strict=True) if w != 0.0
    ]
    if not terms:
        raise ValueError("a body-velocity factor needs at least one state with non-zero weight")
    rows = tuple(int(r) for r in rows)
    measured = np.asarray(measured, dtype=float).reshape(len(rows))
    keys = [k for kp, kv, _ in terms for k in (kp, kv)]
    term_weights = [w for _, _, w in terms]
    noise = gtsam.noiseModel.Diagonal.Sigmas(np.asarray(sigmas, dtype=float).reshape(len(rows)))
    if robust is not None:
        noise = robust_noise(noise, *robust)

    def error_func(this: gtsam.CustomFactor, values: gtsam.Values, jacobians: list | None) -> np.ndarray:
        rotations = [values.atPose3(kp).rotation().matrix() for kp, _, _ in terms]
        velocities = [values.atVector(kv) for _, kv, _ in terms]
        error, jac = body_velocity_error(
            rotations, velocities, term_weights, measured, rows, with_jacobians=jacobians is not None
        )
        if jacobians is not None:
            for i, J in enumerate(jac):
                jacobians[i] = J
        return error

    return gtsam.CustomFactor(noise, keys, error_func)


ROBUST_KERNELS = ("none", "huber", "cauchy")


def robust_noise(noise: gtsam.noiseModel.Base, kernel: str, k: float) -> gtsam.noiseModel.Base:
    """`noise` wrapped in gtsam's Huber or Cauchy M-estimator with threshold `k` (whitened units).

    A residual of more than k sigmas then pulls with a bounded (Huber) or vanishing (Cauchy)
    force, so one wild measurement cannot drag the graph; "none" returns `noise` itself.
    """
    if kernel == "none":
        return noise
    estimators = {"huber": gtsam.noiseModel.mEstimator.Huber, "cauchy": gtsam.noiseModel.mEstimator.Cauchy}
    if kernel not in estimators:
        raise ValueError(f"robust kernel must be one of {ROBUST_KERNELS}, got {kernel!r}")
    return gtsam.noiseModel.Robust.Create(estimators[kernel].Create(float(k)), noise)


def wheel_factor(
    pose_keys: Sequence[int],
    velocity_keys: Sequence[int],
    alpha: float,
    v_fwd_mps: float,
    sigmas_mps: np.ndarray,
) -> gtsam.CustomFactor:
    """Wheel + non-holonomic factor: body velocity at alpha in [a, b] equals [v_fwd, 0, 0].

    `pose_keys`, `velocity_keys`: (key_a, key_b); `sigmas_mps` (3,) forward, lateral, vertical.
    """
    weights = (1.0 - alpha, alpha)
    measured = np.array([v_fwd_mps, 0.0, 0.0])
    return body_velocity_factor(pose_keys, velocity_keys, weights, measured, sigmas_mps)


def non_holonomic_factor(pose_key: int, velocity_key: int, sigmas_mps: np.ndarray) -> gtsam.CustomFactor:
    """Lateral and vertical body velocity of one state equal zero; `sigmas_mps` (2,)."""
    return body_velocity_factor((pose_key,), (velocity_key,), (1.0,), np.zeros(2), sigmas_mps, rows=(1, 2))


def gpr_speed_factor(
    pose_keys: Sequence[int],
    velocity_keys: Sequence[int],
    alpha: float,
    v_fwd_mps: float,
    sigma_mps: float,
    robust: tuple[str, float] | None = None,
) -> gtsam.CustomFactor:
    """1-D GPR factor: forward body speed at alpha in [a, b] equals `v_fwd_mps` (`robust`: as
    `body_velocity_factor`)."""
    weights = (1.0 - alpha, alpha)
    return body_velocity_factor(
        pose_keys, velocity_keys, weights, np.array([v_fwd_mps]), np.array([sigma_mps]), rows=(0,), robust=robust
    )
