"""Sensor mounting (REP-105 extrinsics): the IMU's and the GPR antenna's pose on base_link.

An IMU whose axes are rotated by R in base_link (v_body = R v_imu) and which sits at r_imu measures,
in its own axes, the rate R^T omega and the specific force of its own point,
R^T (f + alpha x r_imu + omega x (omega x r_imu)), with f the body origin's specific force, omega the
body rate and alpha its derivative. `Mounting.imu_to_body` undoes that: omega = R omega_imu,
f = R f_imu - alpha x r_imu - omega x (omega x r_imu), alpha from the body rate over the last
``alpha_span_s`` (a backward difference: causal, and it averages the gyro noise the derivative
would otherwise amplify).

A GPR antenna at r_gpr moves at v + omega x r_gpr; it reads the forward component of that.
`Mounting.gpr_to_body` removes (omega x r_gpr)_x, with omega the mean body rate over the GPR window
(the IMU samples kept for ``history_s``).

All vectors are (3,) float arrays in metres, seconds and radians; stamps are int ns. Pure numpy.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from gpr_fusion.errors import FusionError


def rotation_from_rpy(rpy_rad: tuple[float, ...] | np.ndarray) -> np.ndarray:
    """R (3, 3) of roll, pitch, yaw about the fixed x, y, z axes (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    r, p, y = (float(v) for v in rpy_rad)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


class Mounting:
    """Turns the IMU's samples and the GPR antenna's speeds into base_link's (see the module docstring)."""

    def __init__(
        self,
        imu_rpy_rad: tuple[float, ...] = (0.0, 0.0, 0.0),
        imu_xyz_m: tuple[float, ...] = (0.0, 0.0, 0.0),
        gpr_xyz_m: tuple[float, ...] = (0.0, 0.0, 0.0),
        *,
        alpha_span_s: float = 0.05,
        history_s: float = 30.0,
    ) -> None:
        for name, v in (("imu_rpy_rad", imu_rpy_rad), ("imu_xyz_m", imu_xyz_m), ("gpr_xyz_m", gpr_xyz_m)):
            if len(v) != 3 or not np.all(np.isfinite(v)):
                raise FusionError(f"mounting: {name} must be 3 finite numbers, got {tuple(v)}")
        self.rotation = rotation_from_rpy(imu_rpy_rad)
        self.imu_xyz_m = np.asarray(imu_xyz_m, dtype=np.float64)
        self.gpr_xyz_m = np.asarray(gpr_xyz_m, dtype=np.float64)
        self.imu_identity = not any(imu_rpy_rad) and not any(imu_xyz_m)
        self.gpr_identity = not any(gpr_xyz_m)
        self._span_ns = int(round(alpha_span_s * 1e9))
        self._history_ns = int(round(history_s * 1e9))
        self._rates: deque[tuple[int, np.ndarray]] = deque()  # (t_ns, body rate (3,)), oldest first

    def imu_to_body(self, t_ns: int, accel_mps2: np.ndarray, gyro_radps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One IMU sample in the IMU's axes -> base_link's specific force (3,) and rate (3,)."""
        omega = gyro_radps if self.imu_identity else self.rotation @ gyro_radps
        if not self.gpr_identity or not self.imu_identity:
            self._keep(t_ns, omega)
        if self.imu_identity:
            return accel_mps2, gyro_radps
        r = self.imu_xyz_m
        alpha = self._alpha(t_ns, omega)
        f = self.rotation @ accel_mps2 - np.cross(alpha, r) - np.cross(omega, np.cross(omega, r))
        return f, omega

    def gpr_to_body(self, t_start_ns: int, t_end_ns: int, v_fwd_mps: float) -> float:
        """The antenna's forward speed over [t_start, t_end] -> the body origin's."""
        if self.gpr_identity:
            return v_fwd_mps
        omega = self.mean_rate(t_start_ns, t_end_ns)
        return float(v_fwd_mps - np.cross(omega, self.gpr_xyz_m)[0])

    def mean_rate(self, t_start_ns: int, t_end_ns: int) -> np.ndarray:
        """The mean body rate (3,) of the samples kept within [t_start, t_end] (the nearest one when none; zero
        before any sample)."""
        if not self._rates:
            return np.zeros(3)
        inside = [w for t, w in self._rates if t_start_ns <= t <= t_end_ns]
        if inside:
            return np.mean(inside, axis=0)
        mid = (t_start_ns + t_end_ns) // 2
        return min(self._rates, key=lambda item: abs(item[0] - mid))[1]

    def _keep(self, t_ns: int, omega: np.ndarray) -> None:
        if self._rates and t_ns < self._rates[-1][0]:
            self._rates.clear()  # the clock went back (a bag loop): start again
        self._rates.append((t_ns, omega))
        while self._rates and self._rates[0][0] < t_ns - self._history_ns:
            self._rates.popleft()

    def _alpha(self, t_ns: int, omega: np.ndarray) -> np.ndarray:
        """The body's angular acceleration (3,): the rate's change over the last alpha span."""
        old = None
        for t, w in reversed(self._rates):
            if t <= t_ns - self._span_ns:
                old = (t, w)
                break
        if old is None or t_ns == old[0]:
            return np.zeros(3)
        return (omega - old[1]) / ((t_ns - old[0]) * 1e-9)
