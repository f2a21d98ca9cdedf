"""Configurations of the saliency gate: the node, the network, the labels and the training run.

- `SaliencyConfig` (component ``gpr_saliency``): the node's ROS parameters.
- `HvsModelConfig` (``gpr_saliency_model``): the architecture of HVS-Net and its ablations;
  stored in the weights manifest.
- `SaliencyLabelConfig` (``gpr_saliency_labels``): the rule that turns odometry errors into labels.
- `SaliencyTrainConfig` (``gpr_saliency_train``): the training run (`gpr-loc train saliency`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from gpr_common.config import Config, param
from gpr_common.errors import ConfigError

#: The variants of HVS-Net: the branches they keep (h = horizontal 1xn, v = vertical nx1, s = standard nxn).
VARIANTS = ("hvs", "hv", "hs", "vs")
DEVICES = ("auto", "cpu", "cuda")


@dataclass(frozen=True)
class SaliencyConfig(Config):
    """What the gpr_saliency node needs to decide, per B-scan pair, whether it is salient."""

    component: ClassVar[str] = "gpr_saliency"

    weights: str = param("", "HVS-Net weights file (.pt with manifest); empty = the shipped weights")
    variant: str = param("hvs", "branches of HVS-Net to use", choices=VARIANTS)
    threshold: float = param(
        -1.0,
        "decision threshold on the salient score; -1 = the one chosen on validation (manifest)",
        lo=-1.0,
        hi=1.0,
    )
    num_threads: int = param(1, "torch intra-op threads", unit="threads", lo=1, hi=16)


@dataclass(frozen=True)
class HvsModelConfig(Config):
    """The architecture of HVS-Net (see `gpr_saliency.model.HvsNet`)."""

    component: ClassVar[str] = "gpr_saliency_model"

    rows: int = param(201, "depth rows R of an input window", unit="rows", lo=8, hi=4096)
    window_traces: int = param(64, "traces W of an input window", unit="traces", lo=8, hi=1024)
    depth_pool: int = param(4, "average pooling of the rows before the branches", unit="rows", lo=1, hi=16)
    trace_pool: int = param(2, "average pooling of the traces before the branches", unit="traces", lo=1, hi=8)
    variant: str = param(
        "hvs", "branches kept: h = horizontal 1xn, v = vertical nx1, s = standard nxn", choices=VARIANTS
    )
    kernel: int = param(5, "n, the kernel length of every branch (odd)", unit="px", lo=1, hi=15)
    branch_channels: tuple[int, ...] = param(
        (8, 16),
        "output channels of each branch's conv layers (each followed by a 2x2 max pool)",
        unit="channels",
        lo=1,
        hi=256,
    )
    fusion_channels: int = param(
        32, "output channels of the 3x3 fusion convolution", unit="channels", lo=1, hi=512
    )
    fc_hidden: int = param(32, "width of the hidden layer of the binary head", unit="units", lo=2, hi=1024)
    dropout: float = param(0.2, "dropout before the head's output layer", lo=0.0, hi=0.9)
    whiten_rows: bool = param(
        True, "divide each row of a pair by its noise level in that pair (robust second differences along the "
        "track, over both windows; floored at 0.2 of the median row) before the unit-RMS scaling: the SEC gain "
        "lifts the deep noise many times over, and unweighted it fills the window",
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.kernel % 2 == 0:
            raise ConfigError(f"{self.component}.kernel: {self.kernel} must be odd ('same' padding)")
        if not self.branch_channels:
            raise ConfigError(f"{self.component}.branch_channels: need at least one layer")
        h, w = self.rows // self.depth_pool, self.window_traces // self.trace_pool
        shrink = 2 ** len(self.branch_channels)
        if h < shrink or w < shrink:
            raise ConfigError(
                f"{self.component}: a {self.rows}x{self.window_traces} window pooled by {self.depth_pool} "
                "is too "
                f"small for {len(self.branch_channels)} pooling layers"
            )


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
        6,
        "passes over the training pairs, the same for every variant (the run is reproducible by seed)",
        unit="epochs",
        lo=1,
        hi=10000,
    )
    batch_size: int = param(64, "pairs per optimiser step", unit="pairs", lo=2, hi=4096)
    lr: float = param(3e-3, "AdamW learning rate (cosine decay to 5 % over the epochs)", lo=1e-6, hi=1.0)
    weight_decay: float = param(1e-4, "AdamW weight decay", lo=0.0, hi=1.0)
    val_sequences_per_site: int = param(
        1,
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
    odom_time_budget_s: float = param(
        120.0,
        "crossfit: training time of each fold's odometry model (gpr_odom's training loop)",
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
