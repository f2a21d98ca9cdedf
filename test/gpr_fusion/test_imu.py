"""Preintegration over one keyframe interval: zero-order hold and the IMU-gap model."""

import gtsam
import numpy as np

from gpr_fusion import FusionConfig
from gpr_fusion.imu import ImuInterval, preintegration_params

MS = 1_000_000
G = FusionConfig().gravity_mps2


def _interval(held, *, max_hold_ms=50, bias=None):
    config = FusionConfig()
    return ImuInterval(
        preintegration_params(config),
        preintegration_params(config, noise_scale=config.imu_gap_noise_scale),
        bias if bias is not None else gtsam.imuBias.ConstantBias(),
        0,
        held,
        max_hold_ns=max_hold_ms * MS,
        gravity_mps2=G,
    )


def _predict(pim, v_odom, R=None, bias=None):
    nav = gtsam.NavState(gtsam.Pose3(R if R is not None else gtsam.Rot3(), np.zeros(3)), v_odom)
    return pim.predict(nav, bias if bias is not None else gtsam.imuBias.ConstantBias())


def test_regular_samples_are_held_until_the_next_one():
    at_rest = (np.array([0.0, 0.0, G]), np.zeros(3))
    interval = _interval(at_rest)
    for i in range(1, 21):
        interval.add(i * 5 * MS, np.array([1.0, 0.0, G]), np.zeros(3))
    pim, gap = interval.close(100 * MS, gtsam.Rot3())
    assert not gap and interval.n_samples == 20
    assert abs(pim.deltaTij() - 0.1) < 1e-12
    # 1 m/s² held from 5 ms to 100 ms (the first 5 ms hold the at-rest sample)
    np.testing.assert_allclose(_predict(pim, np.zeros(3)).velocity(), [0.095, 0.0, 0.0], atol=1e-12)


def test_an_interval_without_imu_keeps_the_velocity_and_is_a_gap():
    interval = _interval((np.array([0.5, 0.0, G]), np.zeros(3)), max_hold_ms=10)
    R = gtsam.Rot3.Yaw(0.3)
    pim, gap = interval.close(250 * MS, R)
    assert gap
    nav = _predict(pim, np.array([1.0, 0.0, 0.0]), R)
    # 10 ms of the held 0.5 m/s² along body x, then constant velocity
    expected = np.array([1.0, 0.0, 0.0]) + R.matrix() @ [0.005, 0.0, 0.0]
    np.testing.assert_allclose(nav.velocity(), expected, atol=1e-9)
    assert abs(pim.deltaTij() - 0.25) < 1e-12


def test_a_gap_inflates_the_preintegration_noise():
    sample = (np.array([0.0, 0.0, G]), np.zeros(3))
    regular, with_gap = _interval(sample), _interval(sample)
    for i in range(1, 21):
        regular.add(i * 5 * MS, *sample)
    with_gap.add(5 * MS, *sample)
    with_gap.add(100 * MS, *sample)  # a 95 ms hole
    pim_regular, gap_regular = regular.close(100 * MS, gtsam.Rot3())
    pim_gap, gap_gap = with_gap.close(100 * MS, gtsam.Rot3())
    assert not gap_regular and gap_gap
    assert np.trace(pim_gap.preintMeasCov()) > 100 * np.trace(pim_regular.preintMeasCov())


def test_the_gap_fill_cancels_the_accelerometer_bias():
    bias = gtsam.imuBias.ConstantBias(np.array([0.1, -0.05, 0.02]), np.array([0.01, 0.0, 0.0]))
    interval = _interval(None, bias=bias)
    pim, gap = interval.close(200 * MS, gtsam.Rot3())
    assert gap
    nav = _predict(pim, np.zeros(3), bias=bias)
    np.testing.assert_allclose(nav.velocity(), np.zeros(3), atol=1e-12)
    np.testing.assert_allclose(nav.attitude().matrix(), np.eye(3), atol=1e-12)
