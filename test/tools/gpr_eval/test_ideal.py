"""The best reader of a pair: its block's matched-filter SNR, its block-mean displacement, and the table it
makes (known answers on hand-made truth)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from gpr_eval.ideal import MIN_SIGMA_M, block_mean_m, ideal_pairs, pair_snr
from gpr_eval.pairs import PairTable


def _truth(dist_m: np.ndarray, energy: np.ndarray) -> SimpleNamespace:
    return SimpleNamespace(trace_t_ns=np.arange(dist_m.size, dtype=np.int64) * 50_000_000, trace_abs_dist_m=dist_m,
                           trace_reflector_energy=energy, noise_sigma_counts=2.0)


def _table(t_prev_ns: np.ndarray, t_curr_ns: np.ndarray, true_m: np.ndarray) -> PairTable:
    n = true_m.size
    nan = np.full(n, np.nan)
    return PairTable(pair_index=np.arange(n), t_prev_ns=t_prev_ns, t_curr_ns=t_curr_ns, t_emit_ns=t_curr_ns,
                     dist_m=nan, variance_m2=nan, sign=np.ones(n), scores={}, salient={}, true_m=true_m,
                     wheel_m=true_m, valid=np.isfinite(true_m))


def test_a_pairs_snr_is_its_blocks_reflector_energy_over_the_noise_variance():
    energy = np.zeros(200)
    energy[100:110] = 8.0  # ten traces of echo, 2 each in noise-variance units
    truth = _truth(np.arange(200) * 0.03, energy)
    t = truth.trace_t_ns
    snr = pair_snr(truth, t[[80, 150]], t[[88, 158]], 32)  # blocks [48, 120) and [118, 190)
    assert snr == pytest.approx([20.0, 0.0])


def test_the_block_mean_displacement_is_exact_at_constant_speed_and_the_blocks_average_when_it_changes():
    truth = _truth(np.arange(200) * 0.03, np.zeros(200))
    t = truth.trace_t_ns
    assert block_mean_m(truth, t[[80]], t[[88]], 32) == pytest.approx([0.24])
    j = np.arange(200, dtype=float)
    truth = _truth(1e-5 * j**3, np.zeros(200))  # the speed changes along the block (not linearly)
    got = block_mean_m(truth, t[[80]], t[[88]], 32)
    assert got == pytest.approx([(truth.trace_abs_dist_m[120] - truth.trace_abs_dist_m[48]) / 72 * 8])
    assert got != pytest.approx(truth.trace_abs_dist_m[88] - truth.trace_abs_dist_m[80])


def test_the_ideal_reader_reads_the_block_mean_where_echoes_are_and_reports_its_mean_squared_error():
    j = np.arange(400, dtype=float)
    energy = np.where(j < 200, 40.0, 0.0)  # echoes under the first half of the track only
    truth = _truth(1e-6 * j**3, energy)
    t = truth.trace_t_ns
    prev, curr = t[[60, 100, 300, 340]], t[[68, 108, 308, 348]]
    true_m = truth.trace_abs_dist_m[[68, 108, 308, 348]] - truth.trace_abs_dist_m[[60, 100, 300, 340]]
    true_m[1] = np.nan  # an unlabelled pair is never read
    got = ideal_pairs(_table(prev, curr, true_m), truth, half_window=32)
    expected = block_mean_m(truth, prev[:1], curr[:1], 32)
    np.testing.assert_allclose(got.dist_m[0], expected[0])
    assert np.isnan(got.dist_m[1:]).all()  # unlabelled, then two pairs over empty ground
    assert got.variance_m2 == pytest.approx(np.full(4, max((expected[0] - true_m[0]) ** 2, MIN_SIGMA_M**2)))
    assert np.array_equal(got.true_m, true_m, equal_nan=True) and np.array_equal(got.t_prev_ns, prev)
