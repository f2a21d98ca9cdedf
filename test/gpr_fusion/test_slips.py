"""gpr_fusion.slips: a wheel that slips against an IMU that feels no deceleration, and one that follows the IMU."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gpr_fusion import FusionConfig, FusionEstimator
from gpr_fusion.slips import SlipDetector

T0_NS = 1_700_000_000_000_000_000
IMU_DT_S, WHEEL_EVERY = 0.005, 4  # 200 Hz IMU, 50 Hz wheel


def detector(**overrides: float) -> SlipDetector:
    c = FusionConfig()
    kw = dict(threshold_mps=c.wheel_slip_threshold_mps, window_s=c.wheel_slip_window_s,
              average_s=c.wheel_slip_average_s, max_s=c.wheel_slip_max_s, bias_window_s=c.wheel_slip_bias_window_s)
    return SlipDetector(**{**kw, **overrides})


def run(speed_mps: np.ndarray, slip: np.ndarray, *, bias_mps2: float = 0.05, det: SlipDetector | None = None):
    """Feed a cart whose forward speed is `speed_mps` (N,) at 200 Hz (the accelerometer reads its derivative plus
    a constant bias and tilt) and whose wheel reads speed x (1 - slip); returns (wheel sample indices, flags)."""
    det = det if det is not None else detector()
    accel = np.gradient(speed_mps, IMU_DT_S) + bias_mps2
    idx, flags = [], []
    for i in range(speed_mps.size):
        t = T0_NS + int(round(i * IMU_DT_S * 1e9))
        if i % WHEEL_EVERY == 0:
            idx.append(i)
            flags.append(det.slipping(t, float(speed_mps[i] * (1.0 - slip[i]))))
        det.add_imu(t, float(accel[i]))
    return np.array(idx), np.array(flags)


def slip_episode(n: int, start_s: float, length_s: float, ratio: float, ramp_s: float = 0.2) -> np.ndarray:
    """(N,) slip fraction: up to `ratio` over `ramp_s`, held, down again over `ramp_s` (as gpr_sim's wheel)."""
    t = np.arange(n) * IMU_DT_S
    rise = np.clip((t - start_s) / ramp_s, 0.0, 1.0)
    fall = np.clip((start_s + length_s - t) / ramp_s, 0.0, 1.0)
    return ratio * np.minimum(rise, fall)


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_a_slip_of_a_quarter_is_held_back_from_its_onset_to_its_end_in_either_direction(direction):
    n = int(30.0 / IMU_DT_S)
    speed = direction * np.full(n, 0.6)
    slip = slip_episode(n, 20.0, 1.5, 0.25)
    idx, flags = run(speed, slip)
    t = idx * IMU_DT_S
    assert not flags[t < 20.0].any() and not flags[t > 21.6].any()
    inside = (t >= 20.15) & (t <= 21.35)  # the slip's plateau, its ramps aside
    assert flags[inside].all()


def test_a_wheel_that_follows_the_imu_through_speed_changes_and_stops_is_never_held_back():
    t = np.arange(int(40.0 / IMU_DT_S)) * IMU_DT_S
    speed = np.clip(0.5 * t, 0.0, 1.0) - np.clip(0.8 * (t - 15.0), 0.0, 1.0) + np.clip(1.0 * (t - 25.0), 0.0, 0.4)
    _, flags = run(speed, np.zeros(t.size))
    assert not flags.any()


def test_a_wheel_short_for_good_is_trusted_again_after_the_longest_slip():
    n = int(30.0 / IMU_DT_S)
    slip = np.where(np.arange(n) * IMU_DT_S >= 10.0, 0.3, 0.0)  # a step the wheel never recovers from
    idx, flags = run(np.full(n, 0.8), slip, det=detector(max_s=2.0))
    t = idx * IMU_DT_S
    held = t[flags]
    assert held.size > 0 and held.min() >= 10.0 and held.max() <= 10.0 + 2.0 + 0.05
    assert not flags[t > 12.1].any()


def test_a_small_shortfall_under_the_threshold_is_not_a_slip():
    n = int(30.0 / IMU_DT_S)
    _, flags = run(np.full(n, 0.5), slip_episode(n, 20.0, 1.5, 0.1))  # 0.05 m/s short, under 0.08
    assert not flags.any()


def test_a_wheel_that_brakes_while_the_imu_is_silent_is_not_held_back():
    det = detector()
    n = int(20.0 / IMU_DT_S)
    t = np.arange(n) * IMU_DT_S
    speed = 0.8 - np.clip(0.6 * (t - 10.0), 0.0, 0.8)  # brakes to a stop from 10 s on ...
    silent = (t >= 9.9) & (t < 11.5)  # ... while the IMU has a gap
    flags = []
    for i in range(n):
        stamp = T0_NS + int(round(t[i] * 1e9))
        if i % WHEEL_EVERY == 0:
            flags.append(det.slipping(stamp, float(speed[i])))
        if not silent[i]:
            det.add_imu(stamp, float(np.gradient(speed, IMU_DT_S)[i]))
    assert not any(flags)


def test_the_estimator_leaves_a_slips_readings_out_counts_them_and_keeps_them_without_detection(synth):
    motion = synth.synthesize([(2.0, 0.0, 0.0), (2.0, 0.3, 0.0), (26.0, 0.0, 0.0)])
    slipping = dataclasses.replace(motion, speed_mps=motion.speed_mps * (1.0 - slip_episode(motion.t_ns.size, 15.0,
                                                                                           1.5, 0.3)))
    counts = {}
    for on in (True, False):
        est = FusionEstimator(FusionConfig(wheel_slip_detection=on))
        list(synth.feed(est, slipping, wheel_every=WHEEL_EVERY))
        counts[on] = est.counters
    held = counts[True]["wheel_slipping"]
    assert 60 <= held <= 75  # the slip's 1.5 s hold 75 readings at 50 Hz, less the ramps' first shortfall
    assert counts[False]["wheel_slipping"] == 0
    assert counts[True]["wheel_accepted"] == counts[False]["wheel_accepted"]


@pytest.mark.parametrize("name", ["STRAIGHT", "TURN", "STOP"])
def test_noisy_runs_whose_wheel_never_slips_lose_no_reading(synth, name):
    """The noise of the smoother-against-batch test (test_batch.py): 0.1 m/s^2 on the accelerometer, 0.03 rad/s on
    the gyro, 0.02 m/s on every wheel reading."""
    motion = synth.synthesize(getattr(synth, name))
    rng = np.random.default_rng(7)
    noisy = dataclasses.replace(
        motion, accel_mps2=motion.accel_mps2 + rng.normal(0.0, 0.1, motion.accel_mps2.shape),
        gyro_radps=motion.gyro_radps + rng.normal(0.0, 0.03, motion.gyro_radps.shape),
        speed_mps=motion.speed_mps + rng.normal(0.0, 0.02, motion.speed_mps.shape))
    est = FusionEstimator(FusionConfig())
    list(synth.feed(est, noisy, wheel_every=WHEEL_EVERY))
    assert est.counters["wheel_accepted"] == 3000 and est.counters["wheel_slipping"] == 0
