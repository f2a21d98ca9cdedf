"""gpr_saliency node: /gpr/bscan_pair (gpr_msgs/BScanPair) -> /gpr/saliency (gpr_msgs/SaliencyDecision).

The HVS-Net inference core lands with the saliency issue; until then the node joins the graph,
declares its parameters and counts every pair as dropped ("no model"), on /diagnostics.
"""

from __future__ import annotations

from gpr_msgs.msg import BScanPair, SaliencyDecision

from gpr_common.ros.node import GprNode
from gpr_common.ros.qos import LINK_QOS
from gpr_common.ros.runner import run_node
from gpr_saliency.config import SaliencyConfig

PAIR_TOPIC = "/gpr/bscan_pair"
DECISION_TOPIC = "/gpr/saliency"


class SaliencyNode(GprNode[SaliencyConfig]):
    def __init__(self) -> None:
        super().__init__("gpr_saliency", SaliencyConfig)
        self.pub = self.create_publisher(SaliencyDecision, DECISION_TOPIC, LINK_QOS)
        self.create_subscription(BScanPair, PAIR_TOPIC, self.on_pair, LINK_QOS)
        self.set_diagnostic("model", "none (HVS-Net not built yet)")

    def on_pair(self, msg: BScanPair) -> None:
        self.counters.receive(PAIR_TOPIC)
        self.drop(PAIR_TOPIC, "no HVS-Net model")


def main() -> None:
    raise SystemExit(run_node(SaliencyNode))


if __name__ == "__main__":
    main()
