"""Network layers and pair operations both GPR networks (GPR-OdomNet, HVS-Net) use. Imports torch: only the
networks import it."""

from __future__ import annotations

import torch
from torch import nn


class MaxPool2x2(nn.Module):
    """2x2 max pool (stride 2, odd edges dropped), the same result as ``nn.MaxPool2d(2)``.

    Without gradients it is the max of four strided views, several times faster on CPU for these
    small maps than torch's kernel; with gradients torch's kernel (its backward is the fast one).

    Shape:
        in ``(B, C, H, W)`` -> out ``(B, C, H // 2, W // 2)``.
    """

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if torch.is_grad_enabled() and x.requires_grad:
            return nn.functional.max_pool2d(x, 2)
        h, w = x.shape[2] // 2 * 2, x.shape[3] // 2 * 2
        x = x[:, :, :h, :w]
        return torch.maximum(
            torch.maximum(x[:, :, 0::2, 0::2], x[:, :, 1::2, 0::2]),
            torch.maximum(x[:, :, 0::2, 1::2], x[:, :, 1::2, 1::2]),
        )


def mirror_pair(prev: torch.Tensor, curr: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The mirror image of B-scan pairs: the pair's block reversed along the track, i.e. the same ground passed
    backwards over the same distance: ``curr`` reversed becomes the first window, ``prev`` reversed the second.

    Shape: prev, curr ``(..., R, W)`` -> the mirrored prev, curr ``(..., R, W)``.
    """
    return curr.flip(-1), prev.flip(-1)
