"""Cart trajectories: CMU-like manoeuvres, smooth motion, and guaranteed travel."""

from __future__ import annotations

import numpy as np
import pytest

from gpr_sim.config import SimConfig
from gpr_sim.sequence import trajectory_for
from gpr_sim.trajectory import Segment, Trajectory, make_trajectory, plan_segments


def test_the_plan_has_stops_backward_passes_turns_and_speed_changes() -> None:
    kinds: set[str] = set()
    backward = False
    for seed in range(3):
        segs = plan_segments(np.random.default_rng(seed), SimConfig(seed=seed, duration_s=300.0))
        kinds |= {s.kind for s in segs}
        backward |= any(s.v1_mps < 0 for s in segs)
    assert {"stop", "turn", "cruise", "accelerate", "brake", "speed_change"} <= kinds
    assert backward


def test_the_plan_starts_standing_still_and_lasts_the_duration() -> None:
    segs = plan_segments(np.random.default_rng(4), SimConfig(duration_s=100.0))
    assert segs[0].kind == "stop" and segs[0].duration_s >= 3.0
    assert sum(s.duration_s for s in segs) >= 100.0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_speeds_stay_within_the_cart_range(seed: int) -> None:
    cfg = SimConfig(seed=seed, duration_s=300.0)
    traj = make_trajectory(np.random.default_rng(seed), cfg)
    v, _ = traj.speed(np.arange(0.0, 300.0, 0.01))
    assert np.max(np.abs(v)) <= cfg.speed_max_mps + 1e-12
    cruising = [s for s in traj.segments if s.kind in ("cruise", "turn")]
    assert all(cfg.speed_min_mps - 1e-12 <= abs(s.v0_mps) <= cfg.speed_max_mps for s in cruising)


def test_motion_is_smooth_acceleration_has_no_jumps() -> None:
    cfg = SimConfig(seed=7, duration_s=120.0)
    traj = make_trajectory(np.random.default_rng(7), cfg)
    dt = 0.01
    t = np.arange(1.0, 119.0, dt)
    k = traj.sample(t)
    a_world_fd = np.diff(k.p_world_m[:, :2], 2, axis=0) / dt**2
    c, s = np.cos(k.yaw_rad[1:-1]), np.sin(k.yaw_rad[1:-1])
    a_fwd, a_lat = k.a_fwd_mps2[1:-1], k.lateral_accel_mps2[1:-1]
    a_world = np.stack([a_fwd * c - a_lat * s, a_fwd * s + a_lat * c], axis=1)
    # Finite differences of the integrated positions agree with the closed-form acceleration
    # everywhere, which they could not if position were only C1 (a step in acceleration).
    assert np.max(np.abs(a_world_fd - a_world)) < 0.02
    assert np.max(np.abs(np.diff(k.yaw_rate_radps))) < 0.05


class _NoWander:
    """Stands in for the wander generator: zero curvature wander."""

    def uniform(self, lo: float, hi: float, n: int) -> np.ndarray:
        return np.zeros(n) if lo < 0.1 else np.full(n, lo)


def test_a_u_turn_changes_heading_by_180_degrees_and_moves_two_radii_sideways() -> None:
    v, radius, ramp_s = 0.5, 1.0, 0.8
    omega = v / radius
    segs = [Segment("stop", 1.0, 0.0, 0.0), Segment("turn", np.pi / omega + ramp_s, v, v, omega, ramp_s)]
    duration = sum(s.duration_s for s in segs)
    traj = Trajectory(segs, duration_s=duration, start_xy_m=(0.0, 0.0), start_yaw_rad=0.0, height_m=0.1,
                      wander_rng=_NoWander())
    end = traj.sample(np.array([duration]))
    assert end.yaw_rad[0] == pytest.approx(np.pi, abs=1e-4)
    assert end.p_world_m[0, 1] == pytest.approx(2 * radius, rel=0.05)


@pytest.mark.parametrize("seed", range(0, 15))
def test_150_seconds_always_cover_more_than_60_m(seed: int) -> None:
    for site in ("gates_g", "nsh_b", "nsh_h"):
        traj = trajectory_for(SimConfig(site=site, seed=seed, duration_s=150.0))
        assert traj.travelled_m >= 60.0, (site, seed, traj.travelled_m)


def test_revisits_happen_backward_passes_cross_earlier_ground() -> None:
    traj = trajectory_for(SimConfig(site="nsh_b", seed=3, duration_s=240.0))
    t = np.arange(0.0, 240.0, 0.5)
    p = traj.sample(t).p_world_m[:, :2]
    d = np.linalg.norm(p[:, None] - p[None], axis=2)
    far_in_time = np.abs(t[:, None] - t[None]) > 20.0
    assert np.any((d < 0.1) & far_in_time)
