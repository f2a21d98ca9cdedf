"""gpr_fusion node: /imu/data + /wheel/odometry + /gpr/velocity -> /odometry, TF, /diagnostics."""

from __future__ import annotations

from geometry_msgs.msg import TwistWithCovarianceStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu

from gpr_common.ros.node import GprNode
from gpr_common.ros.qos import RELIABLE_QOS, SENSOR_QOS
from gpr_common.ros.runner import run_node
from gpr_fusion.config import FusionConfig

IMU_TOPIC = "/imu/data"
WHEEL_TOPIC = "/wheel/odometry"
GPR_TOPIC = "/gpr/velocity"
ODOM_TOPIC = "/odometry"


class FusionNode(GprNode[FusionConfig]):
    def __init__(self) -> None:
        super().__init__("gpr_fusion", FusionConfig)
        self.pub = self.create_publisher(Odometry, ODOM_TOPIC, RELIABLE_QOS)
        self.create_subscription(Imu, IMU_TOPIC, lambda m: self.counters.receive(IMU_TOPIC), SENSOR_QOS)
        self.create_subscription(Odometry, WHEEL_TOPIC, lambda m: self.counters.receive(WHEEL_TOPIC), SENSOR_QOS)
        self.create_subscription(
            TwistWithCovarianceStamped, GPR_TOPIC, lambda m: self.counters.receive(GPR_TOPIC), RELIABLE_QOS
        )


def main() -> None:
    raise SystemExit(run_node(FusionNode))


if __name__ == "__main__":
    main()
