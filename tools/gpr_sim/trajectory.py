"""Cart trajectories like the CMU-GPR ones: lanes, turns, forward and backward passes, stops.

The motion is planar (a flat floor, body z up) and built from segments whose speed follows a
smoothstep between its end values and whose yaw rate ramps in and out with a smoothstep, so
speed, acceleration and yaw rate are continuous and the position is C2: the IMU computed
from the same closed forms is consistent with the positions. On top of the plan the
operator weaves a little (a smooth curvature wander of about a degree of heading).

A pace keeper guarantees travel: after the first stop, whenever the distance covered falls
behind ``pace_min_mps`` times the elapsed time, stops are skipped and cruise speeds raised.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gpr_sim.config import SimConfig

DT_FINE_S = 1e-3
"""Step of the grid on which heading and position are integrated."""


def _smoothstep(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def _smoothstep_rate(u: np.ndarray) -> np.ndarray:
    inside = (u > 0.0) & (u < 1.0)
    return np.where(inside, 6.0 * u * (1.0 - u), 0.0)


@dataclass(frozen=True)
class Segment:
    """One piece of the plan: speed v0 → v1 over ``duration_s`` (smoothstep); a turn when
    ``yaw_rate_radps`` is non-zero (reached after ``ramp_s`` and left ``ramp_s`` before the end)."""

    kind: str
    duration_s: float
    v0_mps: float
    v1_mps: float
    yaw_rate_radps: float = 0.0
    ramp_s: float = 0.0

    @property
    def distance_m(self) -> float:
        """Signed distance covered (smoothstep speed profiles average the end speeds)."""
        return 0.5 * (self.v0_mps + self.v1_mps) * self.duration_s


class _Planner:
    def __init__(self, rng: np.random.Generator, cfg: SimConfig) -> None:
        self.rng = rng
        self.cfg = cfg
        self.segments: list[Segment] = []
        self.t_s = 0.0
        self.travelled_m = 0.0
        self.v = 0.0
        self.t_pace0 = 0.0
        self.uturn_side = 1.0 if rng.random() < 0.5 else -1.0

    def add(self, seg: Segment) -> None:
        self.segments.append(seg)
        self.t_s += seg.duration_s
        self.travelled_m += abs(seg.distance_m)
        self.v = seg.v1_mps

    def behind(self) -> bool:
        return self.travelled_m < self.cfg.pace_min_mps * (self.t_s - self.t_pace0)

    def change_speed(self, v1: float, kind: str) -> None:
        accel = self.rng.uniform(0.25, 0.5)
        duration = max(abs(v1 - self.v) / accel, 0.8)
        self.add(Segment(kind, duration, self.v, v1))

    def cruise(self, distance_m: float) -> None:
        if distance_m > 0 and abs(self.v) > 1e-9:
            self.add(Segment("cruise", distance_m / abs(self.v), self.v, self.v))

    def stop(self, lo: float, hi: float) -> None:
        if abs(self.v) > 1e-9:
            self.change_speed(0.0, "brake")
        self.add(Segment("stop", self.rng.uniform(lo, hi), 0.0, 0.0))

    def cruise_speed(self) -> float:
        lo, hi = self.cfg.speed_min_mps, self.cfg.speed_max_mps
        lo = max(lo, 0.4 * hi + 0.6 * lo)
        if self.behind():
            lo = max(lo, 0.75 * hi)
        return self.rng.uniform(lo, hi)

    def turn_speed(self) -> float:
        lo = self.cfg.speed_min_mps
        return self.rng.uniform(lo, max(lo, min(0.5, self.cfg.speed_max_mps)))

    def turn(self, angle_rad: float, radius_m: float) -> None:
        v = self.v
        omega = np.sign(angle_rad) * v / radius_m
        ramp_m = min(0.4, 0.3 * radius_m * abs(angle_rad))
        ramp_s = ramp_m / v
        duration = abs(angle_rad) / abs(omega) + ramp_s
        self.add(Segment("turn", duration, v, v, float(omega), ramp_s))

    def lane_pass(self) -> None:
        rng = self.rng
        length = rng.uniform(6.0, 18.0)
        self.change_speed(self.cruise_speed(), "accelerate")
        covered = abs(self.segments[-1].distance_m)
        if rng.random() < 0.5:
            self.cruise(max(0.0, 0.5 * length - covered))
            self.change_speed(self.cruise_speed(), "speed_change")
            covered = 0.5 * length + abs(self.segments[-1].distance_m)
        self.cruise(max(0.5, length - covered - 1.0))

    def backward_pass(self, lane_m: float) -> None:
        self.stop(1.0, 3.0 if not self.behind() else 1.5)
        v_back = -self.rng.uniform(self.cfg.speed_min_mps, max(self.cfg.speed_min_mps, 0.7))
        self.change_speed(v_back, "accelerate")
        self.cruise(self.rng.uniform(0.3, 0.8) * lane_m)
        self.stop(1.0, 2.5 if not self.behind() else 1.2)

    def uturn(self) -> None:
        self.change_speed(self.turn_speed(), "brake")
        side = self.uturn_side if self.rng.random() < 0.85 else -self.uturn_side
        self.turn(side * np.pi, self.rng.uniform(0.8, 1.5))
        self.uturn_side = -side

    def corner(self) -> None:
        self.change_speed(self.turn_speed(), "brake")
        side = self.uturn_side
        self.turn(side * np.pi / 2, self.rng.uniform(0.6, 1.2))
        self.cruise(self.rng.uniform(1.0, 4.0))
        self.turn(side * np.pi / 2, self.rng.uniform(0.6, 1.2))
        self.uturn_side = -side

    def plan(self, duration_s: float) -> list[Segment]:
        self.stop(3.0, 5.0)
        self.t_pace0 = self.t_s
        while self.t_s < duration_s:
            self.lane_pass()
            roll = self.rng.random()
            if roll < 0.25:
                self.backward_pass(8.0)
            elif roll < 0.35 and not self.behind():
                self.stop(2.0, 5.0)
            elif roll < 0.8:
                self.uturn()
            else:
                self.corner()
        return self.segments


def plan_segments(rng: np.random.Generator, cfg: SimConfig) -> list[Segment]:
    """A motion plan at least ``cfg.duration_s`` long, drawn from ``rng``."""
    return _Planner(rng, cfg).plan(cfg.duration_s)


@dataclass(frozen=True, eq=False)
class KinematicSample:
    """Truth at N times: planar pose and motion of the body (FLU) in the world (ENU-like).

    ``p_world_m`` (N, 3), ``yaw_rad`` (N,), ``v_fwd_mps`` (N,) signed forward speed,
    ``a_fwd_mps2`` (N,), ``yaw_rate_radps`` (N,), ``dist_m`` (N,) signed path distance,
    ``abs_dist_m`` (N,) distance travelled (non-decreasing).
    """

    p_world_m: np.ndarray
    yaw_rad: np.ndarray
    v_fwd_mps: np.ndarray
    a_fwd_mps2: np.ndarray
    yaw_rate_radps: np.ndarray
    dist_m: np.ndarray
    abs_dist_m: np.ndarray

    @property
    def v_world_mps(self) -> np.ndarray:
        """(N, 3) velocity in the world frame."""
        c, s = np.cos(self.yaw_rad), np.sin(self.yaw_rad)
        return np.stack([self.v_fwd_mps * c, self.v_fwd_mps * s, np.zeros_like(c)], axis=1)

    @property
    def lateral_accel_mps2(self) -> np.ndarray:
        """(N,) centripetal acceleration along body y."""
        return self.v_fwd_mps * self.yaw_rate_radps


class Trajectory:
    """A plan turned into continuous motion from t = 0 to ``duration_s`` (seconds since start).

    Speed, acceleration and yaw rate are evaluated in closed form; heading, position and
    distances are integrated on a 1 ms grid and interpolated (error below 1e-6 m).
    """

    def __init__(
        self,
        segments: list[Segment],
        *,
        duration_s: float,
        start_xy_m: tuple[float, float],
        start_yaw_rad: float,
        height_m: float,
        wander_rng: np.random.Generator,
    ) -> None:
        self.segments = segments
        self.duration_s = float(duration_s)
        self.height_m = float(height_m)
        ends = np.cumsum([s.duration_s for s in segments])
        self._t0 = np.concatenate([[0.0], ends[:-1]])
        self._dur = np.array([s.duration_s for s in segments])
        self._v0 = np.array([s.v0_mps for s in segments])
        self._v1 = np.array([s.v1_mps for s in segments])
        self._w = np.array([s.yaw_rate_radps for s in segments])
        self._ramp = np.array([s.ramp_s for s in segments])
        n_w = 4
        self._wander_amp = wander_rng.uniform(0.004, 0.012, n_w)  # 1/m, curvature
        self._wander_om = 2 * np.pi / wander_rng.uniform(4.0, 15.0, n_w)
        self._wander_ph = wander_rng.uniform(0, 2 * np.pi, n_w)

        n = int(np.ceil(self.duration_s / DT_FINE_S)) + 2
        self.t_fine_s = np.arange(n) * DT_FINE_S
        v, _ = self.speed(self.t_fine_s)
        w = self.yaw_rate(self.t_fine_s, v)
        dt = DT_FINE_S
        self.yaw_fine = start_yaw_rad + np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * dt)])
        vx, vy = v * np.cos(self.yaw_fine), v * np.sin(self.yaw_fine)
        self.x_fine = start_xy_m[0] + np.concatenate([[0.0], np.cumsum(0.5 * (vx[1:] + vx[:-1]) * dt)])
        self.y_fine = start_xy_m[1] + np.concatenate([[0.0], np.cumsum(0.5 * (vy[1:] + vy[:-1]) * dt)])
        self.dist_fine = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt)])
        av = np.abs(v)
        self.abs_dist_fine = np.concatenate([[0.0], np.cumsum(0.5 * (av[1:] + av[:-1]) * dt)])
        self.v_fine = v

    def _segment(self, t_s: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self._t0, t_s, side="right") - 1, 0, len(self.segments) - 1)

    def speed(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed forward speed (N,) m/s and its rate (N,) m/s^2 at times ``t_s`` (N,)."""
        t = np.asarray(t_s, dtype=np.float64)
        i = self._segment(t)
        u = (t - self._t0[i]) / self._dur[i]
        dv = self._v1[i] - self._v0[i]
        v = np.where(u >= 1.0, self._v1[i], self._v0[i] + dv * _smoothstep(u))
        a = dv * _smoothstep_rate(u) / self._dur[i]
        return v, a

    def yaw_rate(self, t_s: np.ndarray, v_mps: np.ndarray | None = None) -> np.ndarray:
        """Yaw rate (N,) rad/s at times ``t_s`` (N,): planned turns plus the operator's wander."""
        t = np.asarray(t_s, dtype=np.float64)
        if v_mps is None:
            v_mps, _ = self.speed(t)
        i = self._segment(t)
        tau = t - self._t0[i]
        ramp = np.maximum(self._ramp[i], 1e-9)
        up = _smoothstep(tau / ramp)
        down = _smoothstep((self._dur[i] - tau) / ramp)
        w = self._w[i] * np.minimum(up, down)
        curv = np.sin(t[..., None] * self._wander_om + self._wander_ph) @ self._wander_amp
        return w + v_mps * curv

    def sample(self, t_s: np.ndarray) -> KinematicSample:
        """Truth at times ``t_s`` (N,) seconds since the start, clamped to [0, duration]."""
        t = np.clip(np.asarray(t_s, dtype=np.float64), 0.0, self.t_fine_s[-1])
        v, a = self.speed(t)
        w = self.yaw_rate(t, v)
        tf = self.t_fine_s
        x, y = np.interp(t, tf, self.x_fine), np.interp(t, tf, self.y_fine)
        p = np.stack([x, y, np.full_like(t, self.height_m)], axis=1)
        return KinematicSample(
            p_world_m=p,
            yaw_rad=np.interp(t, tf, self.yaw_fine),
            v_fwd_mps=v,
            a_fwd_mps2=a,
            yaw_rate_radps=w,
            dist_m=np.interp(t, tf, self.dist_fine),
            abs_dist_m=np.interp(t, tf, self.abs_dist_fine),
        )

    @property
    def travelled_m(self) -> float:
        """Distance travelled over the whole duration."""
        return float(self.abs_dist_fine[min(len(self.abs_dist_fine) - 1, int(self.duration_s / DT_FINE_S))])


def make_trajectory(rng: np.random.Generator, cfg: SimConfig) -> Trajectory:
    """Plan and build the trajectory of one sequence: start pose, plan, operator wander."""
    start_xy = (float(rng.uniform(-20.0, 20.0)), float(rng.uniform(-20.0, 20.0)))
    start_yaw = float(rng.integers(0, 4) * np.pi / 2 + rng.normal(0.0, np.radians(1.0)))
    segments = plan_segments(rng, cfg)
    return Trajectory(
        segments,
        duration_s=cfg.duration_s,
        start_xy_m=start_xy,
        start_yaw_rad=start_yaw,
        height_m=0.15,
        wander_rng=rng,
    )
