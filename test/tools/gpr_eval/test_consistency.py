"""The GPR NEES against the fused speed: known answers on a constant-speed trajectory."""

import numpy as np
import pytest

from gpr_eval.consistency import forward_speed_mps, gpr_nees
from gpr_eval.feed import GprObservations
from gpr_fusion import FusionConfig, TrajectoryHistory

S_NS = 1_000_000_000


def _heading_west_at(speed_mps: float) -> TrajectoryHistory:
    """A cart driving along -x (yaw 180 deg) at a constant speed for 10 s."""
    t_ns = np.arange(0, 11) * S_NS
    quat = np.tile([0.0, 0.0, 1.0, 0.0], (t_ns.size, 1))
    v = np.tile([-speed_mps, 0.0, 0.0], (t_ns.size, 1))
    return TrajectoryHistory(t_ns=t_ns, p_odom_m=np.zeros((t_ns.size, 3)), quat_xyzw=quat, v_odom_mps=v)


def test_the_forward_speed_is_the_body_frames_x_whatever_the_heading():
    assert forward_speed_mps(_heading_west_at(0.5), np.array([S_NS, 3 * S_NS // 2])) == pytest.approx([0.5, 0.5])


def test_the_nees_is_the_squared_error_over_the_variance_the_graph_used():
    history = _heading_west_at(0.5)
    obs = GprObservations(
        arrival_ns=np.array([3, 6, 20]) * S_NS, t_start_ns=np.array([1, 4, 12]) * S_NS,
        t_end_ns=np.array([2, 5, 13]) * S_NS, v_fwd_mps=np.array([0.6, 0.5, 0.5]),
        variance_m2ps2=np.array([0.01, 1e-8, 0.01]),
    )
    nees = gpr_nees(obs, history, FusionConfig(gpr_sigma_scale=2.0, gpr_sigma_min_mps=0.005))
    # the third lies after the trajectory; the second's sigma is the floor
    assert nees == pytest.approx([0.1**2 / (2 * 0.1) ** 2, 0.0])
