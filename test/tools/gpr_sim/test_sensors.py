"""IMU, wheel encoder and total station: consistent with the motion, wrong in the documented ways."""

from __future__ import annotations

import numpy as np
import pytest

from gpr_sim.config import SimConfig
from gpr_sim.processes import episodes, random_walk
from gpr_sim.sensors import (
    quat_wxyz_from_euler,
    rel_seconds,
    sample_stamps_ns,
    simulate_imu,
    simulate_total_station,
    simulate_wheel,
)
from gpr_sim.sequence import trajectory_for

START_NS = 1_700_000_000_123_456_789


def stamps(cfg: SimConfig, rate_hz: float, seed: int = 0, jitter_s: float = 1e-5) -> np.ndarray:
    return sample_stamps_ns(np.random.default_rng(seed), start_ns=START_NS, duration_s=cfg.duration_s,
                            rate_hz=rate_hz, jitter_s=jitter_s)


def test_stamps_strictly_increase_and_stay_inside_the_recording() -> None:
    t = sample_stamps_ns(np.random.default_rng(1), start_ns=START_NS, duration_s=10.0, rate_hz=20.0,
                         jitter_s=0.02, drop_prob=0.1)
    assert t.dtype == np.int64 and np.all(np.diff(t) > 0)
    assert t[0] >= START_NS and t[-1] < START_NS + 10_000_000_000
    assert 150 <= t.size <= 200


def test_the_imu_at_rest_reads_plus_g_on_z_with_the_xsens_noise() -> None:
    cfg = SimConfig(seed=2, duration_s=30.0)
    traj = trajectory_for(cfg)
    t_ns = stamps(cfg, cfg.imu_rate_hz)
    imu = simulate_imu(traj, t_ns, START_NS, np.random.default_rng(5), cfg).table
    rest = rel_seconds(t_ns, START_NS) < 2.9  # the plan starts with a stop of at least 3 s
    acc, gyr = imu.accel_mps2[rest], imu.gyro_radps[rest]
    assert np.mean(acc[:, 2]) == pytest.approx(cfg.gravity_mps2, abs=0.15)
    np.testing.assert_allclose(np.mean(acc[:, :2], axis=0), 0.0, atol=0.15)
    np.testing.assert_allclose(np.mean(gyr, axis=0), 0.0, atol=0.006)
    root_rate = np.sqrt(cfg.imu_rate_hz)
    np.testing.assert_allclose(np.std(acc, axis=0), cfg.accel_noise_density * root_rate, rtol=0.15)
    np.testing.assert_allclose(np.std(gyr, axis=0), cfg.gyro_noise_density * root_rate, rtol=0.15)


def test_a_bias_random_walk_spreads_like_density_times_root_time() -> None:
    t = np.arange(0, 100.0, 0.005)
    walk = random_walk(np.random.default_rng(0), t, start=np.zeros(400), density=1.33e-4)
    assert np.std(walk[-1]) == pytest.approx(1.33e-4 * np.sqrt(100.0), rel=0.12)


def _to_world(f_body: np.ndarray, yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([c * f_body[0] - s * f_body[1], s * f_body[0] + c * f_body[1]])


def test_a_noise_free_imu_dead_reckons_the_true_trajectory() -> None:
    cfg = SimConfig(seed=4, duration_s=60.0, gyro_noise_density=0.0, accel_noise_density=0.0,
                    gyro_bias_walk=0.0, accel_bias_walk=0.0, gyro_bias_init=0.0, accel_bias_init=0.0,
                    imu_jitter_s=0.0)
    traj = trajectory_for(cfg)
    t_ns = stamps(cfg, cfg.imu_rate_hz, jitter_s=0.0)
    imu = simulate_imu(traj, t_ns, START_NS, np.random.default_rng(5), cfg).table
    t = rel_seconds(t_ns, START_NS)
    truth = traj.sample(t)
    yaw, p, v = truth.yaw_rad[0], truth.p_world_m[0, :2].copy(), truth.v_world_mps[0, :2].copy()
    a0 = _to_world(imu.accel_mps2[0], yaw)
    for i in range(1, t.size):
        dt = t[i] - t[i - 1]
        yaw += 0.5 * (imu.gyro_radps[i - 1, 2] + imu.gyro_radps[i, 2]) * dt
        a1 = _to_world(imu.accel_mps2[i], yaw)
        p += v * dt + (2 * a0 + a1) / 6 * dt**2
        v += 0.5 * (a0 + a1) * dt
        a0 = a1
    # Gravity stays on z: the floor is flat.
    np.testing.assert_allclose(imu.accel_mps2[:, 2], cfg.gravity_mps2, atol=1e-6)
    assert yaw == pytest.approx(truth.yaw_rad[-1], abs=1e-4)
    assert np.linalg.norm(p - truth.p_world_m[-1, :2]) < 0.05
    assert truth.abs_dist_m[-1] > 20.0


def test_orientation_quaternions_are_unit_with_w_first_and_non_negative() -> None:
    q = quat_wxyz_from_euler(np.zeros(3), np.zeros(3), np.array([0.0, np.pi / 2, -3.0]))
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0)
    assert np.all(q[:, 0] >= 0)
    np.testing.assert_allclose(q[1], [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)])


def test_the_wheel_reads_whole_ticks_scaled_by_the_radius_error() -> None:
    cfg = SimConfig(seed=6, duration_s=120.0, wheel_slips_per_min=0.0)
    traj = trajectory_for(cfg)
    t_ns = stamps(cfg, cfg.wheel_rate_hz)
    sim = simulate_wheel(traj, t_ns, START_NS, np.random.default_rng(3), cfg)
    tick = 2 * np.pi * cfg.wheel_radius_m / cfg.wheel_ppr
    ticks = sim.table.dist_m / tick
    np.testing.assert_allclose(ticks, np.round(ticks), atol=1e-9)
    assert sim.table.dist_m[0] == 0.0
    assert cfg.wheel_scale_error_min <= abs(sim.scale_error) <= cfg.wheel_scale_error_max
    truth = traj.sample(rel_seconds(t_ns, START_NS))
    expected = truth.dist_m[-1] / (1 + sim.scale_error)
    assert sim.table.dist_m[-1] == pytest.approx(expected, abs=2 * tick)


def test_backward_passes_make_the_wheel_distance_count_down() -> None:
    cfg = SimConfig(seed=1, duration_s=240.0)
    traj = trajectory_for(cfg)
    t_ns = stamps(cfg, cfg.wheel_rate_hz)
    dist = simulate_wheel(traj, t_ns, START_NS, np.random.default_rng(3), cfg).table.dist_m
    assert np.any(np.diff(dist) < 0) and np.any(np.diff(dist) > 0)


def test_slip_episodes_make_the_wheel_register_less_motion() -> None:
    base = SimConfig(seed=6, duration_s=120.0, wheel_slips_per_min=0.0)
    slippy = base.replace(wheel_slips_per_min=20.0)
    traj = trajectory_for(base)
    t_ns = stamps(base, base.wheel_rate_hz)
    clean = simulate_wheel(traj, t_ns, START_NS, np.random.default_rng(3), base)
    slipped = simulate_wheel(traj, t_ns, START_NS, np.random.default_rng(3), slippy)
    assert len(slipped.slip_spans_s) > 10
    travelled = [np.sum(np.abs(np.diff(w.table.dist_m))) for w in (clean, slipped)]
    assert travelled[1] < 0.97 * travelled[0]


def test_the_total_station_sees_the_prism_with_mm_noise_and_drops_out() -> None:
    cfg = SimConfig(seed=8, duration_s=300.0, ts_dropouts_per_min=3.0)
    traj = trajectory_for(cfg)
    t_ns = stamps(cfg, cfg.ts_rate_hz, jitter_s=5e-3)
    ts = simulate_total_station(traj, t_ns, START_NS, np.random.default_rng(2), cfg)
    truth = traj.sample(rel_seconds(ts.table.t_ns, START_NS)).p_world_m + [0, 0, cfg.prism_height_m]
    err = ts.table.pos_m - truth
    np.testing.assert_allclose(np.std(err, axis=0), cfg.ts_sigma_m, rtol=0.15)
    assert len(ts.table) < 0.97 * t_ns.size
    assert np.max(np.diff(ts.table.t_ns)) > 1_000_000_000
    assert len(ts.dropout_spans_s) >= 3


def test_episodes_are_sorted_and_do_not_overlap() -> None:
    spans = episodes(np.random.default_rng(0), 600.0, per_min=10.0, length_s=(1.0, 6.0))
    assert len(spans) > 50
    assert np.all(spans[:, 1] > spans[:, 0])
    assert np.all(spans[1:, 0] >= spans[:-1, 1])
