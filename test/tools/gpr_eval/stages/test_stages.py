"""Every timing stage on a tiny input: it prints its table, returns figures that agree with each other, and says
whether its targets are met."""

from __future__ import annotations

import pytest

from gpr_eval.stages import STAGES, StageOptions, run_stage


def _run(name: str, **options) -> tuple[dict, str]:
    lines: list[str] = []
    figures = run_stage(name, StageOptions(**options), say=lines.append)
    return figures, "\n".join(lines)


def _check_targets(figures: dict) -> None:
    assert figures["targets"]
    for verdict in figures["targets"].values():
        assert set(verdict) == {"value", "target", "met"}
        assert isinstance(verdict["met"], bool) and verdict["value"] >= 0 and verdict["target"] > 0


def test_an_unknown_stage_is_refused_with_the_known_ones():
    with pytest.raises(KeyError, match="preproc, saliency"):
        run_stage("teleport", StageOptions())


def test_options_not_given_leave_each_stage_its_own_repeats():
    assert StageOptions().repeats_or(7) == 7
    assert StageOptions(repeats=2).repeats_or(7) == 2


def test_preproc_times_both_configs_per_trace_and_in_batch():
    figures, text = _run("preproc", duration_s=6.0, repeats=1)
    assert figures["traces"] == 120
    assert set(figures["configs"]) == {"defaults", "background_51_resample_128"}
    for fig in figures["configs"].values():
        push = fig["streaming_push"]
        assert (push["per"], push["repeats"], push["calls"]) == ("trace", 1, 120)
        assert fig["streaming_traces_per_s"] == pytest.approx(120 / push["wall_total_s"])
        assert fig["pairs"] > 0 and fig["batch_make_pairs"]["calls"] == 1
    assert "[defaults] W=64" in text and "streaming push" in text
    _check_targets(figures)


def test_saliency_times_every_variant_per_pair():
    figures, text = _run("saliency", pairs=3, repeats=1)
    assert set(figures["variants"]) == {"hvs", "hv", "hs", "vs"}
    for variant, fig in figures["variants"].items():
        assert fig["decide"]["calls"] == 3 and fig["parameters"] > 0
        assert figures["targets"][f"{variant}_mean_ms"]["value"] == fig["decide"]["wall_ms"]["mean"]
    assert "HVS decide" in text
    _check_targets(figures)


def test_odom_times_one_pair_a_batch_and_a_training_step():
    figures, text = _run("odom", pairs=3, repeats=1, train_threads=(1,))
    assert figures["single"]["calls"] == 3 and figures["batched"]["items"] == 3
    assert set(figures["training_step"]) == {"1"}
    assert figures["targets"]["single_p50_ms"]["value"] == figures["single"]["wall_ms"]["p50"]
    assert "training step, 1 thread(s)" in text
    _check_targets(figures)


def test_fusion_times_every_update_with_the_given_fields_set():
    figures, text = _run("fusion", minutes=0.2, repeats=1, fusion_set=("smoother_lag_s=9",), no_gpr=True)
    assert figures["use_gpr"] is False and figures["set"] == ["smoother_lag_s=9"]
    assert figures["updates"] == figures["update"]["calls"] > 50  # 12 s of IMU at 200 Hz, a keyframe per 20
    assert figures["context"]["gpr_used"] == 0 and figures["context"]["resets"] == 0
    assert "use_gpr=False, smoother_lag_s=9" in text
    _check_targets(figures)


def test_a_paced_fusion_run_takes_its_data_time_on_the_wall_clock_and_gives_the_same_estimates():
    from gpr_eval.stages.fusion import fusion_config, generate, run_once

    data = generate(0.05, 0)  # 3 s
    config = fusion_config([], use_gpr=True)
    fast, paced = run_once(data, config), run_once(data, config, paced=True)
    assert paced["run_wall_s"] >= 3.0 - 0.01 > fast["run_wall_s"]
    assert len(paced["wall_ms"]) == len(fast["wall_ms"]) > 10
    assert paced["final_error_m"] == fast["final_error_m"]


def test_fusion_reads_field_values_as_yaml_and_names_set_in_its_errors():
    from gpr_common.errors import ConfigError
    from gpr_eval.stages.fusion import fusion_config

    cfg = fusion_config(["factorization=CHOLESKY", "relinearize=true", "smoother_lag_s=6"], use_gpr=True)
    assert (cfg.factorization, cfg.relinearize, cfg.smoother_lag_s, cfg.use_gpr) == ("CHOLESKY", True, 6.0, True)
    with pytest.raises(ConfigError, match="--set"):
        fusion_config(["no_such_field=1"], use_gpr=True)
    with pytest.raises(ConfigError, match="expected FIELD=VALUE"):
        fusion_config(["smoother_lag_s"], use_gpr=True)


def test_batch_times_gtsams_iteration_and_the_loops_solve_reaching_the_same_error():
    figures, text = _run("batch", duration_s=10.0)
    assert figures["keyframes"] > 10 and figures["factors"] > figures["keyframes"]
    errors = figures["graph_error"]
    assert errors["ours"] <= errors["online"]
    assert figures["ours_iteration_s"] == pytest.approx(figures["ours_s"] / figures["ours_iterations"])
    assert "graph error" in text


def test_bag_convert_counts_every_message_over_the_median_conversion():
    figures, text = _run("bag_convert", duration_s=5.0, repeats=1)
    assert figures["messages"] == sum(figures["messages_by_topic"].values()) > 1000
    assert figures["messages_per_s"] == pytest.approx(figures["messages"] / figures["convert"]["wall_total_s"])
    assert "messages/s" in text
    _check_targets(figures)


def test_simulate_times_every_site_and_its_real_time_factor():
    figures, text = _run("simulate", duration_s=5.0, repeats=1)
    assert set(figures["sites"]) == {"gates_g", "nsh_b", "nsh_h"}
    for fig in figures["sites"].values():
        assert fig["total_s"] == pytest.approx(fig["simulate"]["wall_total_s"] + fig["write"]["wall_total_s"])
        assert fig["real_time_factor"] == pytest.approx(5.0 / fig["total_s"])
    assert "whole_benchmark" not in figures
    _check_targets(figures)


def test_every_stage_has_a_module_with_its_default_repeats():
    import importlib

    for name in STAGES:
        module = importlib.import_module(f"gpr_eval.stages.{name}")
        assert module.DEFAULT_REPEATS >= 1 and callable(module.run)


def test_the_flatness_check_compares_the_p99_of_the_first_and_the_last_five_minutes():
    import numpy as np

    from gpr_eval.stages.fusion import window_p99_ms

    t_s = np.arange(0.0, 900.0, 0.1)  # a 15-minute run at 10 Hz
    times_ms = np.where(t_s > 600.0, 2.0, 1.0)[None, :]  # the last 5 minutes twice as slow
    assert window_p99_ms(times_ms, t_s) == (1.0, 2.0)
    assert window_p99_ms(times_ms, t_s[:5000]) is None  # 500 s: shorter than two windows
