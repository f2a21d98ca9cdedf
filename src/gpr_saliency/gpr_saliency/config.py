"""Configurations of the saliency gate at run time: the node and the network.

- `SaliencyConfig` (component ``gpr_saliency``): the node's ROS parameters.
- `HvsModelConfig` (``gpr_saliency_model``): the architecture of HVS-Net and its ablations;
  stored in the weights manifest.

The label rule's and the training run's configurations are offline: `gpr_training.saliency.config`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from gpr_common.config import Config, param
from gpr_common.errors import ConfigError

#: The variants of HVS-Net: the branches they keep (h = horizontal 1xn, v = vertical nx1, s = standard nxn).
VARIANTS = ("hvs", "hv", "hs", "vs")


@dataclass(frozen=True)
class SaliencyConfig(Config):
    """What the gpr_saliency node needs to decide, per B-scan pair, whether it is salient."""

    component: ClassVar[str] = "gpr_saliency"

    weights: str = param("", "HVS-Net weights file (.pt with manifest); empty = the shipped weights")
    variant: str = param("hvs", "branches of HVS-Net to use", choices=VARIANTS)
    threshold: float = param(
        -1.0,
        "decision threshold on the salient score; -1 = the one chosen on validation (manifest)",
        lo=-1.0,
        hi=1.0,
    )
    num_threads: int = param(1, "torch intra-op threads", unit="threads", lo=1, hi=16)


@dataclass(frozen=True)
class HvsModelConfig(Config):
    """The architecture of HVS-Net (see `gpr_saliency.model.HvsNet`)."""

    component: ClassVar[str] = "gpr_saliency_model"

    rows: int = param(201, "depth rows R of an input window", unit="rows", lo=8, hi=4096)
    window_traces: int = param(64, "traces W of an input window", unit="traces", lo=8, hi=1024)
    depth_pool: int = param(4, "average pooling of the rows before the branches", unit="rows", lo=1, hi=16)
    trace_pool: int = param(2, "average pooling of the traces before the branches", unit="traces", lo=1, hi=8)
    variant: str = param(
        "hvs", "branches kept: h = horizontal 1xn, v = vertical nx1, s = standard nxn", choices=VARIANTS
    )
    kernel: int = param(5, "n, the kernel length of every branch (odd)", unit="px", lo=1, hi=15)
    branch_channels: tuple[int, ...] = param(
        (8, 16),
        "output channels of each branch's conv layers (each followed by a 2x2 max pool)",
        unit="channels",
        lo=1,
        hi=256,
    )
    fusion_channels: int = param(
        32, "output channels of the 3x3 fusion convolution", unit="channels", lo=1, hi=512
    )
    fc_hidden: int = param(32, "width of the hidden layer of the binary head", unit="units", lo=2, hi=1024)
    dropout: float = param(0.2, "dropout before the head's output layer", lo=0.0, hi=0.9)
    whiten_rows: bool = param(
        True, "divide each row of a pair by its noise level in that pair (robust second differences along the "
        "track, over both windows; floored at 0.2 of the median row) before the unit-RMS scaling: the SEC gain "
        "lifts the deep noise many times over, and unweighted it fills the window",
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.kernel % 2 == 0:
            raise ConfigError(f"{self.component}.kernel: {self.kernel} must be odd ('same' padding)")
        if not self.branch_channels:
            raise ConfigError(f"{self.component}.branch_channels: need at least one layer")
        h, w = self.rows // self.depth_pool, self.window_traces // self.trace_pool
        shrink = 2 ** len(self.branch_channels)
        if h < shrink or w < shrink:
            raise ConfigError(
                f"{self.component}: a {self.rows}x{self.window_traces} window pooled by {self.depth_pool} "
                "is too "
                f"small for {len(self.branch_channels)} pooling layers"
            )
