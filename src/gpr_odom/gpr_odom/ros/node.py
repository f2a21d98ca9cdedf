"""gpr_odom node: /gpr/bscan_pair + /gpr/saliency -> /gpr/velocity (TwistWithCovarianceStamped).

The GPR-OdomNet inference core lands with the odometry issue; until then the node joins the
graph, declares its parameters and counts every input as dropped ("no model"), on /diagnostics.
"""

from __future__ import annotations

from geometry_msgs.msg import TwistWithCovarianceStamped
from gpr_msgs.msg import BScanPair, SaliencyDecision

from gpr_common.ros.node import GprNode
from gpr_common.ros.qos import RELIABLE_QOS
from gpr_common.ros.runner import run_node
from gpr_odom.config import OdomConfig

PAIR_TOPIC = "/gpr/bscan_pair"
DECISION_TOPIC = "/gpr/saliency"
VELOCITY_TOPIC = "/gpr/velocity"


class OdomNode(GprNode[OdomConfig]):
    def __init__(self) -> None:
        super().__init__("gpr_odom", OdomConfig)
        self.pub = self.create_publisher(TwistWithCovarianceStamped, VELOCITY_TOPIC, RELIABLE_QOS)
        self.create_subscription(BScanPair, PAIR_TOPIC, self.on_pair, RELIABLE_QOS)
        self.create_subscription(SaliencyDecision, DECISION_TOPIC, self.on_decision, RELIABLE_QOS)
        self.set_diagnostic("model", "none (GPR-OdomNet not built yet)")

    def on_pair(self, msg: BScanPair) -> None:
        self.counters.receive(PAIR_TOPIC)
        self.drop(PAIR_TOPIC, "no GPR-OdomNet model")

    def on_decision(self, msg: SaliencyDecision) -> None:
        self.counters.receive(DECISION_TOPIC)
        self.drop(DECISION_TOPIC, "no GPR-OdomNet model")


def main() -> None:
    raise SystemExit(run_node(OdomNode))


if __name__ == "__main__":
    main()
