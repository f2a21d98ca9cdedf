"""gpr_fusion.retraction: a slip's onset, already in wheel factors when the detector flags it, taken back out."""

from __future__ import annotations

import dataclasses

import gtsam
import numpy as np
import pytest
from gtsam.symbol_shorthand import V, X

from gpr_fusion import FusionConfig, FusionEstimator
from gpr_fusion.keyframes import Keyframe
from gpr_fusion.retraction import RecentWheelFactors, WheelFactor

S_NS = 1_000_000_000


def _slip(motion, start_s: float, length_s: float, ratio: float, ramp_s: float = 0.2) -> np.ndarray:
    """(N,) slip fraction of `motion`'s samples: up to `ratio` over `ramp_s`, held, down again (as gpr_sim's)."""
    t = (motion.t_ns - motion.t_ns[0]) * 1e-9
    return ratio * np.minimum(np.clip((t - start_s) / ramp_s, 0, 1), np.clip((start_s + length_s - t) / ramp_s, 0, 1))


def _slipping(motion, *episodes: tuple[float, float, float]):
    """`motion` with a wheel that reads (1 - slip) of the speed over each (start_s, length_s, ratio)."""
    slip = np.maximum.reduce([_slip(motion, *e) for e in episodes])
    return dataclasses.replace(motion, speed_mps=motion.speed_mps * (1.0 - slip))


def _keyframe(index: int, t_ns: int) -> Keyframe:
    return Keyframe(index, t_ns, t_ns * 1e-9, gtsam.Pose3(), np.zeros(3), gtsam.imuBias.ConstantBias())


def _factor(index: int, readings: list[tuple[int, float]], slot: int) -> WheelFactor:
    """Keyframe `index` at index x 0.1 s, its interval from the one before, averaging `readings` (t_ns, v)."""
    used = tuple((t, v, 1e-4) for t, v in readings)
    return WheelFactor(_keyframe(index - 1, (index - 1) * S_NS // 10), index, index * S_NS // 10, used, 1.02, slot,
                       slot + 100)


def _forward_error(factor: gtsam.NonlinearFactor, prev: int, k: int, v_fwd_mps: float) -> np.ndarray:
    """The factor's whitened error with both keyframes at the origin, unrotated, moving forward at `v_fwd_mps`."""
    values = gtsam.Values()
    for index in (prev, k):
        values.insert(X(index), gtsam.Pose3())
        values.insert(V(index), np.array([v_fwd_mps, 0.0, 0.0]))
    return factor.whitenedError(values)


def test_the_factors_that_averaged_a_reading_after_the_onset_are_replaced_by_those_of_their_earlier_readings():
    recent = RecentWheelFactors(keep_s=0.8)
    ms = S_NS // 1000
    recent.add(_factor(1, [(40 * ms, 0.50), (60 * ms, 0.50), (80 * ms, 0.50)], slot=7))
    recent.add(_factor(2, [(140 * ms, 0.60), (160 * ms, 0.40), (180 * ms, 0.30)], slot=9))
    recent.add(_factor(3, [(240 * ms, 0.30), (260 * ms, 0.30)], slot=12))
    out = recent.retract(150 * ms, FusionConfig())
    assert [r.old.slot for r in out] == [9, 12] and len(recent) == 1  # the first factor stays
    straddling, after = out
    assert [w[0] for w in straddling.used] == [140 * ms] and straddling.taken_back == 2
    # the replacement reads the scale times the earlier reading alone: zero error there, and not at the old mean
    assert np.abs(_forward_error(straddling.factor, 1, 2, 1.02 * 0.60)).max() < 1e-9
    assert np.abs(_forward_error(straddling.factor, 1, 2, 1.02 * 0.43)).max() > 1.0
    # every reading after the onset: the non-holonomic rows alone, on the keyframe itself
    assert after.used == () and after.taken_back == 2 and after.factor.dim() == 2
    assert list(after.factor.keys()) == [X(3), V(3)]


def test_only_the_factors_within_keep_s_of_the_newest_are_kept():
    recent = RecentWheelFactors(keep_s=0.25)
    for index in range(1, 9):
        recent.add(_factor(index, [(index * S_NS // 10, 0.5)], slot=index))
    assert len(recent) == 3  # 0.6, 0.7 and 0.8 s


def test_a_slips_onset_is_taken_back_out_of_the_graph_and_the_run_ends_closer_to_the_truth(synth):
    motion = synth.synthesize([(2.0, 0.0, 0.0), (2.0, 0.3, 0.0), (26.0, 0.0, 0.0)])
    slipping = _slipping(motion, (15.0, 1.5, 0.3))
    errors, counters = {}, {}
    for retract in (True, False):
        est = FusionEstimator(FusionConfig(wheel_slip_retract=retract))
        updates = list(synth.feed(est, slipping))
        errors[retract] = synth.max_position_error_m(motion, updates)
        counters[retract] = est.counters
    # the readings of the detector's span before its flag, 0.35 s at 50 Hz; none without retraction
    assert 14 <= counters[True]["wheel_retracted"] <= 20
    assert counters[False]["wheel_retracted"] == 0
    assert counters[True]["wheel_slipping"] == counters[False]["wheel_slipping"]
    assert errors[True] < 0.8 * errors[False]


def test_after_slips_are_taken_back_the_smoother_and_the_recorded_graph_hold_the_same_factors(synth):
    """With a lag longer than the run nothing is marginalised, so the smoother's factor list and the run's recorded
    graph (what the batch solve optimises) must be the same factors: a wrong slot removed, or a replacement left
    out, changes their count or their error at the same values."""
    rng = np.random.default_rng(7)
    motion = synth.synthesize(synth.TURN)
    noisy = dataclasses.replace(
        _slipping(motion, (20.0, 1.5, 0.3), (45.0, 2.0, 0.35)),
        accel_mps2=motion.accel_mps2 + rng.normal(0.0, 0.1, motion.accel_mps2.shape),
        gyro_radps=motion.gyro_radps + rng.normal(0.0, 0.03, motion.gyro_radps.shape))
    est = FusionEstimator(FusionConfig(smoother_lag_s=600.0), record_graph=True)
    list(synth.feed(est, noisy))
    assert est.counters["wheel_retracted"] >= 28  # both onsets
    recorded, held = est.recorded_factors, est.smoother.getFactors()
    present = [n for n in range(recorded.size()) if recorded.exists(n)]
    assert recorded.size() - len(present) >= 4  # the replaced factors are gone from the recorded graph
    assert len(present) == sum(held.exists(n) for n in range(held.size()))
    values = est.recorded_estimate()
    assert held.error(values) == pytest.approx(recorded.error(values), rel=1e-12)
