"""analyses/odom_mirror.py: its help, and the readings against the model's own mirror average."""

from __future__ import annotations

import numpy as np
import torch

from gpr_odom.config import ModelConfig
from gpr_odom.model import GprOdomNet


def test_its_help_names_the_split_the_weights_and_the_gate(run_analysis):
    result = run_analysis("odom_mirror", "--help")
    assert result.returncode == 0, result.stderr
    assert "usage: python analyses/odom_mirror.py" in result.stdout
    for option in ("--split {val,test}", "--weights FILE", "--saliency-weights-dir DIR", "--data-dir DIR"):
        assert option in result.stdout


def test_missing_weights_are_one_line_and_exit_2(run_analysis, tmp_path):
    result = run_analysis("odom_mirror", "--weights", str(tmp_path / "none.pt"))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("odom_mirror: ") and "none.pt" in lines[0], result.stderr


def test_the_mean_reading_is_what_the_mirror_averaging_model_gives_and_the_mirror_reads_the_mirrored_pair(
    load_analysis,
):
    mirror_readings = load_analysis("odom_mirror").mirror_readings
    cfg = ModelConfig(rows=64, window_traces=16, depth_pool=2, channels=(4, 8, 8, 8), fc_hidden=16, dropout=0.0,
                      step_traces=4)
    torch.manual_seed(0)
    model = GprOdomNet(cfg).eval()
    model.set_label_stats(0.3, 0.01)  # every reading well above 0: the clipping does not enter
    block = np.random.default_rng(1).normal(size=(5, cfg.rows, cfg.window_traces + cfg.step_traces))
    prev, curr = block[:, :, : cfg.window_traces].astype(np.float32), block[:, :, cfg.step_traces :].astype(np.float32)
    read = mirror_readings(model, prev, curr, 1)
    with torch.no_grad():
        own = model(torch.from_numpy(prev), torch.from_numpy(curr), torch.ones(5, dtype=torch.long)).numpy()
    assert (read["as recorded"] > 0).all() and (read["mirrored"] > 0).all()
    np.testing.assert_allclose(read["mean"], own, rtol=1e-5)
    back = mirror_readings(model, curr[..., ::-1], prev[..., ::-1], 1)
    np.testing.assert_allclose(back["as recorded"], read["mirrored"], rtol=1e-5)
    assert not np.allclose(read["as recorded"], read["mirrored"])
    # the superposed pair is its own mirror image, and the third view enters the mean of three
    np.testing.assert_allclose(back["superposed"], read["superposed"], rtol=1e-5)
    np.testing.assert_allclose(read["mean of three"], (read["as recorded"] + read["mirrored"] + read["superposed"]) / 3,
                               rtol=1e-6)
