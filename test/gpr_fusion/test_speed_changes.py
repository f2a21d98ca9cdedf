"""gpr_fusion.speed_changes and WheelScaleFilter.add_speed_change: the wheel's scale from the IMU's speed changes."""

from __future__ import annotations

import numpy as np
import pytest

from gpr_fusion import FusionConfig, FusionEstimator
from gpr_fusion.speed_changes import SpeedChange, SpeedChanges
from gpr_fusion.wheel_scale import WheelScaleFilter

T0_NS = 1_700_000_000_000_000_000
IMU_DT_S, WHEEL_EVERY = 0.005, 4  # 200 Hz IMU, 50 Hz wheel
ACCEL_DENSITY = FusionConfig().imu_accel_noise_density


def stop_and_go(duration_s: float, seed: int = 0) -> np.ndarray:
    """(N,) forward speed [m/s] at 200 Hz: a cart that drives at 0.3-0.9 m/s, changing speed every few seconds and
    stopping now and then, with smooth transitions."""
    rng = np.random.default_rng(seed)
    n = int(duration_s / IMU_DT_S)
    targets, t = [], 0.0
    while t < duration_s:
        hold = rng.uniform(2.0, 5.0)
        targets.append((t, 0.0 if rng.random() < 0.2 else rng.uniform(0.3, 0.9)))
        t += hold
    knots_t = np.array([k[0] for k in targets])
    knots_v = np.array([k[1] for k in targets])
    t = np.arange(n) * IMU_DT_S
    step = knots_v[np.searchsorted(knots_t, t, side="right") - 1]
    kernel = np.hanning(int(1.0 / IMU_DT_S))  # about 1 s of transition
    return np.convolve(step, kernel / kernel.sum(), mode="same")


def feed(speed: np.ndarray, *, scale_error: float, bias_mps2: float, seed: int = 1, slips: np.ndarray | None = None,
         noise: bool = True, windows: SpeedChanges | None = None):
    """Feed `speed` (N,) into SpeedChanges: the accelerometer reads its derivative + bias (+ white noise at the
    configured density), the wheel speed / (1 + scale_error) (+ 5 mm/s noise); wheel readings where `slips` is True
    are reported as slips. Returns the windows given out."""
    rng = np.random.default_rng(seed)
    w = windows if windows is not None else SpeedChanges(window_s=1.0, max_gap_s=0.1, hold_s=0.4)
    accel = np.append(np.diff(speed) / IMU_DT_S, 0.0) + bias_mps2  # held over each step, as the graph holds it
    if noise:
        accel = accel + rng.normal(0.0, ACCEL_DENSITY / np.sqrt(IMU_DT_S), speed.size)
    out: list[SpeedChange] = []
    for i in range(speed.size):
        t = T0_NS + int(round(i * IMU_DT_S * 1e9))
        w.add_imu(t, float(accel[i]))
        if i % WHEEL_EVERY == 0:
            if slips is not None and slips[i]:
                w.slip(t)
            else:
                v = speed[i] / (1.0 + scale_error) + (rng.normal(0.0, 0.005) if noise else 0.0)
                w.add_wheel(t, float(v), 0.005**2)
        out += w.ready()
    return out


def scale_filter() -> WheelScaleFilter:
    c = FusionConfig()
    return WheelScaleFilter(prior_sigma=c.wheel_scale_prior_sigma, random_walk=c.wheel_scale_random_walk,
                            history_s=c.wheel_scale_history_s, min_speed_mps=c.wheel_scale_min_speed_mps,
                            gate_sigmas=c.wheel_scale_gate_sigmas, imu_bias_sigma=c.wheel_scale_imu_bias_sigma,
                            imu_bias_walk=c.wheel_scale_imu_bias_walk)


def test_noise_free_pairs_of_windows_give_the_wheels_change_of_mean_speed_and_the_imus_with_the_bias_times_t():
    speed = stop_and_go(30.0)
    changes = feed(speed, scale_error=0.04, bias_mps2=0.05, noise=False)
    assert 13 <= len(changes) <= 15  # 2 s each, none overlapping
    t = np.arange(speed.size) * IMU_DT_S
    for ch in changes:
        assert ch.dt_s == pytest.approx(1.0) and ch.imu_noise_s == pytest.approx(2.0 / 3.0)
        assert ch.t_end_ns - ch.t_start_ns == 2_000_000_000
        t0 = (ch.t_start_ns - T0_NS) * 1e-9
        first, second = (t >= t0 - 1e-9) & (t <= t0 + 1.0 + 1e-9), (t >= t0 + 1.0 - 1e-9) & (t <= t0 + 2.0 + 1e-9)
        true_dv = np.trapezoid(speed[second], t[second]) - np.trapezoid(speed[first], t[first])  # linear in a step
        # the IMU integrates the true change plus the bias over the window, exactly; the wheel reads it 4 % short
        # (its trapezoid over 50 Hz readings, to 0.1 mm/s)
        assert ch.dv_imu_mps == pytest.approx(true_dv + 0.05 * ch.dt_s, abs=1e-4)
        assert ch.dv_wheel_mps == pytest.approx(true_dv / 1.04, abs=1e-4)
        assert ch.dv_wheel_var_m2ps2 == pytest.approx(2 * 0.005**2 * 0.02, rel=0.05)  # white, 50 readings a window


@pytest.mark.parametrize("scale_error", [-0.04, 0.0, 0.03])
def test_the_filter_finds_the_wheels_radius_error_and_the_accelerometers_bias_from_three_minutes_of_driving(
    scale_error,
):
    f = scale_filter()
    for ch in feed(stop_and_go(180.0), scale_error=scale_error, bias_mps2=0.04):
        f.add_speed_change(ch, ACCEL_DENSITY)
    assert f.scale == pytest.approx(1.0 + scale_error, abs=0.006)
    assert f.imu_bias == pytest.approx(0.04, abs=0.008)  # its random walk keeps the last ~10 windows' worth
    assert f.sigma < 0.3 * f.prior_sigma
    assert f.imu_used >= 85 and f.imu_refused <= 2  # a pair every 2 s


def test_a_standing_cart_measures_the_bias_and_leaves_the_scale_at_its_prior():
    f = scale_filter()
    for ch in feed(np.zeros(int(60.0 / IMU_DT_S)), scale_error=0.03, bias_mps2=-0.02, noise=False):
        f.add_speed_change(ch, ACCEL_DENSITY)
    assert f.imu_used >= 28
    assert f.scale == 1.0
    assert f.sigma == pytest.approx(f.prior_sigma, rel=1e-3)
    assert f.imu_bias == pytest.approx(-0.02, abs=1e-4)


def test_a_slip_drops_the_pairs_that_end_within_the_hold_before_it_and_those_it_falls_in():
    speed = np.full(int(30.0 / IMU_DT_S), 0.5)
    slips = np.zeros(speed.size, dtype=bool)
    slips[int(12.3 / IMU_DT_S):int(13.2 / IMU_DT_S)] = True
    changes = feed(speed, scale_error=0.0, bias_mps2=0.0, slips=slips, noise=False)
    ends_s = sorted(round((ch.t_end_ns - T0_NS) * 1e-9, 2) for ch in changes)
    # [10, 12] ended within hold_s (0.4 s) before the first slip reading; [12, 13] and [13, 14] hold the slip
    assert ends_s == [2.0, 4.0, 6.0, 8.0, 10.0, 16.0, 18.0, 20.0, 22.0, 24.0, 26.0, 28.0]


def test_nothing_is_integrated_across_a_gap_of_the_imu():
    w = SpeedChanges(window_s=1.0, max_gap_s=0.1, hold_s=0.0)
    for i in range(int(12.0 / IMU_DT_S)):
        t = T0_NS + int(round(i * IMU_DT_S * 1e9))
        if not 4.5 <= i * IMU_DT_S < 5.0:  # the IMU is silent for half a second
            w.add_imu(t, 0.0)
        if i % WHEEL_EVERY == 0:
            w.add_wheel(t, 0.0, 1e-6)
    ends_s = [round((ch.t_end_ns - T0_NS) * 1e-9, 2) for ch in w.ready()]
    assert ends_s == [2.0, 4.0, 7.0, 9.0, 11.0]  # the window [4, 5] holds the gap; pairs again from 5 s


def test_the_estimator_scales_the_wheel_by_what_the_imu_says_and_not_with_the_calibration_off():
    speed = stop_and_go(120.0, seed=3)
    accel = np.append(np.diff(speed) / IMU_DT_S, 0.0) + 0.03
    on, off = FusionEstimator(FusionConfig()), FusionEstimator(FusionConfig().replace(wheel_scale_from_imu=False))
    for est in (on, off):
        for i in range(speed.size):
            t = T0_NS + int(round(i * IMU_DT_S * 1e9))
            if i % WHEEL_EVERY == 0:
                est.add_wheel(t, float(speed[i] / 1.03), 0.01**2)
            est.add_imu(t, np.array([accel[i], 0.0, 9.81]), np.zeros(3))
    assert on.wheel_scale[0] == pytest.approx(1.03, abs=0.003)
    assert off.wheel_scale == (1.0, FusionConfig().wheel_scale_prior_sigma)
