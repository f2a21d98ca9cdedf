"""Label sources, the labelled set and its split, a short training run, the decision threshold."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
import torch

from gpr_odom.config import ModelConfig as OdomModelConfig
from gpr_odom.inference import OdomEstimator
from gpr_odom.model import GprOdomNet
from gpr_odom.velocity import VarianceModel
from gpr_odom.weights import save_weights as save_odom_weights
from gpr_saliency.config import HvsModelConfig
from gpr_training.errors import LabelError
from gpr_training.odom.dataset import PairLabels, SequencePairs
from gpr_training.odom.train import assemble
from gpr_training.saliency.config import SaliencyLabelConfig, SaliencyTrainConfig
from gpr_training.saliency.train import (
    PairEstimates,
    build_set,
    choose_threshold,
    held_out_estimates,
    odom_validation_mask,
    roc_auc,
    train_hvsnet,
    weighted_bce,
)

ROWS, COLS = 32, 16


def ricker(t: np.ndarray, f: float = 0.1) -> np.ndarray:
    a = (np.pi * f * t) ** 2
    return (1.0 - 2.0 * a) * np.exp(-a)


def sequence_pairs(
    name: str, site: str, n: int, *, seed: int, structured: np.ndarray | None = None
) -> SequencePairs:
    """n consecutive pairs of ROWS x COLS windows (pair i = windows i and i + 1); all labelled 0.2 m."""
    rng = np.random.default_rng(seed)
    structured = np.ones(n + 1, bool) if structured is None else structured
    r = np.arange(ROWS, dtype=np.float64)[:, None]
    c = np.arange(COLS, dtype=np.float64)[None, :]
    windows = []
    for i in range(n + 1):
        img = np.repeat(3.0 * ricker(r - 3.0), COLS, axis=1) + rng.normal(0, 0.3, (ROWS, COLS))
        if structured[i]:
            img += 2.0 * ricker(r - np.sqrt(20.0**2 + (2.0 * (c - rng.uniform(0, COLS))) ** 2))
        windows.append(img / np.sqrt(np.mean(img**2)))
    t = 1_700_000_000 * 10**9 + np.arange(n + 1) * 400_000_000
    return SequencePairs(
        name=name,
        site=site,
        windows=np.asarray(windows, np.float16),
        prev_idx=np.arange(n),
        curr_idx=np.arange(1, n + 1),
        pair_index=np.arange(n),
        t_prev_ns=t[:-1],
        t_curr_ns=t[1:],
        labels=PairLabels(dist_m=np.full(n, 0.2), wheel_m=np.full(n, 0.21), valid=np.ones(n, bool)),
    )


def test_the_held_out_part_is_the_split_the_odometry_training_uses():
    sp = sequence_pairs("1-a", "nsh_b", 41, seed=0)
    for fraction in (0.1, 0.15, 0.25):
        ts = assemble([sp], sites=("nsh_b",), val_fraction=fraction, window_traces=64, pair_step_traces=8)
        mask = odom_validation_mask(len(sp), val_fraction=fraction)
        assert ts.is_val.sum() == mask.sum()
        assert (mask[ts.prev_idx[ts.is_val]]).all()


def test_held_out_estimates_use_the_validation_part_of_trained_sequences_and_all_of_unseen_ones(tmp_path):
    cfg = OdomModelConfig(
        rows=ROWS, window_traces=COLS, depth_pool=2, channels=(4, 4, 4), fc_hidden=8, dropout=0.0
    )
    torch.manual_seed(0)
    model = GprOdomNet(cfg)
    path = tmp_path / "odom.pt"
    save_odom_weights(
        path,
        model,
        {
            "variance_model": {"": [1e-4, 0.1]},
            "git_commit": "test",
            "data": {"sequences": ["1-a"]},
            "train_config": {"val_fraction": 0.25},
        },
    )
    seen, unseen = sequence_pairs("1-a", "nsh_b", 20, seed=1), sequence_pairs("2-a", "nsh_b", 10, seed=2)
    est, source = held_out_estimates([seen, unseen], path)
    assert [e.factors for e in est] == [(1.0,), (1.0,)]
    assert np.isnan(est[0].est_m[0, :15]).all() and np.isfinite(est[0].est_m[0, 15:]).all()
    assert np.isfinite(est[1].est_m).all()
    want, _ = OdomEstimator(model, VarianceModel(1e-4, 0.1), site="nsh_b").estimate_batch(
        unseen.windows[unseen.prev_idx].astype(np.float32), unseen.windows[unseen.curr_idx].astype(np.float32)
    )
    np.testing.assert_allclose(est[1].est_m[0], want, rtol=1e-5)
    np.testing.assert_allclose(est[1].true_m[0], 0.2)
    assert source["kind"] == "held_out" and source["odom_val_fraction"] == 0.25


def labelled_pairs() -> list[SequencePairs]:
    out = []
    for k, (site, seed) in enumerate(itertools.product(("gates_g", "nsh_h"), (1, 2))):
        structured = np.arange(41) % 4 < 2
        out.append(sequence_pairs(f"{seed}-{site}", site, 40, seed=10 * k + seed, structured=structured))
    return out


def recorded(est_m: np.ndarray, sp: SequencePairs) -> PairEstimates:
    """Estimates (N,) of the pairs as recorded only."""
    return PairEstimates(factors=(1.0,), est_m=est_m[None, :], true_m=np.abs(sp.labels.dist_m)[None, :])


def estimates_from_structure(pairs: list[SequencePairs]) -> list[PairEstimates]:
    """An 'odometry model' right to 1 cm on pairs whose windows show a hyperbola, 10 cm off otherwise."""
    est = []
    for sp in pairs:
        structured = np.arange(len(sp) + 1) % 4 < 2
        good = structured[sp.prev_idx] & structured[sp.curr_idx]
        est.append(recorded(np.where(good, 0.21, 0.30), sp))
    return est


def test_the_labelled_set_applies_the_rule_and_splits_by_sequence():
    pairs = labelled_pairs()
    data = build_set(pairs, estimates_from_structure(pairs), label_cfg=SaliencyLabelConfig(max_error_m=0.02))
    assert len(data) == 160 and data.sites == ("gates_g", "nsh_h")
    assert {data.names[i] for i in np.unique(data.sequence[data.is_val])} == {"2-gates_g", "2-nsh_h"}
    np.testing.assert_allclose(np.abs(data.error_m[data.salient]), 0.01, atol=1e-9)
    assert data.salient.mean() == pytest.approx(0.25)
    balance = data.balance()
    assert balance["val"]["overall"]["n_pairs"] == 80 and balance["train"]["gates_g"]["n_salient"] == 10


def test_a_set_without_both_classes_is_refused():
    pairs = labelled_pairs()
    with pytest.raises(LabelError, match="need both classes"):
        build_set(pairs, [recorded(np.full(len(sp), 0.2), sp) for sp in pairs], label_cfg=SaliencyLabelConfig())


def test_with_speed_factors_a_pair_is_salient_only_when_it_is_read_at_every_factor():
    pairs = labelled_pairs()
    est = []
    for sp, e in zip(pairs, estimates_from_structure(pairs), strict=True):
        prior = np.full(len(sp), 0.21)  # a reader of its prior at 1.25x: 5.5 cm off, beyond 1.25 x 2 cm
        reader = np.where(e.est_m[0] == 0.21, 0.25, 0.30)
        half = np.arange(len(sp)) < len(sp) // 2
        est.append(PairEstimates(
            factors=(1.0, 1.25),
            est_m=np.stack([e.est_m[0], np.where(half, prior, reader)]),
            true_m=np.stack([e.true_m[0], 1.25 * e.true_m[0]]),
        ))
    cfg = SaliencyLabelConfig(max_error_m=0.02, speed_factors=(1.25,))
    data = build_set(pairs, est, label_cfg=cfg)
    half = np.concatenate([np.arange(len(sp)) < len(sp) // 2 for sp in pairs])
    was = np.concatenate([e.est_m[0] == 0.21 for e in estimates_from_structure(pairs)])
    assert data.salient.tolist() == (was & ~half).tolist()
    np.testing.assert_allclose(data.error_m, np.where(was, 0.01, 0.10), atol=1e-9)  # the error as recorded
    with pytest.raises(LabelError, match=r"speed factors \[1.0\], the labels need \[1.0, 1.25\]"):
        build_set(pairs, estimates_from_structure(pairs), label_cfg=cfg)


def test_a_short_run_logs_every_epoch_keeps_the_best_and_is_reproducible(tmp_path):
    small_cfg = HvsModelConfig(rows=ROWS, window_traces=COLS, depth_pool=2, trace_pool=1, kernel=3,
                               branch_channels=(4, 4), fusion_channels=8, fc_hidden=8, dropout=0.0)
    pairs = labelled_pairs()
    data = build_set(pairs, estimates_from_structure(pairs), label_cfg=SaliencyLabelConfig(max_error_m=0.02))
    tcfg = SaliencyTrainConfig(epochs=3, batch_size=16, lr=1e-2, patience=10, num_threads=1)
    log = tmp_path / "log.jsonl"
    a = train_hvsnet(data, model_cfg=small_cfg, train_cfg=tcfg, progress=False, log_path=log)
    b = train_hvsnet(data, model_cfg=small_cfg, train_cfg=tcfg, progress=False)
    rows = [json.loads(line) for line in log.read_text().splitlines()]
    assert [r["epoch"] for r in rows] == [1, 2, 3]
    best = min(rows, key=lambda r: r["val_loss"])
    assert a.metrics["best_epoch"] == best["epoch"]
    assert a.metrics["val_loss"] == pytest.approx(best["val_loss"], rel=1e-4)
    assert a.metrics["pos_weight"] == pytest.approx(3.0)
    assert a.val_scores.shape == (80,) and not a.model.training
    for k, v in a.model.state_dict().items():
        torch.testing.assert_close(v, b.model.state_dict()[k])


def test_each_epoch_trains_on_pairs_per_epoch_pairs_drawn_afresh_or_on_all_of_them():
    small_cfg = HvsModelConfig(rows=ROWS, window_traces=COLS, depth_pool=2, trace_pool=1, kernel=3,
                               branch_channels=(4, 4), fusion_channels=8, fc_hidden=8, dropout=0.0)
    pairs = labelled_pairs()
    data = build_set(pairs, estimates_from_structure(pairs), label_cfg=SaliencyLabelConfig(max_error_m=0.02))
    n_train = int((~data.is_val).sum())
    assert n_train > 24
    for per_epoch, want in ((24, 24), (0, n_train)):
        tcfg = SaliencyTrainConfig(epochs=2, pairs_per_epoch=per_epoch, batch_size=16, patience=10, num_threads=1)
        run = train_hvsnet(data, model_cfg=small_cfg, train_cfg=tcfg, progress=False)
        assert [r["train_pairs"] for r in run.history] == [want, want]


def test_the_threshold_drops_the_pairs_with_large_errors_when_enough_pairs_remain():
    scores = np.array([0.9, 0.8, 0.7, 0.6, 0.3, 0.2, 0.95, 0.85, 0.1, 0.05])
    error = np.array([0.01, -0.01, 0.01, -0.01, 0.2, -0.2, 0.01, -0.01, 0.3, 0.3])
    site = np.array(["a"] * 6 + ["b"] * 4)
    choice = choose_threshold(scores, error, site, min_keep_fraction=0.5, min_site_keep_fraction=0.2)
    assert 0.3 < choice.threshold <= 0.6
    assert choice.keep_fraction == pytest.approx(0.6)
    assert choice.rmse_kept_m == pytest.approx(0.01)
    assert choice.by_site["b"]["keep_fraction"] == pytest.approx(0.5)
    strict = choose_threshold(scores, error, site, min_keep_fraction=0.9, min_site_keep_fraction=0.2)
    assert strict.keep_fraction >= 0.9


def test_keeping_everything_is_chosen_when_the_scores_say_nothing_about_the_error():
    scores = np.array([0.5, 0.5, 0.5, 0.5])
    choice = choose_threshold(
        scores,
        np.array([0.1, -0.1, 0.1, -0.1]),
        np.array(["a"] * 4),
        min_keep_fraction=0.5,
        min_site_keep_fraction=0.2,
    )
    assert choice.keep_fraction == 1.0 and choice.objective == pytest.approx(1.0)


def test_the_roc_auc_is_the_fraction_of_positive_negative_pairs_ranked_right():
    rng = np.random.default_rng(3)
    scores = np.round(rng.random(40), 1)  # ties on purpose
    labels = rng.random(40) < 0.4
    pos, neg = scores[labels], scores[~labels]
    brute = np.mean([1.0 if p > q else 0.5 if p == q else 0.0 for p in pos for q in neg])
    assert roc_auc(scores, labels) == pytest.approx(brute)


def test_the_weighted_cross_entropy_weights_positive_pairs():
    value = weighted_bce(np.array([0.8, 0.4]), np.array([True, False]), pos_weight=2.0)
    assert value == pytest.approx((-2.0 * np.log(0.8) - np.log(0.6)) / 2)


def test_cross_fitting_labels_every_pair_with_a_model_that_did_not_train_on_its_sequence():
    from gpr_training.odom.config import TrainConfig as OdomTrainConfig
    from gpr_training.saliency.train import crossfit_estimates

    pairs = labelled_pairs()
    cfg = OdomModelConfig(
        rows=ROWS, window_traces=COLS, depth_pool=2, channels=(4, 4, 4), fc_hidden=8, dropout=0.0
    )
    est, source = crossfit_estimates(
        pairs,
        folds=2,
        odom_model_cfg=cfg,
        progress=False,
        odom_train_cfg=OdomTrainConfig(epochs=1, batch_size=16, num_threads=1, pairs_per_epoch=64),
    )
    assert source["kind"] == "crossfit" and source["folds"] == 2
    assert source["fold_of_sequence"] == {"1-gates_g": 0, "2-gates_g": 1, "1-nsh_h": 0, "2-nsh_h": 1}
    assert [len(m["trained_on"]) for m in source["fold_metrics"]] == [2, 2]
    for m in source["fold_metrics"]:
        assert not set(m["trained_on"]) & {n for n, f in source["fold_of_sequence"].items() if f == m["fold"]}
    assert all(np.isfinite(e.est_m).all() and (e.est_m >= 0).all() for e in est)
