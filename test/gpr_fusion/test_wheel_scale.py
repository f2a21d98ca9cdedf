"""The wheel-scale filter against hand-computed Kalman updates."""

import math

import numpy as np
import pytest

from gpr_fusion.wheel_scale import WheelScaleFilter

S_NS = 1_000_000_000
T0_NS = 1_700_000_000 * S_NS


def _filter(**kw) -> WheelScaleFilter:
    args = dict(prior_sigma=0.05, random_walk=0.0, history_s=10.0, min_speed_mps=0.1, gate_sigmas=0.0) | kw
    return WheelScaleFilter(**args)


def _wheel(f: WheelScaleFilter, v_mps: float, seconds: float = 5.0) -> None:
    for j in range(int(seconds * 50) + 1):  # 50 Hz
        f.add_wheel(T0_NS + j * S_NS // 50, v_mps)


def test_one_gpr_speed_moves_the_scale_by_the_kalman_gain():
    f = _filter()
    _wheel(f, 0.5)
    assert f.add_gpr(T0_NS + S_NS, T0_NS + 2 * S_NS, 0.52, 0.01**2)
    p0, h = 0.05**2, 0.5
    gain = p0 * h / (h * h * p0 + 0.01**2)
    assert f.scale == pytest.approx(1.0 + gain * (0.52 - 0.5))
    assert f.variance == pytest.approx((1.0 - gain * h) * p0)


def test_many_noisy_gpr_speeds_converge_to_the_wheels_radius_error():
    f = _filter(random_walk=1e-4)
    _wheel(f, 0.6, seconds=10.0)
    rng = np.random.default_rng(0)
    for _ in range(400):  # 0.4 s windows, 0.1 m/s noise: about 0.16 / sqrt(400) = 0.8 % per observation set
        f.add_gpr(T0_NS + S_NS, T0_NS + S_NS + 400_000_000, 0.6 * 1.03 + rng.normal(0.0, 0.1), 0.1**2)
    assert f.used == 400
    assert f.scale == pytest.approx(1.03, abs=3 * f.sigma) and f.sigma < 0.01


def test_standstill_windows_outside_the_history_and_outliers_leave_the_scale_alone():
    f = _filter(gate_sigmas=3.0)
    _wheel(f, 0.05)
    assert not f.add_gpr(T0_NS + S_NS, T0_NS + 2 * S_NS, 0.05, 1e-4)  # below min_speed: no scale information
    _wheel(f, 0.5)
    assert not f.add_gpr(T0_NS - 2 * S_NS, T0_NS - S_NS, 0.5, 1e-4)  # before the history
    assert not f.add_gpr(T0_NS + S_NS, T0_NS + 2 * S_NS, 0.9, 1e-4)  # 80 % off: beyond the gate
    assert (f.scale, f.variance, f.used, f.refused) == (1.0, 0.05**2, 0, 1)


def test_the_random_walk_grows_the_variance_between_updates_and_reset_returns_to_the_prior():
    f = _filter(random_walk=1e-3)
    _wheel(f, 0.5)
    f.add_gpr(T0_NS, T0_NS + S_NS, 0.5, 1e-4)
    after_first = f.variance
    f.add_gpr(T0_NS + 3 * S_NS, T0_NS + 5 * S_NS, 0.5, 1e9)  # an uninformative observation 4 s later
    assert f.variance == pytest.approx(after_first + 1e-6 * 4.0, rel=1e-6)
    f.reset()
    assert (f.scale, f.used) == (1.0, 0) and math.isclose(f.sigma, 0.05)


def test_with_a_shared_gpr_scale_error_the_scale_moves_only_its_prior_share_of_the_way():
    f = _filter(gpr_bias_sigma=0.02)
    _wheel(f, 0.6, seconds=10.0)
    for _ in range(2000):  # GPR reads 3 % more than the wheel, almost without scatter
        assert f.add_gpr(T0_NS + S_NS, T0_NS + S_NS + 400_000_000, 0.6 * 1.03, 1e-6**2)
    p_s, p_b = 0.05**2, 0.02**2
    assert f.scale == pytest.approx(1.0 + 0.03 * p_s / (p_s + p_b), abs=1e-6)
    assert f.scale + f.gpr_bias == pytest.approx(1.03, abs=1e-6)
    assert f.sigma == pytest.approx(math.sqrt(p_s * p_b / (p_s + p_b)), rel=1e-3)


def test_one_gpr_speed_splits_its_innovation_between_the_wheel_scale_and_gprs_own_error():
    f = _filter(gpr_bias_sigma=0.02)
    _wheel(f, 0.5)
    assert f.add_gpr(T0_NS + S_NS, T0_NS + 2 * S_NS, 0.52, 0.01**2)
    p_s, p_b, h, r = 0.05**2, 0.02**2, 0.5, 0.01**2
    s_var = h * h * (p_s + p_b) + r
    assert f.scale == pytest.approx(1.0 + p_s * h / s_var * 0.02)
    assert f.gpr_bias == pytest.approx(p_b * h / s_var * 0.02)
    assert f.variance == pytest.approx(p_s - (p_s * h) ** 2 / s_var)


def test_a_gpr_speed_stamped_at_one_instant_is_compared_with_the_wheel_speed_interpolated_there():
    f = _filter()
    for j in range(11):  # 10 Hz, speed rising 0.4 -> 0.6 m/s over 1 s
        f.add_wheel(T0_NS + j * S_NS // 10, 0.4 + 0.02 * j)
    assert f.wheel_mean_mps(T0_NS + 250_000_000, T0_NS + 250_000_000) == pytest.approx(0.45)
    assert f.wheel_mean_mps(T0_NS + 300_000_000, T0_NS + 300_000_000) == pytest.approx(0.46)
    assert f.wheel_mean_mps(T0_NS + 2 * S_NS, T0_NS + 2 * S_NS) is None  # after the history
    assert f.add_gpr(T0_NS + 250_000_000, T0_NS + 250_000_000, 0.45 * 1.02, 0.01**2)
    p0, h = 0.05**2, 0.45
    assert f.scale == pytest.approx(1.0 + p0 * h / (h * h * p0 + 0.01**2) * (0.45 * 1.02 - 0.45))


def _block_mean_speed(t_s: np.ndarray, v_mps: np.ndarray, t_mid_s: float, half_span_s: float) -> float:
    inside = np.abs(t_s - t_mid_s) <= half_span_s
    return float(np.mean(v_mps[inside]))


@pytest.mark.parametrize(("pad_s", "reads_the_scale"), [(1.6, True), (0.0, False)])
def test_a_gpr_speed_read_from_a_whole_block_is_compared_with_the_wheel_over_that_block(pad_s, reads_the_scale):
    # The cart speeds up and slows down (period 8 s); the wheel reads 1 / 1.03 of the true speed. GPR reads
    # each pair exactly at its 3.6 s block's mean speed: its 0.4 s interval plus 1.6 s of traces each side.
    t_s = np.arange(0.0, 400.0, 0.02)
    v_true = 0.6 + 0.4 * np.sin(2 * np.pi * t_s / 8.0)
    f = _filter(history_s=10.0, window_pad_s=pad_s, min_speed_mps=0.0)
    step = 20  # a GPR speed every 0.4 s
    for j, (t, v) in enumerate(zip(t_s, v_true, strict=True)):
        f.add_wheel(T0_NS + int(round(t * 1e9)), v / 1.03)
        mid = t - 2.0  # the newest pair whose block has been driven
        if j % step == 0 and mid > 2.0:
            t0, t1 = T0_NS + int(round((mid - 0.2) * 1e9)), T0_NS + int(round((mid + 0.2) * 1e9))
            assert f.add_gpr(t0, t1, _block_mean_speed(t_s, v_true, mid, 1.8), 0.05**2)
    assert (abs(f.scale - 1.03) < 0.003) is reads_the_scale
    if not reads_the_scale:  # the smoothed speed regressed on the unsmoothed one: the scale reads low
        assert f.scale < 1.03 - 0.01


def test_a_gpr_speed_that_arrives_before_the_wheel_has_covered_its_block_waits_for_it():
    f = _filter(window_pad_s=1.6)
    _wheel(f, 0.5, seconds=3.0)
    assert not f.add_gpr(T0_NS + 2 * S_NS, T0_NS + 2 * S_NS + 400_000_000, 0.52, 0.01**2)  # its block: 0.4-4.0 s
    assert (f.pending, f.used, f.scale) == (1, 0, 1.0)
    for j in range(151, 201):  # the wheel goes on to 4.0 s
        f.add_wheel(T0_NS + j * S_NS // 50, 0.5)
    assert (f.pending, f.used) == (0, 1)
    p0, h = 0.05**2, 0.5
    assert f.scale == pytest.approx(1.0 + p0 * h / (h * h * p0 + 0.01**2) * 0.02)
