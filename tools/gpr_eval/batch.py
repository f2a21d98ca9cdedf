"""Many sequences: each one prepared, evaluated in every mode and plotted, in worker processes.

A sequence is one job (`evaluate_job`); with ``jobs > 1`` the jobs run in that many spawned
processes (a clean interpreter each: no forked torch or gtsam state) and every worker uses
``num_threads`` torch threads (1 by default), so the numbers do not depend on ``jobs``.
Results come back in the order of the folders.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from pathlib import Path

from gpr_eval.config import MODES
from gpr_eval.pipeline import ModelPaths, PipelineConfig, SequenceResult, evaluate_prepared, prepare_sequence
from gpr_training.jobs import run_jobs


def evaluate_job(
    folder: Path, config: PipelineConfig, paths: ModelPaths, modes: tuple[str, ...], plot_dir: Path | None
) -> SequenceResult:
    """One sequence: prepare, run the modes, write its plots into ``plot_dir`` (None: no plots)."""
    cpu0 = time.process_time()
    prepared = prepare_sequence(folder, config, paths)
    result = evaluate_prepared(prepared, config, modes=modes)
    if plot_dir is not None:
        from gpr_eval import plots

        gate = config.eval.gate_variant
        plots.plot_trajectories(result, plot_dir)
        plots.plot_ate_over_time(result, plot_dir, gate_variant=gate)
        plots.plot_gate_pairs(result, prepared.bscan, plot_dir, gate_variant=gate, n=config.eval.plot_pairs)
    return dataclasses.replace(result, cpu_s=time.process_time() - cpu0)


def evaluate_folders(
    folders: Sequence[Path],
    config: PipelineConfig | None = None,
    paths: ModelPaths | None = None,
    *,
    modes: tuple[str, ...] = MODES,
    jobs: int = 1,
    plot_dir: Path | None = None,
    progress: bool = True,
) -> list[SequenceResult]:
    """`evaluate_job` for every folder, ``jobs`` at a time, with a progress bar over sequences."""
    config = config if config is not None else PipelineConfig()
    paths = paths if paths is not None else ModelPaths()
    folders = [Path(f) for f in folders]
    return run_jobs(evaluate_job, [(f, config, paths, modes, plot_dir) for f in folders],
                    names=[f.name for f in folders], jobs=jobs, progress=progress, desc="sequences")


def run_seconds(results: Sequence[SequenceResult]) -> tuple[float, float, dict[str, float]]:
    """Seconds of data and of worker CPU over the results, and each stage's wall seconds summed."""
    stages: dict[str, float] = {}
    for r in results:
        for k, v in r.stage_s.items():
            stages[k] = stages.get(k, 0.0) + v
    return sum(r.duration_s for r in results), sum(r.cpu_s for r in results), stages
