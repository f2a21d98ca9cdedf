"""Configurations of GPR-OdomNet's training: the pair labels and the training run.

- `LabelConfig` (component ``gpr_odom_labels``): how pair labels are computed from the total station.
- `TrainConfig` (``gpr_odom_train``): the training run (`gpr-loc train odom`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from gpr_common.config import Config, param

LOSSES = ("rmse", "huber", "beta_nll")
DEVICES = ("auto", "cpu", "cuda")


@dataclass(frozen=True)
class LabelConfig(Config):
    """The label of a pair: the distance the total-station track travels between the window stamps.

    See `gpr_odom.dataset` for the rule; these are its knobs.
    """

    component: ClassVar[str] = "gpr_odom_labels"

    smooth_s: float = param(
        0.2, "sigma of the Gaussian local-linear smoother run over the total-station track", unit="s",
        lo=0.01, hi=5.0,
    )
    arc_step_s: float = param(
        0.05, "time step of the grid on which the smoothed track's arc length is summed", unit="s",
        lo=0.001, hi=1.0,
    )
    max_gap_s: float = param(
        1.0, "a pair is unlabelled when the total station has a gap longer than this near its interval",
        unit="s", lo=0.05, hi=60.0,
    )
    still_m: float = param(
        1e-3, "wheel displacement below which the direction counts as forward (the cart stands)", unit="m",
        lo=0.0, hi=0.1,
    )


@dataclass(frozen=True)
class TrainConfig(Config):
    """One training run of GPR-OdomNet (`gpr-loc train odom`)."""

    component: ClassVar[str] = "gpr_odom_train"

    seed: int = param(0, "seed of initialisation, shuffling, augmentation and dropout", lo=0, hi=2**31 - 1)
    epochs: int = param(
        6, "most passes over the training pairs (the learning rate decays over them: a short decay generalises "
        "better here than a long one)", unit="epochs", lo=1, hi=10000,
    )
    batch_size: int = param(64, "pairs per optimiser step", unit="pairs", lo=1, hi=4096)
    loss: str = param(
        "rmse", "rmse: the root mean squared distance error (the network learns the mean distance given the pair, "
        "which a pair that might be read two ways pulls towards the label average); huber: the Huber loss with "
        "huber_delta_m, over huber_delta_m (an error beyond it counts linearly, so the network learns nearer the "
        "median, which follows the reading wherever it is the likelier one); beta_nll: the Gaussian negative "
        "log-likelihood of the distance under the head's own variance, each pair weighted by that variance to the "
        "power nll_beta (Seitzer et al., 2022), so that pairs the traces cannot read stop dominating the fit (needs "
        "ModelConfig.variance_head)", choices=LOSSES,
    )
    huber_delta_m: float = param(0.01, "huber: the error up to which the loss is quadratic", unit="m",
                                 lo=1e-4, hi=1.0)
    nll_beta: float = param(0.5, "beta_nll: the exponent of the variance weight (0 = plain NLL, 1 = MSE-like "
                            "gradients for the mean)", lo=0.0, hi=1.0)
    speed_balance: float = param(
        0.0, "exponent alpha of the loss weight that flattens the training distances: each training pair's loss "
        "times (how many training pairs share its speed_balance_bin_m bin of true distance) to the power -alpha, "
        "normalised to mean 1 (a squared-error network is drawn towards the common distances where it reads "
        "roughly, so its slope of estimate on truth falls below 1; a flatter prior draws it less); 0 = off, "
        "1 = every bin weighs alike", lo=0.0, hi=1.0,
    )
    speed_balance_bin_m: float = param(0.02, "speed_balance: the width of a bin of true distance", unit="m",
                                       lo=1e-3, hi=1.0)
    speed_balance_max_weight: float = param(
        10.0, "speed_balance: the largest weight of a bin, as a multiple of the smallest (rare distances at the "
        "edges of the range would otherwise dominate)", lo=1.0, hi=1000.0,
    )
    lr: float = param(2e-3, "AdamW peak learning rate (cosine decay to 5 % over the run)", lo=1e-6, hi=1.0)
    weight_decay: float = param(1e-4, "AdamW weight decay", lo=0.0, hi=1.0)
    val_sequences: int = param(
        6, "whole sequences per site held out for validation (early stopping, the site scales, the variance model): "
        "the last ones of each site in data order, at most all but one; 0 = validate on the val_fraction tails "
        "instead. Each site's scale is fitted on them, and a subsurface moves a reader's scale by several per cent: "
        "with 2 per site every nsh_b sequence of the validation split read 3-15 % long",
        unit="sequences", lo=0, hi=100,
    )
    val_fraction: float = param(
        0.1, "last part of every training sequence's pairs held out from training; these are the validation "
        "pairs when val_sequences is 0, else unused (they stay unseen for HVS-Net's held_out labels)",
        lo=0.01, hi=0.5,
    )
    patience: int = param(6, "stop after this many epochs without a better validation RMSE", unit="epochs",
                          lo=1, hi=1000)
    pairs_per_epoch: int = param(
        0, "0: an epoch is one pass over the fixed pairs, k traces apart, as gpr_preproc cuts them; N > 0: N "
        "training pairs cut afresh from the trace streams per epoch, at any trace offset and speed factor (not "
        "the default: interpolating between traces changes the noise along the track, and on validation the "
        "fixed pairs of many subsurfaces read better, README 'Reading the radar')", unit="pairs",
        lo=0, hi=10_000_000,
    )
    speed_factor_min: float = param(
        0.7, "augmentation: a training pair's trace axis is resampled by a factor drawn log-uniformly between "
        "this and speed_factor_max (new trace j at old trace a*j: the same ground seen a times faster, the label "
        "the track distance between the resampled window stamps); 1 and 1 = off; needs pairs_per_epoch > 0",
        lo=0.25, hi=1.0,
    )
    speed_factor_max: float = param(1.4, "upper end of the speed factor (see speed_factor_min)", lo=1.0, hi=4.0)
    site_dropout: float = param(
        0.2, "probability that a training pair is shown with the unknown site (trains the blind scale)",
        lo=0.0, hi=1.0,
    )
    flip_prob: float = param(
        0.5, "probability of the time-reversal augmentation (windows mirrored and swapped: backward motion)",
        lo=0.0, hi=1.0,
    )
    superpose_prob: float = param(
        0.5, "augmentation: probability that a pair's block of k + W traces is added to its own mirror image "
        "(the same ground seen backwards: the window-centre interval maps onto itself, so the label is exact) - "
        "twice the echoes per metre at the same speed, so the speed cannot be read from how many echoes a window "
        "holds", lo=0.0, hi=1.0,
    )
    noise_std: float = param(
        0.1, "augmentation: white Gaussian noise added to both windows of a training pair, its sigma drawn "
        "per pair uniformly from 0 to this (windows have unit RMS; an amplitude scale would be a no-op)",
        lo=0.0, hi=2.0,
    )
    ema_decay: float = param(
        0.99, "the validated and kept model is an exponential moving average of the trained weights, this "
        "factor per step (a horizon of 1 / (1 - decay) steps); 0 = the trained weights themselves", lo=0.0, hi=0.9999,
    )
    calibrate_scale: bool = param(
        True, "after training, set each site's scale (and the unknown site's) so that the estimated distances of "
        "the validation pairs (those that moved at least calibrate_min_m) add up to their true total (removes the "
        "site's mean scale bias)",
    )
    calibrate_min_m: float = param(
        0.0, "the scale is calibrated on the validation pairs whose true distance is at least this; 0 = every "
        "pair. 0.05 (the moving pairs of the reading diagnostics) leaves out the standing pairs, which the network "
        "reads as its prior: all moving pairs then read right on average, the gated ones long (README, 'What any "
        "reader of a pair could gain'; `analyses/odom_rescale.py`)", unit="m", lo=0.0, hi=10.0,
    )
    time_budget_s: float = param(
        480.0, "training stops after this much wall time (data loading excluded), keeping the best epoch",
        unit="s", lo=1.0, hi=1e6,
    )
    num_threads: int = param(
        1, "torch intra-op threads on the CPU. 1 leaves the second core of a 2-core machine to other work and "
        "is what the shipped weights were trained with; on an idle machine 2 run a step faster (docs/DESIGN.md, "
        "section 4.5)", unit="threads", lo=1, hi=64,
    )
    device: str = param("auto", "cuda when available (auto), or forced", choices=DEVICES)
