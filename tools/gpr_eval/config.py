"""The evaluation's configuration: how the offline pipeline models the online graph's timing.

The offline pipeline feeds `FusionEstimator` what the fusion node would get, when it would get
it. Three figures of the online graph enter that model; their defaults are the graph's own
constants (a test checks them against the node and replayer modules):

- the replayer publishes ``/clock`` before a message when the bag time moved by at least
  ``clock_period_s`` since the last one (`bag_convert.ros.replayer.ReplayOptions`);
- the fusion node looks at its keyframe timer every ``fusion_timer_period_s`` of ROS time
  (`gpr_fusion.ros.node.TIMER_CHECK_S`);
- the preproc node flushes a segment's last pairs when no trace came for longer than the gap
  threshold, checked every ``preproc_idle_check_s`` (its idle timer).

A GPR observation reaches fusion ``gpr_latency_s`` after the trace that completed its pair
(saliency and odometry inference, three DDS hops), in bag time: at 1x replay wall time and bag
time agree; at N x the wall latency counts N times.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from gpr_common.config import Config, param

MODES = ("imu_we", "continuous", "intermittent")
REFERENCE_MODES = ("oracle_gpr", "imu_we_exact_wheel")
"""The ceilings run beside the modes (`EvalConfig.references`): continuous fusion with each pair's total-station
distance (``oracle_gpr``), and IMU+WE with the wheel reading the true forward speed (``imu_we_exact_wheel``;
generated sequences only: it needs the truth sidecar)."""
GPR_FUSED_MODES = ("continuous", "intermittent", "oracle_gpr")
GATE_VARIANTS = ("hvs", "hv", "hs", "vs")
GPR_SOURCES = ("network", "oracle", "ideal")
ORACLE_VARIANCES = ("claimed", "calibrated")


@dataclass(frozen=True)
class EvalConfig(Config):
    """Parameters of the offline pipeline and of the evaluation (`gpr-loc evaluate`)."""

    component: ClassVar[str] = "gpr_eval"

    gate_variant: str = param("hvs", "HVS-Net variant whose decisions select the pairs of intermittent fusion",
                              choices=GATE_VARIANTS)
    gpr_latency_s: float = param(
        0.02, "bag time from the trace that completes a pair to its velocity reaching the fusion node "
        "(inference of both networks and the DDS hops)", unit="s", lo=0.0, hi=10.0,
    )
    clock_period_s: float = param(0.05, "the replayer's /clock period (bag time)", unit="s", lo=1e-4, hi=1.0)
    fusion_timer_period_s: float = param(0.05, "period of the fusion node's keyframe-timer check (ROS time)",
                                         unit="s", lo=1e-4, hi=1.0)
    preproc_idle_check_s: float = param(0.1, "period of the preproc node's idle-flush check (ROS time)",
                                        unit="s", lo=1e-3, hi=10.0)
    compute_covariance: bool = param(
        False, "compute marginal covariances in the offline fusion runs (they are outputs only: the "
        "estimates are the same either way, the run is slower: docs/DESIGN.md, section 4.10)",
    )
    per_pair_inference: bool = param(
        True, "run GPR-OdomNet and the intermittent gate one pair at a time, as the nodes do (bit-identical "
        "distances and scores: a score at the threshold decides the same way); false batches them (faster; "
        "differences of ~1e-7). The ablation gates are always batched",
    )
    final_trajectory: str = param(
        "batch", "the trajectory Table II scores: batch (Levenberg-Marquardt over every factor of the run, from "
        "the online estimate: `gpr_fusion.batch`) or fixed_lag (the smoother's history, stitched from estimates "
        "frozen as they left the window)", choices=("batch", "fixed_lag"),
    )
    max_interp_gap_s: float = param(
        0.5, "ATE: a ground-truth stamp is matched only when the trajectory has poses less than this far "
        "apart around it (no interpolation across holes)", unit="s", lo=0.01, hi=60.0,
    )
    min_matched: int = param(10, "ATE: fewer matched ground-truth stamps than this give no ATE (NaN)",
                             unit="poses", lo=3, hi=100000)
    num_threads: int = param(1, "torch intra-op threads per worker (1 keeps results independent of --jobs)",
                             unit="threads", lo=1, hi=64)
    plot_pairs: int = param(8, "B-scan pairs shown per sequence in the gate-decision plot", unit="pairs",
                            lo=2, hi=32)

    references: bool = param(
        True, "also run the ceilings (`REFERENCE_MODES`): continuous fusion with every pair's total-station distance "
        "and IMU+WE with the wheel reading the true forward speed (generated sequences only), and report the share "
        "of the reachable gain each mode captures",
    )

    # Analysis only (never a default): what GPR quality fusion needs, from labels instead of the network.
    model_based_reader: bool = param(
        True, "also run the model-based reader (`gpr_odom.focus`, no training) on every pair: its Table I row "
        "and reading diagnostics; it is not fused",
    )
    gpr_source: str = param(
        "network", "distances fused in the GPR modes: GPR-OdomNet's, or (analysis only) an oracle made from each "
        "pair's total-station label: |label| (1 + oracle_bias) + white noise of std oracle_noise_m, reported "
        "with variance max(oracle_noise_m, 1 mm)^2 (`gpr_eval.pairs.oracle_pairs`); or the best reader of a pair, "
        "each pair's block's mean speed where its echoes are over the noise (`gpr_eval.ideal`; generated sequences "
        "only)", choices=GPR_SOURCES,
    )
    oracle_bias: float = param(0.0, "oracle only: multiplicative scale bias of the distances (0.03: 3 % long)",
                               lo=-0.5, hi=0.5)
    oracle_noise_m: float = param(0.0, "oracle only: std of the white noise added to each pair's distance",
                                  unit="m", lo=0.0, hi=1.0)
    oracle_variance: str = param(
        "claimed", "oracle only: the variance it reports: claimed (max(oracle_noise_m, 1 mm)², blind to its bias) "
        "or calibrated (oracle_noise_m² + (oracle_bias · distance)², as a variance model fitted to its residuals)",
        choices=ORACLE_VARIANCES)
    oracle_seed: int = param(0, "oracle only: noise seed (combined with the sequence name)", lo=0, hi=2**31 - 1)
