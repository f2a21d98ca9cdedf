"""Is the GPR speed variance calibrated? Its normalised squared error against the fused speed.

For each GPR observation fused, with the sigma the graph gave it (the reported one times
`gpr_sigma_scale`, floored at `gpr_sigma_min_mps`):

    NEES = (v_gpr - v_fused)^2 / sigma^2

with v_fused the final trajectory's forward body speed averaged over the observation's window
(the window the GPR speed is the mean over). A calibrated variance gives a mean NEES near 1; far
above, the graph trusts GPR more than it deserves, far below, less.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from gpr_eval.feed import GprObservations
from gpr_fusion import FusionConfig, TrajectoryHistory

_WINDOW_SAMPLES = 11


def forward_speed_mps(history: TrajectoryHistory, t_ns: np.ndarray) -> np.ndarray:
    """The trajectory's forward body speed at stamps ``t_ns`` (any shape), linear between keyframes."""
    v_body = Rotation.from_quat(history.quat_xyzw).inv().apply(history.v_odom_mps)
    t = np.asarray(t_ns, dtype=np.int64)
    return np.interp(t.ravel().astype(np.float64), history.t_ns.astype(np.float64), v_body[:, 0]).reshape(t.shape)


def gpr_nees(obs: GprObservations, history: TrajectoryHistory, fusion: FusionConfig) -> np.ndarray:
    """NEES (K,) of each observation inside the trajectory's span (module doc); empty without any."""
    if len(obs) == 0 or history.t_ns.size < 2:
        return np.zeros(0)
    inside = (obs.t_start_ns >= history.t_ns[0]) & (obs.t_end_ns <= history.t_ns[-1])
    frac = np.linspace(0.0, 1.0, _WINDOW_SAMPLES)
    t0, t1 = obs.t_start_ns[inside], obs.t_end_ns[inside]
    grid = t0[:, None] + np.round((t1 - t0)[:, None] * frac[None, :]).astype(np.int64)
    v_fused = forward_speed_mps(history, grid).mean(axis=1)
    sigma = np.maximum(fusion.gpr_sigma_scale * np.sqrt(obs.variance_m2ps2[inside]), fusion.gpr_sigma_min_mps)
    return (obs.v_fwd_mps[inside] - v_fused) ** 2 / sigma**2
