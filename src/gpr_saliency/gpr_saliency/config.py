"""Configuration of the saliency gate (HVS-Net inference)."""

from __future__ import annotations

from dataclasses import dataclass

from gpr_common.config import Config, param


@dataclass(frozen=True)
class SaliencyConfig(Config):
    """What the gpr_saliency node needs to decide, per B-scan pair, whether it is salient."""

    component = "gpr_saliency"

    weights: str = param("", "HVS-Net weights file (.pt with manifest); empty = the shipped weights")
    variant: str = param("hvs", "branches of HVS-Net to use", choices=("hvs", "hv", "hs", "vs"))
    threshold: float = param(
        -1.0, "decision threshold on the salient score; -1 = the one chosen on validation (manifest)",
        lo=-1.0, hi=1.0,
    )
    num_threads: int = param(1, "torch intra-op threads", unit="threads", lo=1, hi=16)
