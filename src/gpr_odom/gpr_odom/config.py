"""Configuration of GPR odometry (GPR-OdomNet inference and the velocity observation)."""

from __future__ import annotations

from dataclasses import dataclass

from gpr_common.config import Config, param


@dataclass(frozen=True)
class OdomConfig(Config):
    """What the gpr_odom node needs to turn gated B-scan pairs into forward-velocity observations."""

    component = "gpr_odom"

    weights: str = param("", "GPR-OdomNet weights file (.pt with manifest); empty = the shipped weights")
    gate: bool = param(
        True, "estimate only pairs HVS-Net marked salient (intermittent fusion); false = every pair (continuous)"
    )
    match_buffer: int = param(
        64, "pairs and decisions waiting for their partner, by pair index; older ones are dropped and counted",
        unit="entries", lo=1, hi=10000,
    )
    num_threads: int = param(1, "torch intra-op threads", unit="threads", lo=1, hi=16)
    frame_id: str = param("base_link", "frame of the published velocity (body frame, REP-105)")
