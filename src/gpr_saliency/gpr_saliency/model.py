"""HVS-Net: does a B-scan pair carry enough subsurface structure for a reliable displacement?

Three parallel branches look at both windows of the pair (two input channels) with differently
shaped kernels: horizontal ``1 x n`` (along the track: layers, ringing bands, the flanks of
wide hyperbolas), vertical ``n x 1`` (along depth: the wavelet of one echo) and standard
``n x n`` (hyperbola apexes, local texture). Their maps are concatenated along the channels,
fused by a 3x3 convolution, pooled and fed to a binary head (logit of "salient").

The ablations HV, HS and VS (one branch left out) are the ``variant`` of the same class: the
remaining branches are identical, only the fusion convolution sees fewer channels.
"""

from __future__ import annotations

import torch
from torch import nn

from gpr_common.nn import MaxPool2x2
from gpr_saliency.config import HvsModelConfig
from gpr_saliency.errors import SaliencyInputError

_EPS = 1e-12

#: Branch letter -> (kernel height, kernel width) as a function of n.
BRANCH_KERNELS = {
    "h": lambda n: (1, n),
    "v": lambda n: (n, 1),
    "s": lambda n: (n, n),
}


def normalise(x: torch.Tensor) -> torch.Tensor:
    """Each window ``(B, R, W)`` scaled to unit RMS (an all-zero window stays zero).

    The same scaling GPR-OdomNet applies on entry, so both networks see the same picture.
    """
    return x * torch.rsqrt(x.square().mean(dim=(-2, -1), keepdim=True) + _EPS)


class Branch(nn.Module):
    """Conv layers of one kernel shape, each: conv ('same' padding), batch norm, ReLU, 2x2 max pool.

    Shape:
        in ``(B, C_in, H, W)`` -> out ``(B, C, H // 2^L, W // 2^L)``, C the last of `channels`,
        L the number of layers.
    """

    def __init__(self, c_in: int, channels: tuple[int, ...], kernel: tuple[int, int]) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        pad = (kernel[0] // 2, kernel[1] // 2)
        for c_out in channels:
            layers += [
                nn.Conv2d(c_in, c_out, kernel, padding=pad, bias=False),
                nn.BatchNorm2d(c_out),
                nn.ReLU(),
                MaxPool2x2(),
            ]
            c_in = c_out
        self.body = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.body(x)


def row_whitening(prev: torch.Tensor, curr: torch.Tensor, *, floor: float = 0.2) -> torch.Tensor:
    """(B, R, 1) weights: 1 / each row's white-noise level in the pair ``prev``, ``curr`` (B, R, W), from the
    median absolute second difference along the track over both windows, floored at ``floor`` x the median row."""
    d2 = torch.cat([x[..., 2:] - 2.0 * x[..., 1:-1] + x[..., :-2] for x in (prev, curr)], dim=-1)
    sigma = d2.abs().median(dim=-1).values
    sigma = torch.maximum(sigma, floor * sigma.median(dim=-1, keepdim=True).values + 1e-12)
    return (1.0 / sigma)[..., None]


class HvsNet(nn.Module):
    """HVS-Net (or one of its ablations): the logit of "this pair is salient".

    Shape:
        prev, curr: ``(B, R, W)`` float windows, rows depth, columns traces (oldest first),
        R = ``cfg.rows``, W = ``cfg.window_traces``; any amplitude scale (with ``cfg.whiten_rows``
        both windows' rows are first weighted by `row_whitening` of the pair, so a gain per row such
        as the SEC gain drops out; then each window is normalised to unit RMS).
        output: ``(B,)`` logits; ``sigmoid`` gives the score in [0, 1].

    Internals for the defaults (R 201, W 64, depth pool 4, trace pool 2, n 5, branches 8-16,
    fusion 32): input (B, 2, 50, 32) -> each branch (B, 16, 12, 8) -> concat (B, 16 * branches,
    12, 8) -> fusion 3x3 (B, 32, 12, 8) -> global mean and max (B, 64) -> 32 -> 1.
    Parameters (`parameter_count`): HVS 21,185; HV 12,929; HS 15,809; VS 15,809.
    Multiply-adds per pair: HVS 4.0 M (the standard branch 1.9 M, the fusion 1.3 M).
    """

    def __init__(self, cfg: HvsModelConfig | None = None) -> None:
        super().__init__()
        self.cfg = cfg if cfg is not None else HvsModelConfig()
        n = self.cfg.kernel
        self.branch_names = tuple(self.cfg.variant)
        self.branches = nn.ModuleList(
            [Branch(2, self.cfg.branch_channels, BRANCH_KERNELS[b](n)) for b in self.branch_names]
        )
        c_cat = self.cfg.branch_channels[-1] * len(self.branch_names)
        c_f = self.cfg.fusion_channels
        self.fusion = nn.Sequential(
            nn.Conv2d(c_cat, c_f, 3, padding=1, bias=False), nn.BatchNorm2d(c_f), nn.ReLU()
        )
        self.head = nn.Sequential(
            nn.Linear(2 * c_f, self.cfg.fc_hidden),
            nn.ReLU(),
            nn.Dropout(self.cfg.dropout),
            nn.Linear(self.cfg.fc_hidden, 1),
        )

    @property
    def variant(self) -> str:
        return self.cfg.variant

    def check_input(self, prev: torch.Tensor, curr: torch.Tensor) -> None:
        """SaliencyInputError unless prev and curr are (B, R, W) float tensors of the model's R and W."""
        want = (self.cfg.rows, self.cfg.window_traces)
        for name, x in (("prev", prev), ("curr", curr)):
            if not isinstance(x, torch.Tensor) or not x.is_floating_point():
                raise SaliencyInputError(f"HvsNet: {name} must be a float tensor, got {type(x).__name__}")
            if x.ndim != 3 or tuple(x.shape[1:]) != want:
                raise SaliencyInputError(
                    f"HvsNet: {name} must have shape (B, {want[0]}, {want[1]}), got {tuple(x.shape)}"
                )
        if prev.shape[0] != curr.shape[0]:
            raise SaliencyInputError(f"HvsNet: prev has {prev.shape[0]} windows, curr {curr.shape[0]}")

    def inputs(self, prev: torch.Tensor, curr: torch.Tensor) -> torch.Tensor:
        """The two normalised windows, average-pooled, as channels: ``(B, 2, R // p_depth, W // p_trace)``."""
        if self.cfg.whiten_rows:
            w = row_whitening(prev, curr)
            prev, curr = prev * w, curr * w
        x = torch.stack([normalise(prev), normalise(curr)], dim=1)
        return nn.functional.avg_pool2d(x, (self.cfg.depth_pool, self.cfg.trace_pool))

    def forward(self, prev: torch.Tensor, curr: torch.Tensor) -> torch.Tensor:
        self.check_input(prev, curr)
        x = self.inputs(prev, curr)
        f = self.fusion(torch.cat([branch(x) for branch in self.branches], dim=1))
        pooled = torch.cat([f.mean(dim=(2, 3)), f.amax(dim=(2, 3))], dim=1)
        return self.head(pooled)[:, 0]


def parameter_count(model: nn.Module) -> int:
    """Number of learned parameters."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)
