"""The offline pipeline: one sequence folder through the graph's cores, in the three fusion modes.

    preprocess -> pairs -> saliency (every gate variant) -> odometry -> fusion x 3 modes

The work the modes share is done once (`prepare_sequence`): reading, preprocessing, both
networks on every pair, the pairs' directions and labels. Each mode is then one fusion run
(`evaluate_prepared`) fed as the fusion node would be (`gpr_eval.feed`):

- ``imu_we``: IMU and wheel encoder only (``use_gpr: false``);
- ``continuous``: the velocity of every pair the graph emits (odom node ``gate: false``);
- ``intermittent``: only the pairs the gate (HVS-Net by default) marks salient (``gate: true``).

Two ceilings run beside them (`REFERENCE_MODES`, ``EvalConfig.references``): ``oracle_gpr``, continuous fusion
with every pair's total-station distance (what a perfect GPR reader would give this graph), and
``imu_we_exact_wheel``, IMU+WE with the wheel reading the true forward body speed (what any forward-speed sensor
could give at best; generated sequences only, from their truth sidecar).

For analysis only, ``EvalConfig.gpr_source: oracle`` fuses distances made from the pairs' labels
with a chosen scale bias and noise instead of the network's (`gpr_eval.pairs.oracle_pairs`): what
GPR quality the fusion graph needs (``analyses/gpr_oracle.py``); ``ideal`` fuses the best reader of a
pair's (`gpr_eval.ideal`): what any pair reader could gain.

A GPR observation arrives when the pair's last trace and the preprocessing look-ahead are in,
plus ``gpr_latency_s`` (`gpr_eval.pairs`), so the offline result predicts the online one. The
configs are the nodes' own (`PipelineConfig`, optionally from the graph's parameters file);
preprocessing uses the sequence's site preset (as the networks were trained), then every field
the parameters file sets to a non-default value.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bag_convert import read_sequence
from bag_convert.wheel import forward_speed
from gpr_eval.ate import AteResult, position_ate, track_length_m
from gpr_eval.config import GATE_VARIANTS, GPR_FUSED_MODES, MODES, REFERENCE_MODES, EvalConfig
from gpr_eval.consistency import gpr_nees
from gpr_eval.errors import EvalError, ModelsError
from gpr_eval.feed import FusionRun, SensorStreams, run_fusion
from gpr_eval.ideal import ideal_pairs, sequence_truth
from gpr_eval.pairs import PairTable, emission_stamps, observations, online_directions, oracle_pairs
from gpr_fusion import FusionConfig
from gpr_odom.config import OdomConfig
from gpr_preproc import BScanPair, PreprocConfig, make_pairs
from gpr_preproc.traces import check_sequence
from gpr_saliency.config import SaliencyConfig
from gpr_training.odom.config import LabelConfig
from gpr_training.odom.dataset import label_intervals


@dataclass(frozen=True)
class ModelPaths:
    """Where the networks' weights are: None means the shipped ones."""

    odom: Path | None = None
    saliency_dir: Path | None = None

    def odom_path(self) -> Path:
        from gpr_odom.weights import shipped_weights_path

        return Path(self.odom) if self.odom is not None else shipped_weights_path()


    def gate_path(self, variant: str) -> Path:
        from gpr_saliency.weights import shipped_weights_path

        if self.saliency_dir is not None:
            return Path(self.saliency_dir) / f"{variant}.pt"
        return shipped_weights_path(variant)

    def available(self) -> tuple[bool, tuple[str, ...]]:
        """Whether the odometry weights exist, and the gate variants whose weights exist."""
        return self.odom_path().is_file(), tuple(v for v in GATE_VARIANTS if self.gate_path(v).is_file())


@dataclass(frozen=True)
class PipelineConfig:
    """The configs of every stage: the evaluation's and the nodes' own."""

    eval: EvalConfig = field(default_factory=EvalConfig)
    fusion: FusionConfig = field(default_factory=FusionConfig)
    odom: OdomConfig = field(default_factory=OdomConfig)
    saliency: SaliencyConfig = field(default_factory=SaliencyConfig)
    preproc_overrides: tuple[tuple[str, Any], ...] = ()
    labels: LabelConfig = field(default_factory=LabelConfig)

    @classmethod
    def from_params_file(cls, path: Path, eval_cfg: EvalConfig | None = None) -> PipelineConfig:
        """The node configs of a graph parameters file (`gpr_graph.params.load_params_file`)."""
        from gpr_graph.params import load_params_file

        configs = load_params_file(path)
        preproc = configs.get("gpr_preproc")
        defaults = PreprocConfig().to_mapping()
        overrides = tuple((k, v) for k, v in (preproc.to_mapping() if preproc else {}).items() if v != defaults[k])
        return cls(
            eval=eval_cfg if eval_cfg is not None else EvalConfig(),
            fusion=configs.get("gpr_fusion", FusionConfig()),
            odom=configs.get("gpr_odom", OdomConfig()),
            saliency=configs.get("gpr_saliency", SaliencyConfig()),
            preproc_overrides=overrides,
        )

    def preproc_for(self, site: str) -> PreprocConfig:
        """The preprocessing of a site: its SEC preset, then the overrides."""
        values = {k: tuple(v) if isinstance(v, list) else v for k, v in self.preproc_overrides}
        if site in PreprocConfig.SEC_PRESETS:
            return PreprocConfig.for_site(site, **values)
        return PreprocConfig(**values)

    def fusion_for(self, mode: str) -> FusionConfig:
        """The fusion config of a mode or reference mode (GPR on or off; covariances as the evaluation asks). The
        perfect wheel (``imu_we_exact_wheel``) is taken as read: calibrating its scale could only add the
        calibration's own error."""
        if mode not in MODES + REFERENCE_MODES:
            raise EvalError(f"unknown mode {mode!r} (known: {', '.join(MODES + REFERENCE_MODES)})")
        fusion = self.fusion.replace(wheel_scale_from_imu=False) if mode == "imu_we_exact_wheel" else self.fusion
        return fusion.replace(use_gpr=mode in GPR_FUSED_MODES, compute_covariance=self.eval.compute_covariance)

    def modes(self, modes: tuple[str, ...] = MODES) -> tuple[str, ...]:
        """``modes`` and, with ``eval.references``, the reference modes after them."""
        return tuple(modes) + (REFERENCE_MODES if self.eval.references else ())


@dataclass(frozen=True, eq=False)
class PreparedSequence:
    """One sequence read, preprocessed and run through the networks: what the modes share.

    ``gt_t_ns`` (G,), ``gt_p_m`` (G, 3) the total-station track; ``bscan`` the pairs themselves
    (for plots; not kept in results); ``stage_s`` wall seconds per stage.
    """

    name: str
    site: str
    folder: str
    duration_s: float
    length_m: float
    streams: SensorStreams
    gt_t_ns: np.ndarray
    gt_p_m: np.ndarray
    pairs: PairTable
    bscan: list[BScanPair]
    models: dict[str, str]
    thresholds: dict[str, float]
    stage_s: dict[str, float]
    dropped_rows: int
    exact_wheel_v_mps: np.ndarray | None = None
    """The true forward body speed at the wheel stamps (W,) [m/s] (``imu_we_exact_wheel``); None without a
    truth sidecar (real data)."""
    wheel_scale_true: float | None = None
    """The wheel's true scale, true speed / reading (1 + the generator's radius error); None without a truth
    sidecar."""


@dataclass(frozen=True, eq=False)
class ModeResult:
    """One mode's fusion run and its ATEs (final and published trajectory); ``gpr_nees`` (K,) the
    normalised squared error of each GPR observation against the final trajectory (empty without GPR)."""

    mode: str
    run: FusionRun
    ate: AteResult
    ate_causal: AteResult
    gpr_observations: int
    gpr_nees: np.ndarray = field(default_factory=lambda: np.zeros(0))


@dataclass(frozen=True, eq=False)
class SequenceResult:
    """Everything the evaluation of one sequence produced (picklable, without the B-scans)."""

    name: str
    site: str
    folder: str
    duration_s: float
    length_m: float
    gt_t_ns: np.ndarray
    gt_p_m: np.ndarray
    pairs: PairTable
    modes: dict[str, ModeResult]
    skipped: dict[str, str]
    models: dict[str, str]
    thresholds: dict[str, float]
    stage_s: dict[str, float]
    dropped_rows: int
    cpu_s: float = 0.0
    """CPU seconds of the process that evaluated it (set by `gpr_eval.batch`; 0 when not measured)."""
    wheel_scale_true: float | None = None
    """The wheel's true scale (`PreparedSequence.wheel_scale_true`)."""


def _streams(seq) -> SensorStreams:  # noqa: ANN001 - bag_convert.CmuGprSequence
    v, var = forward_speed(seq.wheel.t_ns, seq.wheel.dist_m)
    return SensorStreams(
        imu_t_ns=seq.imu.t_ns, accel_mps2=seq.imu.accel_mps2, gyro_radps=seq.imu.gyro_radps,
        wheel_t_ns=seq.wheel.t_ns, wheel_v_mps=v, wheel_var_m2ps2=var,
        trace_t_ns=seq.gpr.t_ns, ground_truth_t_ns=seq.total_station.t_ns,
    )


def _span_s(streams: SensorStreams) -> float:
    starts = [int(a[0]) for a in (streams.imu_t_ns, streams.wheel_t_ns, streams.trace_t_ns) if a.size]
    return (streams.end_ns - min(starts)) * 1e-9 if starts else 0.0


def prepare_sequence(
    folder: Path | str,
    config: PipelineConfig | None = None,
    paths: ModelPaths | None = None,
    *,
    variants: tuple[str, ...] = GATE_VARIANTS,
    odometry: bool = True,
) -> PreparedSequence:
    """Read a CMU-GPR folder, preprocess it, run GPR-OdomNet (unless ``odometry`` is false) and the gate
    ``variants`` (those whose weights exist)."""
    cfg = config if config is not None else PipelineConfig()
    paths = paths if paths is not None else ModelPaths()
    stage: dict[str, float] = {}
    t0 = time.perf_counter()
    seq = read_sequence(Path(folder), skip_bad=True)
    streams = _streams(seq)
    stage["read"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    pcfg = cfg.preproc_for(seq.site)
    kept_t, _, _ = check_sequence(seq.gpr.t_ns, seq.gpr.counts, pcfg, drop_bad=True)
    bscan = make_pairs(seq.gpr.t_ns, seq.gpr.counts, pcfg, drop_bad=True)
    emit = emission_stamps(kept_t, pcfg, end_ns=streams.end_ns, idle_check_s=cfg.eval.preproc_idle_check_s)
    stage["preprocess"] = time.perf_counter() - t0
    if emit.size != len(bscan):
        raise EvalError(f"{seq.name}: {emit.size} emission stamps for {len(bscan)} pairs (preprocessing changed?)")

    n = len(bscan)
    prev = np.stack([p.prev for p in bscan]) if n else np.zeros((0, pcfg.rows, pcfg.window_traces), np.float32)
    curr = np.stack([p.curr for p in bscan]) if n else prev
    have_odom, have_gates = paths.available()
    models: dict[str, str] = {}
    thresholds: dict[str, float] = {}
    dist, var = np.full(n, np.nan), np.full(n, np.nan)
    if odometry and have_odom and n:
        from gpr_odom.inference import OdomEstimator

        t0 = time.perf_counter()
        odom = OdomEstimator.from_file(paths.odom_path(), site=seq.site or None, num_threads=cfg.eval.num_threads)
        _check_shape("GPR-OdomNet", (odom.rows, odom.window_traces), prev.shape[1:])
        dist, var = odom.estimate_batch(prev, curr, batch_size=1 if cfg.eval.per_pair_inference else 256)
        models["odom"] = odom.model_id
        stage["odometry"] = time.perf_counter() - t0
    scores: dict[str, np.ndarray] = {}
    salient: dict[str, np.ndarray] = {}
    for variant in (v for v in variants if v in have_gates):
        if not n:
            break
        from gpr_saliency.inference import SaliencyGate

        t0 = time.perf_counter()
        gate = SaliencyGate.from_file(paths.gate_path(variant), variant=variant, threshold=cfg.saliency.threshold,
                                      num_threads=cfg.eval.num_threads)
        _check_shape(f"HVS-Net {variant}", (gate.rows, gate.window_traces), prev.shape[1:])
        one = cfg.eval.per_pair_inference and variant == cfg.eval.gate_variant
        scores[variant], salient[variant] = gate.decide_batch(prev, curr, batch_size=1 if one else 256)
        models[variant] = gate.model_id
        thresholds[variant] = gate.threshold
        key = "saliency" if variant == cfg.eval.gate_variant else "saliency_ablations"
        stage[key] = stage.get(key, 0.0) + time.perf_counter() - t0

    readers: dict[str, np.ndarray] = {}
    if cfg.eval.model_based_reader and n:
        from gpr_odom.focus import FocusConfig, read_pairs

        t0 = time.perf_counter()
        focus = FocusConfig.for_site(seq.site)
        # its own pairs, without the along-track Gaussian: the smoothing blurs the steep limbs of fast motion
        # (docs/DESIGN.md, section 4.5)
        sharp = pcfg.replace(gauss_enabled=False)
        own = make_pairs(seq.gpr.t_ns, seq.gpr.counts, sharp, drop_bad=True) if pcfg.gauss_enabled else bscan
        if [p.t_prev_ns for p in own] != [p.t_prev_ns for p in bscan]:
            raise EvalError(f"{seq.name}: the model-based reader's pairs are not the graph's")
        readers["model_based"], _ = read_pairs(np.stack([p.prev for p in own]), np.stack([p.curr for p in own]),
                                               pcfg.pair_step_traces, focus)
        models["model_based"] = f"focus:{focus.wave_speed_mpns:g}mpns"
        stage["model_based"] = time.perf_counter() - t0
    if "odom" in models and odom.model.cfg.architecture == "paper":  # Table I's row of the paper's architecture
        readers["odomnet_paper"] = dist

    t0 = time.perf_counter()
    t_prev = np.array([p.t_prev_ns for p in bscan], dtype=np.int64)
    t_curr = np.array([p.t_curr_ns for p in bscan], dtype=np.int64)
    process = np.where(emit >= 0, emit + int(round(cfg.eval.gpr_latency_s * 1e9)), emit)
    if cfg.odom.direction_source == "wheel":
        sign = online_directions(t_prev, t_curr, process, streams.wheel_t_ns, streams.wheel_v_mps,
                                 history_s=cfg.odom.wheel_history_s)
    else:
        sign = np.ones(n)
    labels = label_intervals(seq, t_prev, t_curr, cfg.labels)
    table = PairTable(
        pair_index=np.array([p.pair_index for p in bscan], dtype=np.int64), t_prev_ns=t_prev, t_curr_ns=t_curr,
        t_emit_ns=emit, dist_m=dist, variance_m2=var, sign=sign, scores=scores, salient=salient,
        true_m=labels.dist_m, wheel_m=labels.wheel_m, valid=labels.valid, readers=readers,
    )
    ts = seq.total_station
    length = track_length_m(ts.t_ns, ts.pos_m)
    stage["labels"] = time.perf_counter() - t0
    exact_wheel_v, wheel_scale_true = _true_wheel(Path(folder), streams.wheel_t_ns)
    return PreparedSequence(
        name=seq.name, site=seq.site, folder=str(folder), duration_s=_span_s(streams), length_m=length,
        streams=streams, gt_t_ns=ts.t_ns, gt_p_m=ts.pos_m, pairs=table, bscan=bscan, models=models,
        thresholds=thresholds, stage_s=stage, dropped_rows=len(seq.dropped),
        exact_wheel_v_mps=exact_wheel_v, wheel_scale_true=wheel_scale_true,
    )


def _true_wheel(folder: Path, t_ns: np.ndarray) -> tuple[np.ndarray | None, float | None]:
    """From the truth sidecar, read once: the true forward body speed at stamps ``t_ns`` (N,) [m/s] and the wheel's
    true scale, true speed / reading (1 + radius error); (None, None) without a sidecar."""
    from gpr_sim.truth import load_truth, truth_path

    if not truth_path(folder).is_file():
        return None, None
    truth = load_truth(folder)
    v = np.interp(t_ns.astype(np.float64), truth.t_ns.astype(np.float64), truth.v_body_mps[:, 0])
    return v, 1.0 + float(truth.wheel_scale_error)


def _check_shape(what: str, model: tuple[int, int], pairs: tuple[int, ...]) -> None:
    if tuple(model) != tuple(pairs):
        raise ModelsError(f"{what} takes {model[0]} x {model[1]} windows, the preprocessing gives "
                          f"{pairs[0]} x {pairs[1]} (window_traces / resample_rows)")


def mode_unavailable(
    prepared: PreparedSequence, mode: str, gate_variant: str, *, gpr_source: str = "network"
) -> str | None:
    """Why a mode cannot run on this sequence (missing weights, no pairs), or None."""
    if mode == "imu_we":
        return None
    if mode == "imu_we_exact_wheel":
        return None if prepared.exact_wheel_v_mps is not None else "no true wheel speed (not a generated sequence)"
    if mode == "oracle_gpr":
        return None if len(prepared.pairs) else "no B-scan pairs"
    if "odom" not in prepared.models and gpr_source == "network":
        return "no GPR-OdomNet weights" if len(prepared.pairs) else "no B-scan pairs"
    if mode == "intermittent" and gate_variant not in prepared.models:
        return f"no HVS-Net weights for the {gate_variant} gate"
    return None


def fused_pairs(prepared: PreparedSequence, config: PipelineConfig) -> PairTable:
    """The pair table whose distances the GPR modes fuse (``EvalConfig.gpr_source``): the network's, or (analysis
    only) the oracle's or the ideal reader's, which the result's table then holds too."""
    ev = config.eval
    if ev.gpr_source == "oracle":
        return oracle_pairs(prepared.pairs, bias=ev.oracle_bias, noise_m=ev.oracle_noise_m, seed=ev.oracle_seed,
                            name=prepared.name, variance=ev.oracle_variance)
    if ev.gpr_source == "ideal":
        return ideal_pairs(prepared.pairs, sequence_truth(prepared.folder),
                           half_window=config.preproc_for(prepared.site).window_traces // 2)
    return prepared.pairs


def evaluate_prepared(
    prepared: PreparedSequence, config: PipelineConfig | None = None, *, modes: tuple[str, ...] = MODES
) -> SequenceResult:
    """Run the fusion modes on a prepared sequence and compute their ATEs."""
    cfg = config if config is not None else PipelineConfig()
    ev = cfg.eval
    results: dict[str, ModeResult] = {}
    skipped: dict[str, str] = {}
    stage = dict(prepared.stage_s)
    table = fused_pairs(prepared, cfg)
    for mode in modes:
        why = mode_unavailable(prepared, mode, ev.gate_variant, gpr_source=ev.gpr_source)
        if why is not None:
            skipped[mode] = why
            continue
        gpr, streams = None, prepared.streams
        if mode == "continuous":
            gpr = observations(table, np.ones(len(table), bool), latency_s=ev.gpr_latency_s)
        elif mode == "intermittent":
            gpr = observations(table, table.salient[ev.gate_variant], latency_s=ev.gpr_latency_s)
        elif mode == "oracle_gpr":
            exact = oracle_pairs(prepared.pairs, bias=0.0, noise_m=0.0, seed=0, name=prepared.name)
            gpr = observations(exact, np.ones(len(exact), bool), latency_s=ev.gpr_latency_s)
        elif mode == "imu_we_exact_wheel":
            streams = dataclasses.replace(streams, wheel_v_mps=prepared.exact_wheel_v_mps)
        run = run_fusion(streams, gpr, cfg.fusion_for(mode), ev)
        stage[f"fusion_{mode}"] = run.wall_s
        t0 = time.perf_counter()
        h = run.final
        ate = position_ate(h.t_ns, h.p_odom_m, prepared.gt_t_ns, prepared.gt_p_m,
                           max_gap_s=ev.max_interp_gap_s, min_matched=ev.min_matched)
        causal = position_ate(run.causal_t_ns, run.causal_p_m, prepared.gt_t_ns, prepared.gt_p_m,
                              max_gap_s=ev.max_interp_gap_s, min_matched=ev.min_matched)
        stage["ate"] = stage.get("ate", 0.0) + time.perf_counter() - t0
        nees = gpr_nees(gpr, run.final, cfg.fusion_for(mode)) if mode in MODES and gpr is not None else np.zeros(0)
        results[mode] = ModeResult(mode, run, ate, causal, 0 if gpr is None else len(gpr), nees)
    return SequenceResult(
        name=prepared.name, site=prepared.site, folder=prepared.folder, duration_s=prepared.duration_s,
        length_m=prepared.length_m, gt_t_ns=prepared.gt_t_ns, gt_p_m=prepared.gt_p_m, pairs=table,
        modes=results, skipped=skipped, models=prepared.models, thresholds=prepared.thresholds, stage_s=stage,
        dropped_rows=prepared.dropped_rows, wheel_scale_true=prepared.wheel_scale_true,
    )


def evaluate_sequence(
    folder: Path | str, config: PipelineConfig | None = None, paths: ModelPaths | None = None,
    *, modes: tuple[str, ...] = MODES,
) -> SequenceResult:
    """`prepare_sequence` then `evaluate_prepared`: one folder, every mode."""
    return evaluate_prepared(prepare_sequence(folder, config, paths), config, modes=modes)
