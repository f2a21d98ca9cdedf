"""analyses/gpr_oracle.py: graph variants from the command line, Weighted-ATE per site, and on a 40 s generated
sequence the reference rows (the wheel corrected), an exact oracle against IMU+WE, the ideal reader's reading and
the quieter gyro."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="module")
def oracle(load_analysis):
    return load_analysis("gpr_oracle")


def test_a_graph_variant_is_a_name_and_fusionconfig_fields_with_json_values(oracle):
    assert oracle._parse_graph("default:") == ("default", {})
    assert oracle._parse_graph("on:wheel_scale_state=true,smoother_lag_s=8") == (
        "on", {"wheel_scale_state": True, "smoother_lag_s": 8})
    assert oracle._parse_graph("off:wheel_scale_state=false") == ("off", {"wheel_scale_state": False})


def test_weighted_ate_is_per_site_and_overall_weighted_by_track_length(oracle):
    got = oracle._weighted([("nsh_b", 0.2, 100.0), ("nsh_b", 0.4, 300.0), ("gates_g", 1.0, 100.0)])
    assert got == {"gates_g": 1.0, "nsh_b": pytest.approx(0.35), "overall": pytest.approx(0.48)}


@pytest.mark.slow
def test_the_exact_wheel_and_an_exact_oracle_each_beat_the_wheel_as_it_reads_and_the_ideal_reader_is_unbiased(
        oracle, tmp_path, capsys):
    from gpr_eval.config import EvalConfig
    from gpr_eval.pipeline import PipelineConfig
    from gpr_sim import SimConfig, simulate_to

    folders = [simulate_to(tmp_path, SimConfig(site="nsh_b", seed=7, duration_s=40.0))]
    prepared = oracle._prepared(folders, tmp_path / "cache.pkl")
    assert "preparing" in capsys.readouterr().err
    assert [p.name for p in oracle._prepared(folders, tmp_path / "cache.pkl")] == [folders[0].name]
    assert "preparing" not in capsys.readouterr().err  # the second time from the cache
    base = PipelineConfig()
    raw = oracle._run(prepared, base, "imu_we")["weighted_ate_m"]
    exact_wheel = [oracle._wheel_corrected(p, "exact") for p in prepared]
    exact = oracle._run(exact_wheel, oracle._reference_config(base, "exact"), "imu_we")["weighted_ate_m"]
    ev = EvalConfig(gpr_source="oracle", oracle_bias=0.0, oracle_noise_m=0.0)
    gpr = oracle._run(prepared, PipelineConfig(eval=ev), "continuous")["weighted_ate_m"]
    assert set(raw) == {"nsh_b", "overall"} and raw["nsh_b"] == raw["overall"]
    assert exact["overall"] < 0.9 * raw["overall"]  # the wheel as read has its scale calibrated against the IMU
    assert gpr["overall"] < raw["overall"]
    reading = oracle._ideal_reading(prepared)  # the best reader of a pair: unbiased where it reads
    assert 0.3 < reading["read_share"] <= 1.0 and reading["abs_scale_bias_pct_mean"] < 2.0
    assert 0.1 < reading["rmse_cm_median"] < 10.0


@pytest.mark.slow
def test_the_slip_reference_drops_the_wheel_readings_inside_each_slip_span_and_keeps_the_rest(oracle, tmp_path):
    from gpr_sim import SimConfig, simulate_to
    from gpr_sim.truth import load_truth

    folder = simulate_to(tmp_path, SimConfig(site="nsh_h", seed=3, duration_s=60.0, wheel_slips_per_min=4.0))
    (prepared,) = oracle._prepared([folder], tmp_path / "cache.pkl")
    spans = np.asarray(load_truth(folder).wheel_slip_spans_ns).reshape(-1, 2)
    assert len(spans) > 0
    got = oracle._wheel_corrected(prepared, "slips").streams
    t, kept = prepared.streams.wheel_t_ns, np.isin(prepared.streams.wheel_t_ns, got.wheel_t_ns)
    inside = np.any((t[:, None] >= spans[:, 0]) & (t[:, None] <= spans[:, 1]), axis=1)
    assert inside.any() and not kept[inside].any() and kept[~inside].all()
    assert np.array_equal(got.wheel_v_mps, prepared.streams.wheel_v_mps[~inside])
    assert got.wheel_var_m2ps2.size == got.wheel_t_ns.size
    assert set(oracle.WHEEL_REFERENCES) == {"scale", "slips", "exact"}


@pytest.mark.slow
def test_a_quieter_gyro_keeps_the_true_rate_and_bias_and_scales_only_what_the_recording_adds(oracle, tmp_path):
    from gpr_eval.pipeline import prepare_sequence
    from gpr_sim import SimConfig, simulate_to
    from gpr_sim.truth import load_truth

    folder = simulate_to(tmp_path, SimConfig(site="gates_g", seed=5, duration_s=20.0))
    prepared = prepare_sequence(folder, odometry=False, variants=())
    truth, recorded = load_truth(folder), prepared.streams
    clean = np.stack([np.interp(recorded.imu_t_ns, truth.t_ns, truth.omega_body_radps[:, j]
                                + truth.gyro_bias_radps[:, j]) for j in range(3)], axis=1)
    noise = recorded.gyro_radps - clean
    # the recording is the truth plus the white noise of the generator's gyro (2.28e-3 rad/s/sqrt(Hz) at 200 Hz)
    assert np.std(noise) == pytest.approx(2.28e-3 * np.sqrt(200.0), rel=0.05)
    same = oracle._quieter_gyro(prepared, 1.0).streams
    np.testing.assert_allclose(same.gyro_radps, recorded.gyro_radps, rtol=0, atol=1e-15)
    np.testing.assert_allclose(oracle._quieter_gyro(prepared, 0.0).streams.gyro_radps, clean, rtol=0, atol=1e-15)
    tenth = oracle._quieter_gyro(prepared, 0.1).streams
    np.testing.assert_allclose(tenth.gyro_radps - clean, 0.1 * noise, rtol=0, atol=1e-15)
    assert np.array_equal(tenth.accel_mps2, recorded.accel_mps2) and np.array_equal(tenth.imu_t_ns, recorded.imu_t_ns)
    assert np.array_equal(tenth.wheel_v_mps, recorded.wheel_v_mps)


def test_its_help_names_the_oracle_grid_and_the_graph_variants(run_analysis):
    result = run_analysis("gpr_oracle", "--help")
    assert result.returncode == 0, result.stderr
    for option in ("--biases", "--noises", "--graph NAME:FIELD=VALUE,...", "--split {val,test}", "--data-dir",
                   "--oracle-variance {claimed,calibrated}", "--no-ideal", "--gyro-noise-scale F"):
        assert option in result.stdout
