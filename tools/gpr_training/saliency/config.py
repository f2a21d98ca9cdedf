"""Configurations of HVS-Net's training: the label rule and the training run.

- `SaliencyLabelConfig` (component ``gpr_saliency_labels``): the rule that turns odometry errors into labels.
- `SaliencyTrainConfig` (``gpr_saliency_train``): the training run (`gpr-loc train saliency`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from gpr_common.config import Config, param
from gpr_training.odom.config import DEVICES


@dataclass(frozen=True)
class SaliencyLabelConfig(Config):
    """How a pair's label is computed (see `gpr_saliency.labels`)."""

    component: ClassVar[str] = "gpr_saliency_labels"

    rule: str = param(
        "odom_error",
        "labelling rule: the odometry model's error, or the generator's reflector energy (comparison only)",
        choices=("odom_error", "reflector_energy"),
    )
    max_error_m: float = param(
        0.03,
        "odom_error rule: a pair is salient when |estimated - true| distance is below this",
        unit="m",
        lo=1e-4,
        hi=1.0,
    )
    speed_factors: tuple[float, ...] = param(
        (),
        "odom_error rule: speed factors at which every pair is also cut again from its trace stream (the "
        "same ground seen that many times faster) and must be read within max_error_m x factor as well; "
        "empty = only the pair as recorded",
    )
    folds: int = param(
        2,
        "odom_error rule: cross-fitting folds over the training sequences (by seed, every site in each)",
        unit="folds",
        lo=2,
        hi=16,
    )
    min_reflector_snr: float = param(
        1.0,
        "reflector_energy rule: salient when the mean echo energy per trace over the pair exceeds this "
        "multiple of the noise energy per trace",
        lo=0.0,
        hi=1e6,
    )


@dataclass(frozen=True)
class SaliencyTrainConfig(Config):
    """One training run of HVS-Net (`gpr-loc train saliency`)."""

    component: ClassVar[str] = "gpr_saliency_train"

    seed: int = param(0, "seed of initialisation, shuffling, augmentation and dropout", lo=0, hi=2**31 - 1)
    labels: str = param(
        "crossfit",
        "where the odometry estimates of the labels come from: crossfit (K odometry models, each "
        "predicting the fold of sequences it left out) or held_out (the shipped model's validation pairs)",
        choices=("crossfit", "held_out"),
    )
    epochs: int = param(
        4,
        "epochs of pairs_per_epoch pairs each, the same for every variant (the run is reproducible by seed)",
        unit="epochs",
        lo=1,
        hi=10000,
    )
    pairs_per_epoch: int = param(
        8000,
        "training pairs drawn afresh (without replacement) for each epoch; 0 = every training pair. "
        "Consecutive pairs of a sequence share most of their traces, so a draw of a fraction of them sees "
        "nearly every stretch of ground",
        unit="pairs",
        lo=0,
        hi=10_000_000,
    )
    batch_size: int = param(64, "pairs per optimiser step", unit="pairs", lo=2, hi=4096)
    lr: float = param(3e-3, "AdamW learning rate (cosine decay to 5 % over the epochs)", lo=1e-6, hi=1.0)
    weight_decay: float = param(1e-4, "AdamW weight decay", lo=0.0, hi=1.0)
    val_sequences_per_site: int = param(
        3,
        "the last (by name, i.e. by seed) sequences of every site held out for validation (early stopping, "
        "decision threshold)",
        unit="sequences",
        lo=1,
        hi=100,
    )
    patience: int = param(
        3, "stop after this many epochs without a better validation loss", unit="epochs", lo=1, hi=1000
    )
    flip_prob: float = param(
        0.5,
        "probability of the time-reversal augmentation (windows mirrored along the track and swapped)",
        lo=0.0,
        hi=1.0,
    )
    mirror_prob: float = param(
        0.5,
        "probability of mirroring both windows along the track (mirrored ground, same order)",
        lo=0.0,
        hi=1.0,
    )
    min_keep_fraction: float = param(
        0.5,
        "the decision threshold keeps at least this fraction of the validation pairs",
        lo=0.0,
        hi=1.0,
    )
    min_site_keep_fraction: float = param(
        0.2,
        "... and at least this fraction of every site's validation pairs",
        lo=0.0,
        hi=1.0,
    )
    time_budget_s: float = param(
        300.0,
        "safety cap: training of one variant stops after this much wall time, keeping the best epoch",
        unit="s",
        lo=1.0,
        hi=1e6,
    )
    odom_epochs: int = param(
        4,
        "crossfit: epochs of each fold's odometry model (gpr_odom's training loop and recipe otherwise; the "
        "shipped model's best epoch is usually the 3rd to 5th)",
        unit="epochs",
        lo=1,
        hi=10000,
    )
    odom_time_budget_s: float = param(
        600.0,
        "crossfit: safety cap on the training time of each fold's odometry model, which runs odom_epochs "
        "epochs (a cap that cuts them short makes the labels depend on the machine's speed)",
        unit="s",
        lo=1.0,
        hi=1e6,
    )
    num_threads: int = param(
        1,
        "torch intra-op threads on the CPU (also for the fold models); on a busy shared machine a second "
        "thread slows these small networks several-fold",
        unit="threads",
        lo=1,
        hi=64,
    )
    device: str = param("auto", "cuda when available (auto), or forced", choices=DEVICES)
