"""Configurations of GPR odometry: the node, the network, the training labels and the training run.

- `OdomConfig` (component ``gpr_odom``): the node's ROS parameters.
- `ModelConfig` (``gpr_odom_model``): the architecture of GPR-OdomNet; stored in the weights manifest.
- `LabelConfig` (``gpr_odom_labels``): how pair labels are computed from the total station.
- `TrainConfig` (``gpr_odom_train``): the training run (`gpr-loc train odom`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from gpr_common.config import Config, param
from gpr_common.errors import ConfigError

#: The CMU-GPR sites, in the order of the network's site index (index len(SITES) = unknown site).
SITES = ("gates_g", "nsh_b", "nsh_h")
DIRECTION_SOURCES = ("wheel", "none")
DEVICES = ("auto", "cpu", "cuda")
ARCHITECTURES = ("block", "paper")
LOSSES = ("rmse", "beta_nll")


@dataclass(frozen=True)
class OdomConfig(Config):
    """What the gpr_odom node needs to turn gated B-scan pairs into forward-velocity observations."""

    component: ClassVar[str] = "gpr_odom"

    weights: str = param("", "GPR-OdomNet weights file (.pt with manifest); empty = the shipped weights")
    site: str = param(
        "", "site whose learned wave-speed scale the network applies; empty = unknown site (blind scale)",
        choices=("", *SITES),
    )
    gate: bool = param(
        True,
        "estimate only pairs HVS-Net marked salient (intermittent fusion); false = every pair (continuous)",
    )
    match_buffer: int = param(
        64,
        "pairs and decisions waiting for their partner, by pair index; older ones are dropped and counted",
        unit="entries", lo=1, hi=10000,
    )
    direction_source: str = param(
        "wheel", "sign of the speed (a B-scan pair shows distance, not direction): the wheel encoder's "
        "displacement over the pair interval, or none (publish the unsigned speed)",
        choices=DIRECTION_SOURCES,
    )
    wheel_history_s: float = param(
        10.0, "wheel speeds kept for the direction look-up", unit="s", lo=1.0, hi=600.0
    )
    num_threads: int = param(1, "torch intra-op threads", unit="threads", lo=1, hi=16)
    frame_id: str = param("base_link", "frame of the published velocity (body frame, REP-105)")
    unobserved_variance: float = param(
        1e6, "variance on the twist entries GPR does not observe (lateral, vertical, angular)",
        unit="(m/s)^2 or (rad/s)^2", lo=1.0, hi=1e12,
    )


@dataclass(frozen=True)
class ModelConfig(Config):
    """The architecture of GPR-OdomNet (see `gpr_odom.model.GprOdomNet`)."""

    component: ClassVar[str] = "gpr_odom_model"

    architecture: str = param(
        "paper", "block: one CNN over the pair's k + W traces resampled to squared two-way time, where every "
        "diffraction hyperbola is the same parabola whatever its depth (its curvature is the speed); paper: the "
        "paper's shared extractor on both windows with its dissimilarity and similarity paths",
        choices=ARCHITECTURES,
    )
    rows: int = param(201, "depth rows R of an input window", unit="rows", lo=8, hi=4096)
    window_traces: int = param(64, "traces W of an input window", unit="traces", lo=8, hi=1024)
    depth_pool: int = param(4, "average pooling of the rows before the extractor", unit="rows", lo=1, hi=8)
    whiten_rows: bool = param(
        True, "weight each input row by 1 / its site's noise level at that depth (measured on the training "
        "traces): the SEC gain lifts the noise many times over with depth, and unweighted that noise fills the "
        "unit-RMS window and buries the shallow diffractions that carry the speed",
    )
    remove_mean_trace: bool = param(
        True, "subtract each window's mean trace before the unit-RMS scaling: flat echoes (airwave, ground wave, "
        "planar interfaces; ~98 % of a window's energy) carry no speed, the diffractions that do are left",
    )
    channels: tuple[int, ...] = param(
        (8, 16, 32, 64), "output channels of the extractor's conv blocks (the first three halve H and W)",
        unit="channels", lo=1, hi=512,
    )
    depth_bins: int = param(
        4, "depth bins kept when the dissimilarity map is pooled (traces are averaged out)", unit="bins",
        lo=1, hi=64,
    )
    fc_hidden: int = param(
        64, "width of the hidden layer of the regression head", unit="units", lo=4, hi=4096
    )
    dropout: float = param(0.1, "dropout before the regression head's output layer", lo=0.0, hi=0.9)
    variance_head: bool = param(
        False, "the head also regresses the log variance of its distance (heteroscedastic; trained by "
        "TrainConfig.loss beta_nll): a pair over ground with nothing to read gets a wide variance instead of "
        "pulling the mean towards the label average",
    )
    sites: tuple[str, ...] = param(SITES, "sites with a learned scale, in index order (one more = unknown)")
    step_traces: int = param(8, "block: traces k between the two windows (the preprocessing's pair_step_traces)",
                             unit="traces", lo=1, hi=1024)
    tau_rows: int = param(128, "block: rows of the squared-time grid from t_min_ns^2 to t_max_ns^2", unit="rows",
                          lo=8, hi=4096)
    time_zero_row: float = param(
        7.5, "block: row of the transmit time in a window (the air wave's peak on the preprocessing's "
        "zero_time_sample 10, less the 0.15 m antenna separation at the speed of light: 2.5 rows)", unit="rows",
        lo=-100.0, hi=4096.0,
    )
    t_min_ns: float = param(2.0, "block: earliest two-way time after the transmit kept", unit="ns", lo=0.0, hi=1e3)
    t_max_ns: float = param(24.0, "block: latest two-way time kept", unit="ns", lo=0.1, hi=1e3)
    sample_interval_ns: float = param(0.2, "block: fast-time sample interval", unit="ns", lo=0.001, hi=10.0)

    def __post_init__(self) -> None:
        super().__post_init__()
        if len(self.channels) < 3:
            raise ConfigError(f"{self.component}.channels: need at least 3 blocks, got {len(self.channels)}")
        h, w = self.rows // self.depth_pool, self.window_traces
        if self.architecture == "block":
            h, w = self.tau_rows, self.window_traces + self.step_traces
            if not self.t_min_ns < self.t_max_ns <= (self.rows - 1 - self.time_zero_row) * self.sample_interval_ns:
                raise ConfigError(f"{self.component}.t_max_ns: need t_min_ns < t_max_ns <= the window's last row")
            if self.step_traces > self.window_traces:
                raise ConfigError(f"{self.component}.step_traces: exceeds window_traces {self.window_traces}")
        if h < 8 or w < 8:
            raise ConfigError(
                f"{self.component}: a {self.rows}x{w} window pooled by {self.depth_pool} is too small"
            )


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
        12, "most passes over the training pairs (the learning rate decays over them: a short decay generalises "
        "better here than a long one)", unit="epochs", lo=1, hi=10000,
    )
    batch_size: int = param(64, "pairs per optimiser step", unit="pairs", lo=1, hi=4096)
    loss: str = param(
        "rmse", "rmse: the root mean squared distance error; beta_nll: the Gaussian negative log-likelihood of "
        "the distance under the head's own variance, each pair weighted by that variance to the power nll_beta "
        "(Seitzer et al., 2022), so that pairs the traces cannot read stop dominating the fit (needs "
        "ModelConfig.variance_head)", choices=LOSSES,
    )
    nll_beta: float = param(0.5, "beta_nll: the exponent of the variance weight (0 = plain NLL, 1 = MSE-like "
                            "gradients for the mean)", lo=0.0, hi=1.0)
    lr: float = param(2e-3, "AdamW peak learning rate (cosine decay to 5 % over the run)", lo=1e-6, hi=1.0)
    weight_decay: float = param(1e-4, "AdamW weight decay", lo=0.0, hi=1.0)
    val_sequences: int = param(
        2, "whole sequences per site held out for validation (early stopping, variance model): the last ones "
        "of each site in data order, at most all but one; 0 = validate on the val_fraction tails instead",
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
        4096, "training pairs cut afresh from the trace streams per epoch, at any trace offset and speed factor "
        "(0, or sequences without a stream = one pass over the fixed pairs, k traces apart, as gpr_preproc cuts "
        "them)", unit="pairs",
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
        True, "after training, set each site's scale (and the unknown site's) so that the validation pairs' "
        "estimated distances add up to their true total (removes the site's mean scale bias)",
    )
    time_budget_s: float = param(
        480.0, "training stops after this much wall time (data loading excluded), keeping the best epoch",
        unit="s", lo=1.0, hi=1e6,
    )
    num_threads: int = param(
        1, "torch intra-op threads on the CPU. 1 leaves the second core of a 2-core machine to other work and "
        "is what the shipped weights were trained with; on an idle one 2 run a training step 1.6x faster "
        "(bench/bench_odom.py --train-threads 1 2)", unit="threads", lo=1, hi=64,
    )
    device: str = param("auto", "cuda when available (auto), or forced", choices=DEVICES)
