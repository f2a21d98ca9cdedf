"""The timing benchmarks of the graph's components, one module per stage, run by `gpr-loc bench --stage NAME`.

    from gpr_eval.stages import StageOptions, run_stage
    figures = run_stage("fusion", StageOptions(minutes=1.0))   # prints its table, returns a JSON-ready dict

Each module has ``DEFAULT_REPEATS`` and ``run(options, say) -> dict``: it generates its own input (fixed seeds),
times it with `gpr_eval.timing`, tells ``say`` its table and target verdicts, and returns its figures, among
them ``targets`` (name -> `gpr_eval.timing.verdict`). Stages are imported only when run.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: stage name -> what it times (the module is gpr_eval.stages.<name>).
STAGES: dict[str, str] = {
    "preproc": "gpr_preproc: the streaming core per trace and the batch chain on a generated sequence",
    "saliency": "HVS-Net (every variant): SaliencyGate.decide per B-scan pair on one thread",
    "odom": "GPR-OdomNet: OdomEstimator.estimate per B-scan pair on one thread (and optionally a training step)",
    "fusion": "FusionEstimator update time over a long generated cart run, pinned to one core",
    "batch": "the batch solve of a whole run: gtsam's optimizer (1 iteration) against gpr_fusion.batch",
    "bag_convert": "CMU-GPR CSV folder -> rosbag2: messages per second of the whole conversion",
    "simulate": "the generator: simulate and write a sequence per site (optionally the whole public benchmark)",
}


@dataclass(frozen=True)
class StageOptions:
    """What the stages may be told; each reads the fields it needs (the rest keep their defaults).

    ``repeats`` None: each stage's ``DEFAULT_REPEATS``. ``duration_s`` [s]: the generated sequence of preproc, batch,
    bag_convert and simulate; ``minutes`` [min]: fusion's run; ``pairs``: saliency's and odom's pairs per repeat;
    ``fusion_set``: ``FIELD=VALUE`` items over `FusionConfig` (values read as YAML); ``no_gpr``: fusion without GPR;
    ``paced``: fusion fed at its real rate; ``cpu``: fusion's core (None: the last allowed); ``odom_weights`` /
    ``saliency_weights_dir``: None = shipped; ``storage``: bag_convert's; ``train_threads``: odom also times a
    training step per thread count; ``whole_benchmark``: simulate also generates the whole public benchmark once.
    """

    repeats: int | None = None
    duration_s: float = 180.0
    minutes: float = 30.0
    pairs: int = 200
    fusion_set: tuple[str, ...] = ()
    no_gpr: bool = False
    paced: bool = False
    cpu: int | None = None
    odom_weights: Path | None = None
    saliency_weights_dir: Path | None = None
    storage: str = "mcap"
    train_threads: tuple[int, ...] = ()
    whole_benchmark: bool = False

    def repeats_or(self, default: int) -> int:
        """``repeats``, or the stage's ``default`` when not given."""
        return self.repeats if self.repeats is not None else default


def run_stage(name: str, options: StageOptions, say: Callable[[str], None] = print) -> dict[str, Any]:
    """Run one stage (a key of `STAGES`); returns its figures."""
    if name not in STAGES:
        raise KeyError(f"unknown stage {name!r} (known: {', '.join(STAGES)})")
    module = importlib.import_module(f"gpr_eval.stages.{name}")
    return module.run(options, say)
