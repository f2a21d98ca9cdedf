"""The benchmark's bookkeeping: latency from the probe's arrivals, delivery from the counters, CPU from /proc."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from gpr_eval.bench import CpuSampler, delivery, latency_ms


def test_latency_is_the_odometry_arrival_minus_the_arrival_of_the_imu_sample_it_is_stamped_with():
    probe = {"imu": [[100, 5_000_000], [200, 6_000_000], [300, 7_000_000]],
             "odometry": [[200, 8_500_000], [300, 7_400_000], [250, 9_000_000]]}  # 250: a timer keyframe
    np.testing.assert_allclose(latency_ms(probe), [2.5, 0.4])


def test_delivery_compares_the_replayers_and_the_publishing_nodes_counts_with_what_each_node_received():
    replay_output = "published     1200 /gpr/trace\npublished    12000 /imu/data\npublished     3000 /wheel/odometry\n"
    diagnostics = {
        "gpr_loc/gpr_preproc": {"received /gpr/trace": "1200", "published /gpr/bscan_pair": "141"},
        "gpr_loc/gpr_fusion": {"received /imu/data": "11990", "received /wheel/odometry": "3000",
                               "received /gpr/velocity": "70"},
        "gpr_loc/gpr_odom": {"received /wheel/odometry": "2990", "received /gpr/bscan_pair": "141",
                             "published /gpr/velocity": "71"},
    }
    got = delivery({"diagnostics": diagnostics}, replay_output)
    assert got["/imu/data -> gpr_fusion"] == {"sent": 12000, "received": 11990, "dropped": 10}
    assert got["/wheel/odometry -> gpr_odom"]["dropped"] == 10
    assert got["/gpr/bscan_pair -> gpr_odom"]["dropped"] == 0
    assert got["/gpr/velocity -> gpr_fusion"] == {"sent": 71, "received": 70, "dropped": 1}
    assert "/gpr/saliency -> gpr_odom" not in got  # no counters: nothing claimed


@pytest.mark.skipif(not os.path.exists("/proc/self/stat"), reason="needs /proc")
def test_the_cpu_sampler_reads_the_pids_from_the_launcher_log_and_measures_a_busy_process(tmp_path):
    log = tmp_path / "launch.log"
    log.write_text(f"[launch] started busy_node (pid {os.getpid()}, log x.log)\n")
    sampler = CpuSampler(log, period_s=0.05)
    sampler.start()
    t0 = time.monotonic_ns()
    while time.monotonic_ns() - t0 < 400_000_000:
        pass  # this process burns CPU
    t1 = time.monotonic_ns()
    sampler.stop()
    assert sampler.pids == {"busy_node": os.getpid()}
    assert sampler.cpu_percent(t0, t1)["busy_node"] > 30.0


def test_each_modes_pipeline_runs_only_the_networks_that_mode_needs_and_the_same_fusion(
        evaluated, short_sequence, random_models):
    from gpr_eval.bench import mode_job
    from gpr_eval.config import MODES
    from gpr_eval.pipeline import PipelineConfig

    config = PipelineConfig()
    config = PipelineConfig(eval=config.eval.replace(references=False, model_based_reader=False))
    stages = {}
    for mode in MODES:
        result = mode_job(short_sequence, config, random_models, mode)
        assert list(result.modes) == [mode]
        assert result.modes[mode].ate.ate_m == pytest.approx(evaluated.modes[mode].ate.ate_m, rel=1e-9)
        stages[mode] = set(result.stage_s)
    assert {"odometry", "saliency", "saliency_ablations", "model_based"}.isdisjoint(stages["imu_we"])
    assert "odometry" in stages["continuous"] and "saliency" not in stages["continuous"]
    assert {"odometry", "saliency"} <= stages["intermittent"]
    assert "saliency_ablations" not in stages["intermittent"]
