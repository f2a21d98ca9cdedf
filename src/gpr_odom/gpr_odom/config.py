"""Configurations of GPR odometry at run time: the node and the network.

- `OdomConfig` (component ``gpr_odom``): the node's ROS parameters.
- `ModelConfig` (``gpr_odom_model``): the architecture of GPR-OdomNet; stored in the weights manifest.

The training run's and the labels' configurations are offline: `gpr_training.odom.config`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from gpr_common.config import Config, param
from gpr_common.errors import ConfigError

#: The CMU-GPR sites, in the order of the network's site index (index len(SITES) = unknown site).
SITES = ("gates_g", "nsh_b", "nsh_h")
DIRECTION_SOURCES = ("wheel", "none")
ARCHITECTURES = ("block", "paper")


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
        60.0, "wheel speeds kept for the direction look-up: at least the pair's span plus how far behind the "
        "wheel stream its handling comes, in bag time (at 10x replay a second of the nodes' lag is 10 s)",
        unit="s", lo=1.0, hi=600.0,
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
        "planar interfaces: most of a window's energy, docs/DESIGN.md 4.5) carry no speed, the diffractions that do "
        "are left",
    )
    mirror_average: bool = param(
        True, "in eval mode, read each pair and its mirror image (both windows reversed along the track and "
        "swapped: the same ground passed backwards, the same distance) and average the two: a free ensemble of "
        "the time-reversal augmentation the network trains with (docs/DESIGN.md 4.5)",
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
    dip_spectrum: bool = param(
        False, "paper: the head also gets the pair's dip spectrum (`gpr_odom.model.DipSpectrum`): the power of the "
        "k + W traces in bins of dip |wavenumber| / frequency, over the noise level. A diffraction's limbs dip at "
        "most 2 delta / v ns per trace at any depth, so the spectrum's reach in dip is the speed",
    )
    dip_bins: int = param(24, "dip spectrum: bins from dip 0 to dip_max_ns_per_trace (one more beyond)",
                          unit="bins", lo=2, hi=256)
    dip_max_ns_per_trace: float = param(1.2, "dip spectrum: the largest binned dip (2 delta / v at 6 cm per trace "
                                        "and 0.1 m/ns)", unit="ns/trace", lo=0.05, hi=10.0)
    dip_bands: int = param(3, "dip spectrum: frequency bands, each with its own dip bins", unit="bands", lo=1, hi=16)
    dip_f_min_mhz: float = param(150.0, "dip spectrum: lowest frequency kept", unit="MHz", lo=1.0, hi=5000.0)
    dip_f_max_mhz: float = param(1000.0, "dip spectrum: highest frequency kept", unit="MHz", lo=2.0, hi=5000.0)
    sites: tuple[str, ...] = param(SITES, "sites with a learned scale, in index order (one more = unknown)")
    step_traces: int = param(
        8, "block and dip spectrum: traces k between the two windows (the preprocessing's pair_step_traces)",
        unit="traces", lo=1, hi=1024,
    )
    tau_rows: int = param(128, "block: rows of the squared-time grid from t_min_ns^2 to t_max_ns^2", unit="rows",
                          lo=8, hi=4096)
    time_zero_row: float = param(
        7.5, "block and dip spectrum: row of the transmit time in a window (the air wave's peak on the preprocessing's "
        "zero_time_sample 10, less the 0.15 m antenna separation at the speed of light: 2.5 rows)", unit="rows",
        lo=-100.0, hi=4096.0,
    )
    t_min_ns: float = param(2.0, "block and dip spectrum: earliest two-way time after the transmit kept", unit="ns",
                            lo=0.0, hi=1e3)
    t_max_ns: float = param(24.0, "block and dip spectrum: latest two-way time kept", unit="ns", lo=0.1, hi=1e3)
    sample_interval_ns: float = param(0.2, "block and dip spectrum: fast-time sample interval", unit="ns", lo=0.001,
                                      hi=10.0)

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
        if self.dip_spectrum and self.architecture != "paper":
            raise ConfigError(f"{self.component}.dip_spectrum: only with architecture paper")
        if self.dip_spectrum and not self.dip_f_min_mhz < self.dip_f_max_mhz < 500e3 / self.sample_interval_ns:
            raise ConfigError(f"{self.component}.dip_f_max_mhz: need dip_f_min_mhz < dip_f_max_mhz < Nyquist")
        if h < 8 or w < 8:
            raise ConfigError(
                f"{self.component}: a {self.rows}x{w} window pooled by {self.depth_pool} is too small"
            )
