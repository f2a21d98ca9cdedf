"""The training split, a short training run, and `gpr-loc train odom` end to end."""

from __future__ import annotations

import json
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from gpr_common.errors import ConfigError
from gpr_odom.config import SITES, ModelConfig
from gpr_training.errors import DatasetError
from gpr_training.odom.config import TrainConfig
from gpr_training.odom.dataset import pairs_from_sequence
from gpr_training.odom.train import (
    ROW_NOISE_FLOOR,
    SpeedWeights,
    assemble,
    beta_nll,
    huber,
    pair_batch,
    row_noise,
    row_weights,
    sample_pairs,
    superpose_mirror,
    train_odomnet,
    weighted_rmse,
)


@pytest.fixture
def two_runs(make_run):
    a, _ = make_run(duration_s=16.0, speed_mps=0.4, seed=1, site="nsh_h")
    b, _ = make_run(duration_s=16.0, speed_mps=0.7, seed=2, site="gates_g")
    return [pairs_from_sequence(a), pairs_from_sequence(b)]


def test_the_last_part_of_each_sequence_is_validation_with_a_guard_of_one_window_before_it(two_runs):
    ts = assemble(two_runs, sites=SITES, val_fraction=0.25, window_traces=64, pair_step_traces=8)
    for n, sp in enumerate(two_runs):
        mine = ts.sequence == n
        n_val = int(round(0.25 * len(sp)))
        valid = sp.labels.valid
        assert ts.is_val[mine].sum() == valid[len(sp) - n_val :].sum()
        assert (~ts.is_val[mine]).sum() == valid[: len(sp) - n_val - 8].sum()
        assert (ts.site[mine] == SITES.index(sp.site)).all()
    np.testing.assert_allclose(ts.target_m, np.abs(ts.label_m))
    assert ts.windows.shape[0] == sum(sp.windows.shape[0] for sp in two_runs)
    assert ts.names == tuple(sp.name for sp in two_runs)


def test_whole_held_out_sequences_are_validation_and_the_others_lose_their_tails(two_runs):
    ts = assemble(two_runs, sites=SITES, val_fraction=0.25, window_traces=64, pair_step_traces=8,
                  val_sequences={two_runs[1].name})
    held, kept = two_runs[1], two_runs[0]
    assert ts.is_val[ts.sequence == 1].all() and ts.is_val.sum() == held.labels.valid.sum()
    n_val = int(round(0.25 * len(kept)))
    assert not ts.is_val[ts.sequence == 0].any()
    assert (ts.sequence == 0).sum() == kept.labels.valid[: len(kept) - n_val - 8].sum()


def test_a_set_of_validation_sequences_only_is_refused_unless_asked_for_and_then_holds_every_labelled_pair(two_runs):
    names = {sp.name for sp in two_runs}
    with pytest.raises(DatasetError, match="too few labelled pairs to split"):
        assemble(two_runs, sites=SITES, val_fraction=0.25, window_traces=64, pair_step_traces=8, val_sequences=names)
    ts = assemble(two_runs, sites=SITES, val_fraction=0.25, window_traces=64, pair_step_traces=8, val_sequences=names,
                  validation_only=True)
    assert ts.is_val.all() and len(ts) == sum(int(sp.labels.valid.sum()) for sp in two_runs)


def test_stream_pairs_come_from_training_sequences_before_their_tails_with_labels_scaled_by_the_factor(make_run):
    a, _ = make_run(duration_s=16.0, speed_mps=0.4, seed=1, site="nsh_h")
    b, _ = make_run(duration_s=16.0, speed_mps=0.7, seed=2, site="gates_g")
    runs = [pairs_from_sequence(a), pairs_from_sequence(b)]
    ts = assemble(runs, sites=SITES, val_fraction=0.25, window_traces=64, pair_step_traces=8,
                  val_sequences={runs[1].name})
    assert ts.spans.shape == (1, 5) and ts.spans[0, 0] == 0 and ts.spans[0, 4] == SITES.index("nsh_h")
    first_tail = len(runs[0]) - int(round(0.25 * len(runs[0])))
    assert ts.spans[0, 3] <= 8 * first_tail - ts.streams[0].radius  # the tail's first window starts there
    rng = np.random.default_rng(0)
    prev, curr, target, site = sample_pairs(ts, 40, rng, window_traces=64, step_traces=8, factor_range=(0.5, 2.0))
    assert prev.shape == curr.shape == (40, 201, 64) and (site == SITES.index("nsh_h")).all()
    np.testing.assert_allclose(np.sqrt(np.mean(prev.astype(np.float64) ** 2, axis=(1, 2))), 1.0, rtol=1e-4)
    # 0.4 m/s at 20 traces/s: 0.16 m between the windows at factor 1, factor times that otherwise
    factor = target / 0.16
    assert factor.min() >= 0.5 - 1e-2 and factor.max() <= 2.0 + 1e-2 and factor.std() > 0.2


def test_stream_pairs_sample_every_sequence_alike_not_the_first_ones_in_the_set(make_run):
    runs = [pairs_from_sequence(make_run(duration_s=16.0, speed_mps=0.5, seed=i, site=site)[0])
            for i, site in enumerate(("gates_g", "nsh_b", "nsh_h"), start=1)]
    ts = assemble(runs, sites=SITES, val_fraction=0.25, window_traces=64, pair_step_traces=8)
    length = ts.spans[:, 3] - ts.spans[:, 2]
    _, _, _, site = sample_pairs(ts, 120, np.random.default_rng(0), window_traces=64, step_traces=8)
    counts = np.bincount(site, minlength=3)
    expected = 120 * length / length.sum()  # one span per sequence, spans drawn by length
    assert np.all(np.abs(counts - expected) < 3 * np.sqrt(expected)), (counts, expected)


def test_a_sequence_of_a_site_the_model_does_not_know_is_refused(two_runs):
    with pytest.raises(DatasetError, match="is not one of the model's sites"):
        assemble(two_runs, sites=("nsh_b",), val_fraction=0.2, window_traces=64, pair_step_traces=8)


@pytest.mark.slow
def test_a_short_run_logs_every_epoch_keeps_the_best_and_fits_the_variance_per_site(two_runs, tmp_path):
    ts = assemble(two_runs, sites=SITES, val_fraction=0.25, window_traces=64, pair_step_traces=8)
    log = tmp_path / "log.jsonl"
    result = train_odomnet(ts, train_cfg=TrainConfig(epochs=2, batch_size=16, patience=5, pairs_per_epoch=64),
                           progress=False, log_path=log)
    rows = [json.loads(line) for line in log.read_text().splitlines()]
    assert [r["epoch"] for r in rows] == [1, 2] == [h["epoch"] for h in result.history]
    best = min(rows, key=lambda r: r["val_rmse_m"])
    assert result.metrics["best_epoch"] == best["epoch"]
    assert result.metrics["val_rmse_before_calibration_m"] == pytest.approx(best["val_rmse_m"], rel=1e-5)
    assert set(result.variance_model) == {"", "nsh_h", "gates_g"}
    assert not result.model.training
    val = np.flatnonzero(ts.is_val)
    moving = ts.target_m[val] >= TrainConfig().calibrate_min_m
    for s in np.unique(ts.site[val]):  # the calibrated scale: each site's moving estimates add up to the truth
        sel = (ts.site[val] == s) & moving
        assert result.val_pred_m[sel].sum() == pytest.approx(ts.target_m[val][sel].sum(), rel=1e-4)


def test_the_site_scale_is_set_on_the_moving_pairs_so_a_standing_pairs_prior_does_not_pull_it_low():
    from gpr_odom.model import GprOdomNet
    from gpr_training.odom.train import _calibrate_scale

    model = GprOdomNet()
    true = np.array([0.0, 0.0, 0.2, 0.3, 0.0, 0.2, 0.4])
    site = np.array([0, 0, 0, 0, 1, 1, 1])
    pred = np.array([0.15, 0.15, 0.18, 0.27, 0.1, 0.22, 0.44])  # site 0 moving 10 % short, site 1 10 % long
    ts = SimpleNamespace(target_m=true, site=site, sites=("gates_g", "nsh_b", "nsh_h"))
    idx = np.arange(true.size)
    got, blind = _calibrate_scale(model, ts, idx, pred, pred.copy(), min_m=0.05)
    assert got[2:4] == pytest.approx(true[2:4]) and got[5:] == pytest.approx(true[5:])
    assert got[:2] == pytest.approx(pred[:2] / 0.9)  # a standing pair is rescaled with its site
    assert torch.exp(model.site_log_scale[:2].detach()).tolist() == pytest.approx([1 / 0.9, 1 / 1.1])
    blind_scale = float(torch.exp(model.site_log_scale[3].detach()))  # the unknown site: every site's moving pairs
    assert blind_scale == pytest.approx(true[true > 0].sum() / pred[true > 0].sum())
    every, _ = _calibrate_scale(GprOdomNet(), ts, idx, pred, pred.copy(), min_m=0.0)
    assert every[:4].sum() == pytest.approx(true[:4].sum())  # counted in, the standing pairs' 0.3 m ...
    assert every[2:4].sum() < 0.8 * true[2:4].sum()  # ... set the moving pairs' scale far too low


@pytest.mark.slow
def test_gpr_loc_train_odom_writes_loadable_weights_a_manifest_and_a_log_with_the_model_fields_it_was_given(
        make_run, tmp_path):
    from bag_convert.csv_io import write_sequence
    from gpr_odom.inference import OdomEstimator

    for seed, site in ((1, "nsh_b"), (2, "nsh_h")):
        seq, _ = make_run(duration_s=14.0, seed=seed, site=site)
        write_sequence(seq, tmp_path / "data")
    out = tmp_path / "w" / "odom.pt"
    result = subprocess.run(
        [sys.executable, "-m", "gpr_loc.cli", "train", "odom", "--data", str(tmp_path / "data"),
         "--out", str(out), "--epochs", "1", "--pairs-per-epoch", "64", "--no-progress", "--model-set", "depth_pool=2",
         "channels=[8, 8, 16, 16]", "--speed-balance", "1"], capture_output=True,
        text=True, timeout=300,
    )
    assert result.returncode == 0, result.stderr
    assert f"wrote {out}" in result.stdout
    assert "training distances: mean" in result.stdout and "--speed-balance 1: loss weights" in result.stdout
    manifest = json.loads(out.with_suffix(".json").read_text())
    assert manifest["train_config"]["speed_balance"] == 1.0
    assert manifest["data"]["source"] == "folders" and len(manifest["data"]["sequences"]) == 2
    assert manifest["train_config"]["epochs"] == 1 and manifest["metrics"]["epochs_run"] == 1
    assert len(out.with_suffix(".log.jsonl").read_text().splitlines()) == 1
    assert manifest["model_config"]["depth_pool"] == 2 and manifest["model_config"]["channels"] == [8, 8, 16, 16]
    est = OdomEstimator.from_file(out, site="nsh_b")
    assert est.model.cfg.depth_pool == 2
    assert np.isfinite(est.estimate(np.ones((201, 64)), np.ones((201, 64))).dist_m)


def test_a_bad_model_field_is_one_line_naming_model_set_and_exit_2(tmp_path):
    result = subprocess.run([sys.executable, "-m", "gpr_loc.cli", "train", "odom", "--model-set", "no_such=1",
                             "--out", str(tmp_path / "x.pt")], capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and "--model-set: unknown parameter(s) no_such" in result.stderr
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_gpr_loc_train_with_an_unknown_site_is_one_line_and_exit_2(tmp_path):
    result = subprocess.run([sys.executable, "-m", "gpr_loc.cli", "train", "odom", "--sites", "mars",
                             "--out", str(tmp_path / "x.pt")], capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and "--sites: unknown mars" in result.stderr
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_superposition_gives_the_windows_of_the_block_plus_its_mirror_image_with_the_same_centre_interval():
    import torch

    k, w = 8, 64
    block = torch.randn(3, 201, k + w)
    prev, curr = superpose_mirror(block[..., :w], block[..., k:])
    both = block + block.flip(-1)
    torch.testing.assert_close(prev, both[..., :w])
    torch.testing.assert_close(curr, both[..., k:])
    # window centres (w - 1) / 2 and k + (w - 1) / 2 mirror onto each other: the same interval, the same label
    centres = np.array([(w - 1) / 2, k + (w - 1) / 2])
    np.testing.assert_array_equal(np.sort((k + w - 1) - centres), centres)


def test_row_noise_finds_each_rows_white_noise_level_under_an_echo_that_changes_smoothly_along_the_track():
    rng = np.random.default_rng(0)
    sigma = np.linspace(0.5, 20.0, 12)
    t = np.arange(4000)[:, None]
    echo = 50.0 * np.sin(2 * np.pi * t / 400.0) * np.ones((1, 12))  # slow along the track: no second difference
    traces = (echo + rng.normal(0.0, 1.0, (4000, 12)) * sigma).astype(np.float16)
    np.testing.assert_allclose(row_noise(traces), sigma, rtol=0.05)


def test_row_weights_are_each_sites_inverse_noise_profile_with_mean_one_and_at_most_five_times_a_typical_row(
        two_runs):
    ts = assemble(two_runs, sites=SITES, val_fraction=0.25, window_traces=64, pair_step_traces=8)
    train = np.flatnonzero(~ts.is_val)
    w = row_weights(ts, train, ts.windows.shape[1])
    assert w.shape == (len(SITES) + 1, ts.windows.shape[1]) and w.dtype == np.float32
    np.testing.assert_allclose(w.mean(axis=1), 1.0, rtol=1e-5)
    for s in range(len(SITES) + 1):
        assert w[s].max() <= np.median(w[s]) / ROW_NOISE_FLOOR * 1.001
    for s, stream in ((SITES.index("nsh_h"), ts.streams[0]), (SITES.index("gates_g"), ts.streams[1])):
        noise = np.maximum(row_noise(stream.traces) / np.median(row_noise(stream.traces)), ROW_NOISE_FLOOR)
        np.testing.assert_allclose(w[s] * noise, np.mean(1.0 / noise) ** -1, rtol=1e-4)
    assert np.all(w[SITES.index("nsh_b")] == 1.0)  # no nsh_b sequence: that site keeps flat weights


def test_beta_nll_is_the_gaussian_nll_at_beta_0_and_its_variance_optimum_is_the_squared_error():
    err = torch.tensor([0.03, -0.1])
    scale = torch.tensor(0.1)
    log_var = torch.log(torch.tensor([0.02, 0.05]) ** 2)
    want = torch.mean(0.5 * (log_var - 2 * torch.log(scale) + err**2 / log_var.exp()))
    assert float(beta_nll(err, log_var, scale, 0.0)) == pytest.approx(float(want), rel=1e-6)
    lv = torch.zeros(2, requires_grad=True)
    opt = torch.optim.SGD([lv], lr=0.5)
    for _ in range(300):
        opt.zero_grad()
        beta_nll(err, lv, scale, 0.5).backward()
        opt.step()
    assert torch.allclose(lv.detach().exp(), err**2, rtol=1e-3)


def test_the_huber_loss_is_quadratic_within_delta_linear_beyond_and_its_best_constant_is_near_the_median():
    err = torch.tensor([0.005, -0.03])
    assert float(huber(err, 0.01)) == pytest.approx(0.5 * (0.5 * 0.005**2 / 0.01 + 0.03 - 0.005), rel=1e-6)
    # A reading right on 7 of 10 pairs and the prior's 0 on 3: the mean is 0.7 of the way, the median all of it.
    target = torch.tensor([0.1] * 7 + [0.0] * 3)
    c = torch.zeros(1, requires_grad=True)
    opt = torch.optim.SGD([c], lr=0.002)
    for _ in range(2000):
        opt.zero_grad()
        huber(c - target, 0.01).backward()
        opt.step()
    assert float(c.detach()) == pytest.approx(0.1, abs=0.01) and float(target.mean()) == pytest.approx(0.07)


def test_speed_weights_at_alpha_1_give_every_bin_of_distance_the_same_total_weight_with_mean_one():
    # 800 standing pairs, 100 slow ones, 400 common ones in two bins: the slow bin's pairs weigh 8 times a
    # standing pair's, and within the cap every occupied bin then adds up to the same total.
    target = np.concatenate([np.zeros(800), np.full(100, 0.05), np.full(200, 0.21), np.full(200, 0.31)])
    sw = SpeedWeights.fit(target, alpha=1.0, bin_m=0.02, max_weight=10.0)
    w = sw(target)
    assert w.mean() == pytest.approx(1.0, rel=1e-6)
    totals = [w[target == d].sum() for d in (0.0, 0.05, 0.21, 0.31)]
    assert totals == pytest.approx([totals[0]] * 4, rel=1e-6)
    assert sw(np.array([5.0]))[0] == pytest.approx(10.0 * w.min())  # beyond the last bin: the cap
    capped = SpeedWeights.fit(target, alpha=1.0, bin_m=0.02, max_weight=2.0)(target)
    assert capped[target == 0.05][0] / capped[target == 0.0][0] == pytest.approx(2.0)
    assert np.allclose(SpeedWeights.fit(target, alpha=0.0, bin_m=0.02, max_weight=10.0)(target), 1.0)


def test_weighted_losses_are_the_plain_ones_at_unit_weight_and_weigh_each_pair_by_its_weight():
    err = torch.tensor([0.02, -0.04, 0.005])
    ones = torch.ones(3)
    assert float(weighted_rmse(err, ones)) == pytest.approx(float(torch.sqrt(torch.mean(err**2))), rel=1e-5)
    assert float(huber(err, 0.01, ones)) == pytest.approx(float(huber(err, 0.01)), rel=1e-6)
    assert float(weighted_rmse(err, torch.tensor([0.0, 3.0, 0.0]))) == pytest.approx(0.04, rel=1e-5)


def test_a_beta_nll_run_trains_a_variance_head_and_is_refused_without_one(two_runs):
    ts = assemble(two_runs, sites=SITES, val_fraction=0.25, window_traces=64, pair_step_traces=8)
    cfg = TrainConfig(epochs=1, batch_size=16, pairs_per_epoch=32, loss="beta_nll")
    with pytest.raises(ConfigError, match="variance_head"):
        train_odomnet(ts, train_cfg=cfg, progress=False)
    result = train_odomnet(ts, model_cfg=ModelConfig(variance_head=True), train_cfg=cfg, progress=False)
    prev, curr = pair_batch(ts, np.arange(4), torch.device("cpu"))
    with torch.no_grad():
        dist, log_var = result.model.forward_with_log_var(prev, curr, torch.from_numpy(ts.site[:4]))
    assert dist.shape == log_var.shape == (4,) and torch.isfinite(log_var).all()
    assert torch.equal(dist, result.model(prev, curr, torch.from_numpy(ts.site[:4])))
