"""Small models, weights files and sequences for the gpr_odom tests (generated, never stored)."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from gpr_odom.config import ModelConfig
from gpr_odom.model import GprOdomNet
from gpr_odom.weights import save_weights


@pytest.fixture(autouse=True)
def _single_torch_thread(one_torch_thread):
    """Every test of this folder on one torch thread (see `one_torch_thread`)."""


@pytest.fixture(params=["block", "paper"])
def small_cfg(request) -> ModelConfig:
    """A model small enough to train in a second, of each architecture: 64 x 16 windows, 4-8-8-8
    channels, no dropout (block: pairs 4 traces apart, 32 squared-time rows up to 10 ns)."""
    return ModelConfig(architecture=request.param, rows=64, window_traces=16, depth_pool=2, channels=(4, 8, 8, 8),
                       fc_hidden=16, dropout=0.0, step_traces=4, tau_rows=32, t_max_ns=10.0)


def write_weights(path: Path, cfg: ModelConfig | None = None, *, seed: int = 0) -> Path:
    """An untrained, seeded GPR-OdomNet saved with a manifest; returns the .pt path."""
    torch.manual_seed(seed)
    model = GprOdomNet(cfg)
    model.set_label_stats(0.2, 0.1)
    variance = {"": [4e-4, 0.05], "nsh_b": [1e-4, 0.02]}
    save_weights(path, model, {"variance_model": variance, "git_commit": "test"})
    return path


@pytest.fixture
def weights_writer():
    """The `write_weights` function."""
    return write_weights


@pytest.fixture
def tiny_weights(tmp_path: Path) -> Path:
    """Weights of an untrained default-size model (201 x 64 windows) in tmp_path."""
    return write_weights(tmp_path / "w" / "odomnet.pt")
