"""GPR attachment: GPR observations waiting for their keyframe interval, and their factors.

A GPR observation's factor constrains the forward speed interpolated at its midpoint t_mid between the keyframes
of the interval t_(k-1) < t_mid <= t_k, nothing else; an interval without an observation gets none (no
interpolation across GPR gaps). An observation waits until a keyframe at or after its midpoint exists and goes
into the graph at the next block-boundary update if both keyframes of its interval are still in the window after
that update's marginalisation; otherwise it is too late. Block boundaries only: there the smoother passes its own
ordering constraints, so iSAM2 does not pull old GPR keyframes up to the root (docs/DESIGN.md, sections 2.7 and 4.8).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import gtsam
from gtsam.symbol_shorthand import V, X

from gpr_fusion.config import FusionConfig
from gpr_fusion.factors import gpr_speed_factor, interpolation_alpha


@dataclass(frozen=True)
class GprObservation:
    """A forward body speed [m/s] over a window stamped at its midpoint, and its variance [(m/s)^2]."""

    t_mid_ns: int
    v_fwd_mps: float
    variance: float


class GprQueue:
    """The pending GPR observations, oldest first."""

    def __init__(self, config: FusionConfig) -> None:
        self.config = config
        self.pending: list[GprObservation] = []

    def __len__(self) -> int:
        return len(self.pending)

    def append(self, obs: GprObservation) -> None:
        self.pending.append(obs)

    def attach(self, graph: gtsam.NonlinearFactorGraph, window: list[tuple[int, int, float]], t_ns: int,
               ) -> tuple[int, int]:
        """Add the factors of the observations up to keyframe stamp `t_ns` whose interval is in `window` (the
        keyframes (t_ns, index, smoother stamp) that survive this update); (used, too late)."""
        c = self.config
        used = too_late = 0
        robust = (c.gpr_robust_kernel, c.gpr_robust_k)
        keep: list[GprObservation] = []
        stamps = [w[0] for w in window]
        for obs in self.pending:
            if obs.t_mid_ns > t_ns:
                keep.append(obs)
                continue
            j = bisect.bisect_left(stamps, obs.t_mid_ns)
            if j == 0:  # its interval starts before the oldest keyframe that survives this update
                too_late += 1
                continue
            (t_a, a, _), (t_b, b, _) = window[j - 1], window[j]
            sigma = max(c.gpr_sigma_scale * math.sqrt(obs.variance), c.gpr_sigma_min_mps)
            alpha = interpolation_alpha(obs.t_mid_ns, t_a, t_b)
            graph.add(gpr_speed_factor((X(a), X(b)), (V(a), V(b)), alpha, obs.v_fwd_mps, sigma, robust))
            used += 1
        self.pending = keep
        return used, too_late
