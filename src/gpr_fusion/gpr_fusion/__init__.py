"""gpr_fusion: the fixed-lag factor graph fusing IMU, wheel encoder and (intermittent) GPR speed.

Pure core: imports gtsam and numpy, never torch, rclpy or message packages. The ROS node is a
thin adapter around `FusionEstimator`.
"""

from gpr_fusion.config import FusionConfig
from gpr_fusion.errors import FusionError, FusionInputError
from gpr_fusion.graph import FusionEstimator
from gpr_fusion.state import Estimate, ResetEvent, TrajectoryHistory, Update, UpdateStats
from gpr_fusion.trigger import KeyframeTrigger

__all__ = [
    "Estimate",
    "FusionConfig",
    "FusionError",
    "FusionEstimator",
    "FusionInputError",
    "KeyframeTrigger",
    "ResetEvent",
    "TrajectoryHistory",
    "Update",
    "UpdateStats",
]
