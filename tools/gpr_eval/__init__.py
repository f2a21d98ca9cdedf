"""gpr_eval: the offline pipeline (the graph's cores in-process) and the evaluation of its trajectories.

    from gpr_eval import PipelineConfig, evaluate_sequence, weighted_ate
    result = evaluate_sequence("data/benchmark/1603548316-215059637-nsh_h-cmu-gpr")
    result.modes["intermittent"].ate.ate_m      # ATE [m] of the final trajectory

Modules: `pipeline` (one folder, three modes), `feed` (what the fusion node receives, and
when), `pairs` (B-scan pairs: emission, direction, GPR observations), `ate` (ATE, Weighted-ATE,
track length), `report` (results.json, markdown tables), `plots`, `batch` (many folders in
worker processes), `online_check` (the same sequence through the launched graph), `sweep` (the
wheel sweep), `consistency` (GPR NEES), `trajectories` (lateral steps, TUM files), `bench` (the
pipeline's and the graph's speed), `timing` and `stages` (the components' timing benchmarks).
No module here imports rclpy.
"""

from gpr_eval.ate import AteResult, position_ate, track_length_m, weighted_ate
from gpr_eval.config import GATE_VARIANTS, MODES, EvalConfig
from gpr_eval.errors import EvalError, ModelsError, ResultsError, SequenceError, TrajectoryError
from gpr_eval.pipeline import (
    ModelPaths,
    ModeResult,
    PipelineConfig,
    PreparedSequence,
    SequenceResult,
    evaluate_prepared,
    evaluate_sequence,
    prepare_sequence,
)

__all__ = [
    "GATE_VARIANTS",
    "MODES",
    "AteResult",
    "EvalConfig",
    "EvalError",
    "ModeResult",
    "ModelPaths",
    "ModelsError",
    "PipelineConfig",
    "PreparedSequence",
    "ResultsError",
    "SequenceError",
    "SequenceResult",
    "TrajectoryError",
    "evaluate_prepared",
    "evaluate_sequence",
    "position_ate",
    "prepare_sequence",
    "track_length_m",
    "weighted_ate",
]
