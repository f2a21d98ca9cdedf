"""Short generated sequences and seeded, untrained network weights for the gpr_eval tests (never stored)."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from gpr_eval.pipeline import ModelPaths


def write_random_weights(folder: Path, *, seed: int = 0, thresholds: dict[str, float] | None = None) -> ModelPaths:
    """Untrained GPR-OdomNet and HVS-Net variants (default sizes: they take the pipeline's pairs).

    An untrained gate's scores sit in a narrow band of its own, so ``thresholds`` (variant ->
    threshold, default 0.5) lets a test put each one inside that band.
    """
    from gpr_odom.model import GprOdomNet
    from gpr_odom.weights import save_weights as save_odom
    from gpr_saliency.config import VARIANTS, HvsModelConfig
    from gpr_saliency.model import HvsNet
    from gpr_saliency.weights import save_weights as save_gate

    torch.manual_seed(seed)
    odom = GprOdomNet()
    odom.set_label_stats(0.2, 0.05)
    variance = {"": [4e-4, 0.05], "gates_g": [4e-4, 0.05], "nsh_b": [4e-4, 0.05], "nsh_h": [4e-4, 0.05]}
    save_odom(folder / "odomnet.pt", odom, {"variance_model": variance, "git_commit": "test"})
    for variant in VARIANTS:
        torch.manual_seed(seed + 1)
        save_gate(folder / "gates" / f"{variant}.pt", HvsNet(HvsModelConfig(variant=variant)),
                  {"decision_threshold": float((thresholds or {}).get(variant, 0.5)), "git_commit": "test"})
    return ModelPaths(odom=folder / "odomnet.pt", saliency_dir=folder / "gates")


@pytest.fixture(scope="session")
def random_models(tmp_path_factory: pytest.TempPathFactory, short_sequence: Path) -> ModelPaths:
    """Seeded untrained weights for the odometry network and the four gates; each gate's threshold
    is the median of its scores on `short_sequence`, so it keeps about half of its pairs."""
    import numpy as np

    from gpr_eval.pipeline import prepare_sequence

    before = torch.get_num_threads()
    folder = tmp_path_factory.mktemp("weights")
    scores = prepare_sequence(short_sequence, None, write_random_weights(folder)).pairs.scores
    paths = write_random_weights(folder, thresholds={v: float(np.median(s)) for v, s in scores.items()})
    torch.set_num_threads(before)
    return paths


@pytest.fixture(scope="session")
def short_sequence(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """40 s of nsh_h from the generator (CMU-GPR folder with its truth sidecar)."""
    from gpr_sim import SimConfig, simulate_to

    return simulate_to(tmp_path_factory.mktemp("data"), SimConfig(site="nsh_h", seed=5, duration_s=40.0))


@pytest.fixture(scope="session")
def evaluated(short_sequence: Path, random_models: ModelPaths):
    """The short sequence through the whole offline pipeline, every mode (about 5 s)."""
    from gpr_eval.pipeline import PipelineConfig, evaluate_sequence

    return evaluate_sequence(short_sequence, PipelineConfig(), random_models)
