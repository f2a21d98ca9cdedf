"""Speed, midpoint stamp and variance from a pair's distance; the variance model; the direction."""

from __future__ import annotations

import numpy as np
import pytest

from gpr_odom.errors import OdomInputError
from gpr_odom.velocity import (
    ReadingStretch,
    VarianceModel,
    WheelDirection,
    direction_from_displacement,
    fit_reading_stretch,
    fit_variance_model,
    velocity_from_distance,
)

T0 = 1_700_000_000 * 10**9


def test_the_speed_is_distance_over_the_window_interval_stamped_at_its_midpoint():
    vel = velocity_from_distance(-0.2, 1e-4, T0, T0 + 400_000_001)
    assert vel.t_ns == T0 + 200_000_000
    assert (vel.t_start_ns, vel.t_end_ns) == (T0, T0 + 400_000_001)
    assert vel.v_fwd_mps == pytest.approx(-0.2 / 0.400000001)
    assert vel.variance_m2ps2 == pytest.approx(1e-4 / 0.400000001**2)
    assert vel.dist_m == -0.2 and vel.dt_s == pytest.approx(0.4)


@pytest.mark.parametrize(("dist", "var", "t1", "message"), [
    (0.2, 1e-4, T0, "interval must be positive"),
    (0.2, 0.0, T0 + 1, "variance > 0"),
    (float("nan"), 1e-4, T0 + 1, "must be finite"),
])
def test_a_bad_interval_or_estimate_raises(dist, var, t1, message):
    with pytest.raises(OdomInputError, match=message):
        velocity_from_distance(dist, var, T0, t1)


def test_the_variance_model_is_a_floor_plus_a_relative_part():
    model = VarianceModel(4e-4, 0.05)
    np.testing.assert_allclose(model.variance_m2(np.array([0.0, 0.2])), [4e-4, 4e-4 + 1e-4])
    assert VarianceModel.from_list(model.to_list()) == model
    with pytest.raises(OdomInputError):
        VarianceModel.from_list([0.0, 0.1])


def test_fitting_recovers_the_floor_and_relative_error_of_simulated_residuals():
    rng = np.random.default_rng(0)
    d = rng.uniform(0.0, 0.4, 200_000)
    sigma = np.sqrt(1e-4 + (0.1 * d) ** 2)
    fitted = fit_variance_model(d, d + rng.normal(0.0, 1.0, d.size) * sigma)
    assert fitted.floor_m2 == pytest.approx(1e-4, rel=0.05)
    assert fitted.rel == pytest.approx(0.1, rel=0.03)


def test_a_stretch_fitted_on_a_shrunk_reader_gives_back_slope_one_and_keeps_the_summed_distance():
    rng = np.random.default_rng(1)
    true = rng.uniform(0.1, 0.45, 50_000)
    pred = 0.22 + 0.9 * (true - 0.22) + rng.normal(0.0, 0.01, true.size)  # drawn 10 % towards 22 cm
    stretch = fit_reading_stretch(pred, true)
    assert stretch.slope == pytest.approx(0.9, abs=0.005)
    assert stretch.pivot_m == pytest.approx(pred.mean())
    out = stretch.apply(pred)
    assert np.polyfit(true, out, 1)[0] == pytest.approx(1.0, abs=0.005)
    assert out.sum() == pytest.approx(pred.sum(), rel=1e-9)  # no estimate here stretches below 0
    assert ReadingStretch.from_list(stretch.to_list()) == stretch


def test_a_stretch_clips_at_zero_is_the_identity_at_slope_one_and_refuses_a_reader_that_does_not_rise():
    np.testing.assert_allclose(ReadingStretch(0.5, 0.2).apply(np.array([0.0, 0.2, 0.3])), [0.0, 0.2, 0.4])
    np.testing.assert_allclose(ReadingStretch(1.0, 0.2).apply(np.array([0.01, 0.3])), [0.01, 0.3])
    with pytest.raises(OdomInputError, match="slope > 0"):
        ReadingStretch.from_list([0.0, 0.2])
    with pytest.raises(OdomInputError, match="do not rise"):
        fit_reading_stretch(np.array([0.3, 0.2, 0.1]), np.array([0.1, 0.2, 0.3]))
    with pytest.raises(OdomInputError, match="varying truth"):
        fit_reading_stretch(np.array([0.1, 0.2]), np.array([0.2, 0.2]))


def test_the_wheel_gives_the_direction_over_an_interval_it_covers():
    wheel = WheelDirection(history_s=5.0)
    for i in range(200):  # 20 ms steps: forward 2 s, then backward 2 s
        wheel.push(T0 + i * 20_000_000, 0.5 if i < 100 else -0.5)
    assert wheel.direction(T0 + 200_000_000, T0 + 600_000_000) == 1.0
    assert wheel.direction(T0 + 2_500_000_000, T0 + 2_900_000_000) == -1.0
    assert wheel.displacement_m(T0 + 200_000_000, T0 + 600_000_000) == pytest.approx(0.2)
    assert wheel.direction(T0 + 3_900_000_000, T0 + 4_100_000_000) is None  # past the last sample
    assert wheel.direction(T0 - 1, T0 + 100) is None


def test_a_standing_cart_counts_as_forward_and_old_samples_are_forgotten():
    wheel = WheelDirection(history_s=1.0, still_m=1e-3)
    for i in range(100):
        wheel.push(T0 + i * 20_000_000, -1e-3)
    assert wheel.direction(T0 + 1_500_000_000, T0 + 1_900_000_000) == 1.0
    assert wheel.direction(T0, T0 + 100_000_000) is None
    assert len(wheel) <= 52


def test_the_wheel_refuses_stamps_that_do_not_increase_and_non_finite_speeds():
    wheel = WheelDirection(history_s=10.0)
    wheel.push(T0, 0.1)
    with pytest.raises(OdomInputError, match="does not increase"):
        wheel.push(T0, 0.1)
    with pytest.raises(OdomInputError, match="not finite"):
        wheel.push(T0 + 1, float("inf"))


def test_the_offline_direction_follows_the_wheel_displacement():
    got = direction_from_displacement(np.array([0.2, -0.2, -1e-4, 0.0]))
    np.testing.assert_array_equal(got, [1, -1, 1, 1])
