"""The online check: a sequence's bag through the launched node graph, its /odometry against the offline run.

For each mode the graph gets a parameters file made from the same configs the offline pipeline
used (`graph_params`): the site's preprocessing preset, the gate variant, the odom node's site
and ``gate`` (true only for intermittent fusion), the fusion node's ``use_gpr`` (false for
IMU+WE). `gpr_graph.online.run_online` replays the bag (every node its own process) and records
/odometry; its ATE is computed exactly as the offline one, on the published trajectory, and
set beside the offline published trajectory's ATE (``ate_m_offline``; the offline final
one is ``ate_m_offline_final``).
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import yaml

from gpr_common.errors import GprLocError
from gpr_eval.ate import position_ate
from gpr_eval.errors import EvalError
from gpr_eval.pipeline import ModelPaths, PipelineConfig, SequenceResult
from gpr_odom.config import SITES

TOLERANCE = 0.05


def graph_params(config: PipelineConfig, site: str, mode: str, paths: ModelPaths) -> dict[str, Any]:
    """The graph's parameters document (one ``ros__parameters`` section per node) for one site and mode."""
    gate = config.eval.gate_variant
    saliency = config.saliency.replace(variant=gate, weights=str(paths.gate_path(gate)) if paths.saliency_dir else "")
    odom = config.odom.replace(site=site if site in SITES else "", gate=mode == "intermittent",
                               weights=str(paths.odom) if paths.odom else "")
    sections = {
        "gpr_preproc": config.preproc_for(site),
        "gpr_saliency": saliency,
        "gpr_odom": odom,
        "gpr_fusion": config.fusion.replace(use_gpr=mode != "imu_we"),
    }
    return {node: {"ros__parameters": cfg.to_mapping()} for node, cfg in sections.items()}


def write_graph_params(path: Path, config: PipelineConfig, site: str, mode: str, paths: ModelPaths) -> Path:
    """`graph_params` as a ROS 2 ``--params-file`` YAML (checked by `gpr_graph.params.load_params_file`)."""
    from gpr_graph.params import load_params_file

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    header = f"# gpr-loc evaluate --online: site {site}, mode {mode} (generated)\n"
    path.write_text(header + yaml.safe_dump(graph_params(config, site, mode, paths), sort_keys=False))
    load_params_file(path)
    return path


def online_check(
    offline: SequenceResult,
    config: PipelineConfig,
    paths: ModelPaths,
    *,
    work_dir: Path,
    modes: tuple[str, ...],
    rate: float = 1.0,
    log=print,  # noqa: ANN001 - a print-like callable
) -> list[dict[str, Any]]:
    """Run the modes of one evaluated sequence through the graph; one ``online`` entry per mode."""
    from bag_convert.convert import convert_sequence
    from bag_convert.tum import topic_poses
    from gpr_graph.online import run_online

    work_dir = Path(work_dir)
    bag = work_dir / f"{offline.name}_bag"
    if not (bag / "metadata.yaml").is_file():
        log(f"converting {offline.name} to a bag ...")
        convert_sequence(Path(offline.folder), bag, skip_bad=True, overwrite=bag.exists(), progress=False)
    entries = []
    ev = config.eval
    for mode in modes:
        if mode not in offline.modes:
            raise EvalError(f"{offline.name}: mode {mode} did not run offline ({offline.skipped.get(mode, '?')}); "
                            "nothing to compare the online run with")
        run_dir = work_dir / offline.name / mode
        if run_dir.exists():
            shutil.rmtree(run_dir)
        params = write_graph_params(run_dir / "params.yaml", config, offline.site, mode, paths)
        log(f"online: {offline.name} {mode} at {rate:g}x through the node graph ...")
        try:
            run = run_online(bag, run_dir, params=params, rate=rate)
        except GprLocError as exc:
            log(f"online: {offline.name} {mode} failed: {exc}")
            entries.append({"sequence": offline.name, "site": offline.site, "mode": mode, "rate": float(rate),
                            "error": str(exc), "within_5pct": False})
            continue
        t_ns, p_m, _ = topic_poses(run.record_bag, "/odometry")
        online = position_ate(t_ns, p_m, offline.gt_t_ns, offline.gt_p_m, max_gap_s=ev.max_interp_gap_s,
                              min_matched=ev.min_matched)
        off = offline.modes[mode]
        diff = (online.ate_m - off.ate_causal.ate_m) / off.ate_causal.ate_m if off.ate_causal.ate_m else float("nan")
        entries.append({
            "sequence": offline.name,
            "site": offline.site,
            "mode": mode,
            "rate": float(rate),
            "ate_m_online": _finite(online.ate_m),
            "ate_m_offline": _finite(off.ate_causal.ate_m),
            "ate_m_offline_final": _finite(off.ate.ate_m),
            "relative_difference": _finite(diff),
            "within_5pct": bool(abs(diff) <= TOLERANCE) if diff == diff else False,
            "odometry_messages_online": int(t_ns.size),
            "odometry_messages_offline": int(off.run.causal_t_ns.size),
            "recorded_bag": str(run.record_bag),
            **({"warning": run.stop_warning} if run.stop_warning else {}),
        })
        if run.stop_warning:
            log(f"online: {offline.name} {mode}: warning: {run.stop_warning}")
    return entries


def _finite(x: float) -> float | None:
    return None if x != x or x in (float("inf"), float("-inf")) else round(float(x), 6)
