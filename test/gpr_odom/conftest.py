"""Small models, weights files and sequences for the gpr_odom tests (generated, never stored)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from gpr_odom.config import ModelConfig
from gpr_odom.model import GprOdomNet
from gpr_odom.weights import save_weights
from gpr_sim.radar import ANTENNA_SEP_M, ricker

T_TX_NS = 1.5  # the transmit time in a preprocessed window: FocusConfig.time_zero_row (7.5) * 0.2 ns


@pytest.fixture(autouse=True)
def _single_torch_thread(one_torch_thread):
    """Every test of this folder on one torch thread (see `one_torch_thread`)."""


@pytest.fixture(params=["block", "paper", "paper_dip"])
def small_cfg(request) -> ModelConfig:
    """A model small enough to train in a second, of each architecture (paper_dip: paper with the dip spectrum):
    64 x 16 windows, 4-8-8-8 channels, no dropout (block and dip spectrum: pairs 4 traces apart, rows up to 10 ns;
    block: 32 squared-time rows)."""
    architecture, _, dip = request.param.partition("_")
    return ModelConfig(architecture=architecture, rows=64, window_traces=16, depth_pool=2, channels=(4, 8, 8, 8),
                       fc_hidden=16, dropout=0.0, step_traces=4, tau_rows=32, t_max_ns=10.0, dip_spectrum=bool(dip))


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


def point_reflector_block(
    rng: np.random.Generator, delta_m: float, *, n_traces: int = 72, n_points: int = 8, noise: float = 0.05,
    wave_speed_mpns: float = 0.104,
) -> np.ndarray:
    """``(201, n_traces)``: point reflectors at 0.1-0.6 m depth passed at ``delta_m`` per trace in ground of
    ``wave_speed_mpns``, as the generator renders them (Ricker echoes at two-way times 2 sqrt(d^2 + x^2 +
    (sep/2)^2) / v, beam pattern, spherical spreading), plus white noise relative to the strongest echo."""
    x = np.arange(n_traces) * delta_m
    t_ns = np.arange(201) * 0.2
    img = np.zeros((201, n_traces))
    for _ in range(n_points):
        x_r, depth = rng.uniform(x[0], x[-1]), rng.uniform(0.1, 0.6)
        r = np.sqrt(depth**2 + (x - x_r) ** 2 + (ANTENNA_SEP_M / 2) ** 2)
        beam = np.exp(-((np.arctan2(np.abs(x - x_r), depth) / np.radians(55.0)) ** 2))
        img += beam * ricker(t_ns[:, None] - (T_TX_NS + 2.0 * r / wave_speed_mpns)) / r
    img /= np.abs(img).max()
    return img + noise * rng.normal(size=img.shape)


@pytest.fixture
def point_reflectors():
    """The `point_reflector_block` function."""
    return point_reflector_block
