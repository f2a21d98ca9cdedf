"""The offline pipeline on a short generated sequence: every mode runs, the same run twice is the same run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gpr_eval.config import MODES, EvalConfig
from gpr_eval.pairs import NEVER
from gpr_eval.pipeline import ModelPaths, PipelineConfig, evaluate_prepared, evaluate_sequence, prepare_sequence
from gpr_eval.report import sequence_entry

pytestmark = pytest.mark.slow


def test_the_offline_pipeline_runs_all_three_modes_on_a_short_generated_sequence(evaluated):
    assert tuple(evaluated.modes) == MODES and evaluated.skipped == {}
    for mode in MODES:
        m = evaluated.modes[mode]
        assert np.isfinite(m.ate.ate_m) and np.isfinite(m.ate_causal.ate_m)
        assert m.ate.n_matched > 100  # 5 Hz total station over 40 s, minus dropouts
        assert m.run.counters["resets"] == 0
    obs = {mode: evaluated.modes[mode].gpr_observations for mode in MODES}
    assert obs["imu_we"] == 0 < obs["intermittent"] < obs["continuous"]
    assert evaluated.modes["continuous"].run.counters["gpr_used"] > 0
    assert evaluated.modes["imu_we"].run.counters["gpr_accepted"] == 0
    assert evaluated.length_m > 10.0


def test_the_pair_table_holds_every_pair_with_its_emission_after_its_current_window(evaluated):
    p = evaluated.pairs
    n = len(p)
    assert n > 50
    for name in ("t_prev_ns", "t_curr_ns", "t_emit_ns", "dist_m", "variance_m2", "sign", "true_m", "valid"):
        assert getattr(p, name).shape == (n,)
    emitted = p.t_emit_ns != NEVER
    lookahead_ns = (32 + 3) * 45_000_000  # W/2 + L traces at a little over 20 traces/s
    assert (p.t_emit_ns[emitted] - p.t_curr_ns[emitted] > lookahead_ns).all()
    assert set(p.scores) == set(p.salient) == {"hvs", "hv", "hs", "vs"}
    assert p.valid.mean() > 0.8 and np.isfinite(p.dist_m).all()


def test_rerunning_the_pipeline_gives_identical_numbers(evaluated, short_sequence: Path, random_models: ModelPaths):
    again = evaluate_sequence(short_sequence, PipelineConfig(), random_models)
    assert sequence_entry(again) == sequence_entry(evaluated)  # what results.json reports
    for name in ("dist_m", "variance_m2", "sign", "t_emit_ns"):
        np.testing.assert_array_equal(getattr(again.pairs, name), getattr(evaluated.pairs, name))
    for variant, scores in evaluated.pairs.scores.items():
        np.testing.assert_array_equal(again.pairs.scores[variant], scores)
    for mode in MODES:
        a, b = evaluated.modes[mode], again.modes[mode]
        np.testing.assert_array_equal(a.run.causal_t_ns, b.run.causal_t_ns)
        # from bit-identical inputs the fusion differs by ~1e-12 m in about one process in ten (measured): its
        # vectorised kernels (gtsam's Eigen, numpy) can round by where the allocator put their arrays
        np.testing.assert_allclose(a.run.final.p_odom_m, b.run.final.p_odom_m, rtol=0, atol=1e-9)
        assert a.ate.ate_m == pytest.approx(b.ate.ate_m, rel=1e-9, abs=0)
        assert a.ate_causal.ate_m == pytest.approx(b.ate_causal.ate_m, rel=1e-9, abs=0)


def test_without_weights_only_imu_we_runs_and_gives_the_same_trajectory(evaluated, short_sequence, tmp_path):
    bare = evaluate_sequence(short_sequence, PipelineConfig(), ModelPaths(odom=tmp_path / "none.pt",
                                                                          saliency_dir=tmp_path))
    assert set(bare.modes) == {"imu_we"}
    assert set(bare.skipped) == {"continuous", "intermittent"}
    assert bare.modes["imu_we"].ate.ate_m == evaluated.modes["imu_we"].ate.ate_m


def test_computing_covariances_offline_does_not_change_the_estimates(evaluated, short_sequence, random_models):
    cfg = PipelineConfig(eval=EvalConfig(compute_covariance=True))
    with_cov = evaluate_prepared(prepare_sequence(short_sequence, cfg, random_models), cfg, modes=("continuous",))
    np.testing.assert_array_equal(with_cov.modes["continuous"].run.final.p_odom_m,
                                  evaluated.modes["continuous"].run.final.p_odom_m)


def test_an_oracle_run_needs_no_odometry_weights_and_fuses_the_scaled_labels(short_sequence, tmp_path):
    bare = ModelPaths(odom=tmp_path / "none.pt", saliency_dir=tmp_path)
    cfg = PipelineConfig(eval=EvalConfig(gpr_source="oracle", oracle_bias=0.02))
    result = evaluate_prepared(prepare_sequence(short_sequence, cfg, bare), cfg, modes=("imu_we", "continuous"))
    assert set(result.modes) == {"imu_we", "continuous"} and result.skipped == {}
    p = result.pairs
    labelled = p.valid & np.isfinite(p.true_m)
    np.testing.assert_allclose(p.dist_m[labelled], 1.02 * np.abs(p.true_m[labelled]))
    assert result.modes["continuous"].run.counters["gpr_used"] > 50


def test_an_ideal_reader_run_fuses_block_means_and_on_a_real_folder_says_it_needs_the_truth(short_sequence,
                                                                                           tmp_path):
    import shutil

    from gpr_eval.errors import EvalError
    from gpr_eval.ideal import block_mean_m
    from gpr_sim.truth import load_truth

    bare = ModelPaths(odom=tmp_path / "none.pt", saliency_dir=tmp_path)
    cfg = PipelineConfig(eval=EvalConfig(gpr_source="ideal", references=False))
    result = evaluate_prepared(prepare_sequence(short_sequence, cfg, bare), cfg, modes=("continuous",))
    p = result.pairs
    read = np.isfinite(p.dist_m)
    assert read.mean() > 0.5  # nsh_h: echoes under most of the track
    half_window = cfg.preproc_for("nsh_h").window_traces // 2
    block = block_mean_m(load_truth(short_sequence), p.t_prev_ns, p.t_curr_ns, half_window)
    np.testing.assert_allclose(p.dist_m[read], np.abs(block[read]))
    assert result.modes["continuous"].run.counters["gpr_used"] > 50
    real = tmp_path / short_sequence.name
    shutil.copytree(short_sequence, real)
    with pytest.raises(EvalError, match="no truth sidecar"):
        evaluate_prepared(prepare_sequence(real, cfg, bare), cfg, modes=("continuous",))


def test_the_ceilings_run_beside_the_modes_and_the_exact_wheel_needs_a_truth_sidecar(short_sequence, tmp_path):
    import shutil

    bare = ModelPaths(odom=tmp_path / "none.pt", saliency_dir=tmp_path)
    cfg = PipelineConfig()
    assert cfg.modes(("imu_we",)) == ("imu_we", "oracle_gpr", "imu_we_exact_wheel")
    assert PipelineConfig(eval=EvalConfig(references=False)).modes(("imu_we",)) == ("imu_we",)
    result = evaluate_prepared(prepare_sequence(short_sequence, cfg, bare), cfg, modes=cfg.modes(("imu_we",)))
    assert set(result.modes) == {"imu_we", "oracle_gpr", "imu_we_exact_wheel"} and result.skipped == {}
    assert result.modes["oracle_gpr"].run.counters["gpr_used"] > 50
    assert result.modes["imu_we_exact_wheel"].run.counters.get("gpr_used", 0) == 0
    real = tmp_path / short_sequence.name  # the same CSVs without the generator's truth: a "real" folder
    shutil.copytree(short_sequence, real)
    result = evaluate_prepared(prepare_sequence(real, cfg, bare), cfg, modes=cfg.modes(("imu_we",)))
    assert set(result.modes) == {"imu_we", "oracle_gpr"}
    assert "not a generated sequence" in result.skipped["imu_we_exact_wheel"]


@pytest.fixture(scope="module")
def wheel_5pct(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """60 s of gates_g whose wheel radius is 5 % off."""
    from gpr_sim import SimConfig, simulate_to

    cfg = SimConfig(site="gates_g", seed=7, duration_s=60.0, wheel_scale_error_min=0.05, wheel_scale_error_max=0.05)
    return simulate_to(tmp_path_factory.mktemp("wheel5"), cfg)


def test_with_a_5_percent_wheel_exact_gpr_captures_all_the_gain_and_imu_we_loses_by_over_20_percent(
    wheel_5pct, tmp_path
):
    from gpr_eval.report import build_results

    bare = ModelPaths(odom=tmp_path / "none.pt", saliency_dir=tmp_path)
    cfg = PipelineConfig()
    result = evaluate_prepared(prepare_sequence(wheel_5pct, cfg, bare), cfg, modes=cfg.modes(("imu_we",)))
    doc = build_results([result], config={}, data={})
    ate = doc["weighted_ate_m"]["overall"]
    assert doc["gain_captured"]["overall"]["oracle_gpr"] == 1.0
    assert ate["imu_we"] > 1.2 * ate["oracle_gpr"]


def test_a_gpr_reader_10_percent_long_on_every_pair_leaves_the_run_within_2_percent_of_imu_we(wheel_5pct, tmp_path):
    bare = ModelPaths(odom=tmp_path / "none.pt", saliency_dir=tmp_path)
    # 10 % long, reporting a 5 cm sigma per pair as the shipped network's variance model does
    cfg = PipelineConfig(eval=EvalConfig(gpr_source="oracle", oracle_bias=0.10, oracle_noise_m=0.05))
    result = evaluate_prepared(prepare_sequence(wheel_5pct, cfg, bare), cfg, modes=("imu_we", "continuous"))
    assert result.modes["continuous"].run.counters["gpr_used"] > 100
    assert result.modes["continuous"].ate.ate_m <= 1.02 * result.modes["imu_we"].ate.ate_m
