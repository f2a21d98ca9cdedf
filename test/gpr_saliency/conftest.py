"""Small models, weights files and B-scan pairs for the gpr_saliency tests (generated, never stored)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from gpr_saliency.config import HvsModelConfig
from gpr_saliency.model import HvsNet
from gpr_saliency.weights import save_weights


@pytest.fixture(autouse=True)
def _single_torch_thread(one_torch_thread):
    """Every test of this folder on one torch thread (see `one_torch_thread`)."""


@pytest.fixture
def small_cfg() -> HvsModelConfig:
    """A model small enough to train in a second: 32 x 16 windows, 3-px kernels, 4-4 channels, no dropout."""
    return HvsModelConfig(
        rows=32,
        window_traces=16,
        depth_pool=2,
        trace_pool=1,
        kernel=3,
        branch_channels=(4, 4),
        fusion_channels=8,
        fc_hidden=8,
        dropout=0.0,
    )


def write_weights(
    path: Path, cfg: HvsModelConfig | None = None, *, threshold: float = 0.5, seed: int = 0
) -> Path:
    """An untrained, seeded HVS-Net saved with a manifest; returns the .pt path."""
    torch.manual_seed(seed)
    model = HvsNet(cfg)
    save_weights(
        path,
        model,
        {"decision_threshold": float(threshold), "git_commit": "test", "label_config": {"max_error_m": 0.02}},
    )
    return path


@pytest.fixture
def weights_writer():
    """The `write_weights` function."""
    return write_weights


def ricker(t: np.ndarray, f: float = 0.1) -> np.ndarray:
    a = (np.pi * f * t) ** 2
    return (1.0 - 2.0 * a) * np.exp(-a)


def pair_windows(
    n: int, rows: int, cols: int, *, structured: np.ndarray, seed: int = 0, shift: int = 2
) -> tuple[np.ndarray, np.ndarray]:
    """n pairs ``(n, rows, cols)`` float32: every window has an airwave band and white noise; the
    pairs where ``structured`` (n,) holds also have diffraction hyperbolas, seen ``shift`` traces
    apart in prev and curr (the cart moved)."""
    rng = np.random.default_rng(seed)
    r = np.arange(rows, dtype=np.float64)[:, None]
    c = np.arange(cols + shift, dtype=np.float64)[None, :]
    prev, curr = [], []
    for i in range(n):
        img = np.repeat(3.0 * ricker(r - 3.0), cols + shift, axis=1)
        if structured[i]:
            for _ in range(3):
                c0, d = rng.uniform(0, cols + shift), rng.uniform(0.3 * rows, 0.8 * rows)
                img = img + 2.0 * ricker(r - np.sqrt(d**2 + (2.0 * (c - c0)) ** 2))
        img = img + rng.normal(0.0, 0.3, img.shape)
        prev.append(img[:, :cols])
        curr.append(img[:, shift:])
    return np.asarray(prev, np.float32), np.asarray(curr, np.float32)


@pytest.fixture
def make_pairs_windows():
    """The `pair_windows` factory."""
    return pair_windows
