"""Start-up alignment: the gyro-bias prior is as tight as the static window's mean allows."""

import numpy as np
import pytest

from gpr_fusion import FusionConfig
from gpr_fusion.alignment import align_gravity, gyro_bias_prior_sigma, initial_priors


def test_the_gyro_bias_prior_is_the_windows_standard_error_and_the_floor_in_quadrature():
    c = FusionConfig(imu_gyro_noise_density=2e-3, init_gyro_bias_sigma_radps=5e-4)
    assert gyro_bias_prior_sigma(c, 4.0) == pytest.approx(np.hypot(1e-3, 5e-4))
    assert gyro_bias_prior_sigma(c, 1e6) == pytest.approx(5e-4, rel=1e-3)  # a long window: the floor


def test_a_static_window_puts_its_mean_gyro_and_that_sigma_into_the_bias_prior():
    rng = np.random.default_rng(0)
    accel = np.tile([0.0, 0.0, 9.80665], (800, 1)) + rng.normal(0.0, 0.01, (800, 3))
    gyro = np.tile([1e-3, -2e-3, 3e-3], (800, 1)) + rng.normal(0.0, 1e-3, (800, 3))
    c = FusionConfig()
    al = align_gravity(accel, gyro, static_accel_std_mps2=0.4, static_gyro_std_radps=0.1, window_s=4.0)
    graph, values = initial_priors(c, al, k=0, position_m=np.zeros(3), v_fwd_mps=0.0)
    bias_prior = graph.at(2)
    np.testing.assert_allclose(values.atConstantBias(bias_prior.keys()[0]).gyroscope(), gyro.mean(axis=0))
    sigmas = bias_prior.noiseModel().sigmas()
    assert sigmas[3:] == pytest.approx([gyro_bias_prior_sigma(c, 4.0)] * 3)
