"""Custom body-velocity factors: values against hand results, Jacobians against numeric ones."""

import gtsam
import numpy as np
import pytest
from gtsam.symbol_shorthand import V, X

from gpr_fusion.factors import (
    body_velocity_error,
    gpr_speed_factor,
    interpolation_alpha,
    non_holonomic_factor,
    skew,
    wheel_factor,
)

EPS = 1e-6


def _values(rng: np.random.Generator) -> gtsam.Values:
    values = gtsam.Values()
    for k in (0, 1):
        R = gtsam.Rot3.Expmap(rng.normal(0.0, 0.6, 3))
        values.insert(X(k), gtsam.Pose3(R, rng.normal(0.0, 5.0, 3)))
        values.insert(V(k), rng.normal(0.0, 1.0, 3))
    return values


def _perturbed(values: gtsam.Values, key: int, delta: np.ndarray) -> gtsam.Values:
    out = gtsam.Values(values)
    if gtsam.Symbol(key).chr() == ord("x"):
        out.update(key, values.atPose3(key).retract(delta))
    else:
        out.update(key, values.atVector(key) + delta)
    return out


def _numeric_whitened_jacobian(factor: gtsam.CustomFactor, values: gtsam.Values) -> np.ndarray:
    columns = []
    for key in factor.keys():  # noqa: SIM118 - a gtsam factor, not a dict
        dim = 6 if gtsam.Symbol(key).chr() == ord("x") else 3
        for d in range(dim):
            delta = np.zeros(dim)
            delta[d] = EPS
            e_plus = factor.whitenedError(_perturbed(values, key, delta))
            e_minus = factor.whitenedError(_perturbed(values, key, -delta))
            columns.append((e_plus - e_minus) / (2 * EPS))
    return np.stack(columns, axis=1)


def _analytic_whitened_jacobian(factor: gtsam.CustomFactor, values: gtsam.Values) -> np.ndarray:
    A, _ = factor.linearize(values).jacobian()
    return A


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize(
    "make",
    [
        lambda: wheel_factor((X(0), X(1)), (V(0), V(1)), 0.3, 0.7, np.array([0.02, 0.05, 0.07])),
        lambda: gpr_speed_factor((X(0), X(1)), (V(0), V(1)), 0.8, -0.4, 0.03),
        lambda: non_holonomic_factor(X(1), V(1), np.array([0.05, 0.05])),
    ],
    ids=["wheel", "gpr", "non_holonomic"],
)
def test_the_factor_jacobians_match_central_differences(make, seed):
    values = _values(np.random.default_rng(seed))
    factor = make()
    np.testing.assert_allclose(
        _analytic_whitened_jacobian(factor, values), _numeric_whitened_jacobian(factor, values), atol=1e-5
    )


def test_the_wheel_error_is_the_interpolated_body_velocity_minus_the_measurement():
    values = _values(np.random.default_rng(3))
    alpha = 0.25
    u = [values.atPose3(X(k)).rotation().matrix().T @ values.atVector(V(k)) for k in (0, 1)]
    expected = (1 - alpha) * u[0] + alpha * u[1] - np.array([0.5, 0.0, 0.0])
    factor = wheel_factor((X(0), X(1)), (V(0), V(1)), alpha, 0.5, np.ones(3))
    np.testing.assert_allclose(factor.unwhitenedError(values), expected, atol=1e-12)


def test_the_errors_vanish_for_a_non_holonomic_state_at_the_measured_speed():
    R = gtsam.Rot3.Ypr(0.7, 0.05, -0.02)
    values = gtsam.Values()
    for k in (0, 1):
        values.insert(X(k), gtsam.Pose3(R, np.zeros(3)))
        values.insert(V(k), R.matrix() @ np.array([0.9, 0.0, 0.0]))
    keys = ((X(0), X(1)), (V(0), V(1)))
    assert np.abs(wheel_factor(*keys, 0.5, 0.9, np.ones(3)).unwhitenedError(values)).max() < 1e-12
    assert np.abs(gpr_speed_factor(*keys, 0.1, 0.9, 0.1).unwhitenedError(values)).max() < 1e-12
    assert np.abs(non_holonomic_factor(X(1), V(1), np.ones(2)).unwhitenedError(values)).max() < 1e-12


def test_a_state_with_zero_weight_is_not_a_key_of_the_factor():
    factor = gpr_speed_factor((X(0), X(1)), (V(0), V(1)), 1.0, 0.5, 0.1)
    assert list(factor.keys()) == [X(1), V(1)]


def test_the_pure_error_function_returns_jacobians_for_the_selected_rows():
    R = np.eye(3)
    error, jac = body_velocity_error([R], [np.array([1.0, 2.0, 3.0])], [1.0], np.zeros(2), (1, 2),
                                     with_jacobians=True)
    np.testing.assert_allclose(error, [2.0, 3.0])
    np.testing.assert_allclose(jac[0][:, :3], skew(np.array([1.0, 2.0, 3.0]))[1:])
    np.testing.assert_allclose(jac[1], np.eye(3)[1:])


def test_non_contiguous_rows_are_refused():
    with pytest.raises(ValueError, match="contiguous"):
        body_velocity_error([np.eye(3)], [np.zeros(3)], [1.0], np.zeros(2), (0, 2))


def test_alpha_is_the_position_of_the_stamp_in_the_interval():
    assert interpolation_alpha(150, 100, 300) == 0.25
    assert interpolation_alpha(50, 100, 300) == 0.0
    assert interpolation_alpha(400, 100, 300) == 1.0
    with pytest.raises(ValueError):
        interpolation_alpha(1, 5, 5)


@pytest.mark.parametrize("kernel", ["huber", "cauchy"])
def test_a_robust_gpr_factor_costs_like_gaussian_inside_its_threshold_and_less_beyond(kernel):
    values = _values(np.random.default_rng(3))
    plain = gpr_speed_factor((X(0), X(1)), (V(0), V(1)), 0.5, 0.0, 0.1)
    robust = gpr_speed_factor((X(0), X(1)), (V(0), V(1)), 0.5, 0.0, 0.1, robust=(kernel, 1.345))
    u = plain.unwhitenedError(values)[0]
    near = gpr_speed_factor((X(0), X(1)), (V(0), V(1)), 0.5, u - 0.05, 0.1, robust=(kernel, 1.345))
    near_plain = gpr_speed_factor((X(0), X(1)), (V(0), V(1)), 0.5, u - 0.05, 0.1)
    r = abs(u) / 0.1  # residual in sigmas
    assert r > 3.0
    assert near.error(values) == pytest.approx(near_plain.error(values), rel=0.1)  # half a sigma off
    assert robust.error(values) < 0.6 * plain.error(values)
    if kernel == "huber":
        assert robust.error(values) == pytest.approx(1.345 * r - 1.345**2 / 2, rel=1e-6)


def test_an_unknown_robust_kernel_is_refused():
    with pytest.raises(ValueError, match="robust kernel"):
        gpr_speed_factor((X(0), X(1)), (V(0), V(1)), 0.5, 0.0, 0.1, robust=("tukey", 4.0))
