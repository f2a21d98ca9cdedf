"""The wheel sweep: the wheel regenerated alone, every mode fused per setting, and where intermittent fusion pays."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gpr_eval.pipeline import ModelPaths, PipelineConfig
from gpr_eval.report import sweep_crossing, sweep_markdown
from gpr_eval.sweep import SWEEP_MODES, sweep_job, sweep_table


@pytest.mark.slow
def test_a_sweep_job_fuses_every_mode_at_every_setting(short_sequence: Path, tmp_path):
    from gpr_sim import SimConfig

    bare = ModelPaths(odom=tmp_path / "none.pt", saliency_dir=tmp_path)  # no weights: IMU+WE and the oracle
    rows = sweep_job(short_sequence, SimConfig(site="nsh_h", seed=5, duration_s=40.0), PipelineConfig(), bare,
                     settings=((0.0, 0.0), (0.06, 4.0)))
    assert [(r["radius_error"], r["slips_per_min"]) for r in rows] == [(0.0, 0.0), (0.06, 4.0)]
    for r in rows:
        assert set(r["ate_m"]) == set(SWEEP_MODES)
        assert np.isfinite(r["ate_m"]["imu_we"]) and np.isfinite(r["ate_m"]["oracle_gpr"])
        assert r["ate_m"]["continuous"] is None  # no odometry weights
    assert rows[0]["ate_m"]["imu_we"] != rows[1]["ate_m"]["imu_we"]


def test_the_sweep_table_weighs_the_sequences_and_the_crossing_is_the_first_setting_intermittent_wins():
    def seq(site: str, length: float, ates: list[tuple[float, float]]) -> list[dict]:
        return [{"radius_error": 0.02 * i, "slips_per_min": float(i), "site": site, "length_m": length,
                 "ate_m": {"imu_we": w, "continuous": w, "intermittent": g, "oracle_gpr": 0.2}}
                for i, (w, g) in enumerate(ates)]

    table = sweep_table([seq("a", 100.0, [(0.3, 0.35), (0.4, 0.38), (0.6, 0.40)]),
                         seq("b", 300.0, [(0.3, 0.31), (0.5, 0.45), (0.7, 0.45)])])
    assert [row["slips_per_min"] for row in table] == [0.0, 1.0, 2.0]
    assert table[1]["weighted_ate_m"]["overall"]["imu_we"] == pytest.approx((100 * 0.4 + 300 * 0.5) / 400)
    assert table[0]["weighted_ate_m"]["a"]["intermittent"] == 0.35
    cross = sweep_crossing(table)
    assert cross["radius_error"] == 0.02 and cross["slips_per_min"] == 1.0
    assert cross["worst_ratio"] == pytest.approx((100 * 0.40 + 300 * 0.45) / (100 * 0.6 + 300 * 0.7), abs=1e-4)
    text = sweep_markdown({"sweep": table})
    assert "| 2.0 % | 1 |" in text
    assert "from a 2.0 % radius error and 1 slips per minute on (0.432 against 0.475 m there)" in text
