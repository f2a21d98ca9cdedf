"""gpr_preproc node: /gpr/trace (gpr_msgs/GprTrace) -> /gpr/bscan_pair (gpr_msgs/BScanPair).

A thin adapter: message -> numpy -> `StreamingPreprocessor` -> message. A malformed trace is
dropped, counted and reported on /diagnostics; the stream goes on.
"""

from __future__ import annotations

from gpr_msgs.msg import BScanPair, GprTrace
from std_msgs.msg import Header

from gpr_common.ros.convert import from_int16_field, ns_to_stamp, stamp_to_ns, to_float32_field
from gpr_common.ros.node import GprNode
from gpr_common.ros.qos import RELIABLE_QOS, SENSOR_QOS
from gpr_common.ros.runner import run_node
from gpr_preproc.config import PreprocConfig
from gpr_preproc.errors import PreprocError
from gpr_preproc.stream import StreamingPreprocessor

TRACE_TOPIC = "/gpr/trace"
PAIR_TOPIC = "/gpr/bscan_pair"


class PreprocNode(GprNode[PreprocConfig]):
    def __init__(self) -> None:
        super().__init__("gpr_preproc", PreprocConfig)
        self.core = StreamingPreprocessor(self.config)
        self.frame_id = "gpr_link"
        self.pub = self.create_publisher(BScanPair, PAIR_TOPIC, RELIABLE_QOS)
        self.create_subscription(GprTrace, TRACE_TOPIC, self.on_trace, SENSOR_QOS)
        self.set_diagnostic("look-ahead latency [s]", f"{self.core.lookahead_s():.3f}")

    def on_trace(self, msg: GprTrace) -> None:
        self.counters.receive(TRACE_TOPIC)
        try:
            pairs = self.core.push(stamp_to_ns(msg.header.stamp), from_int16_field(msg.samples))
        except PreprocError as exc:
            self.drop(TRACE_TOPIC, str(exc))
            return
        self.counters.accept(TRACE_TOPIC)
        self.frame_id = msg.header.frame_id or self.frame_id
        for pair in pairs:
            self.publish_pair(pair)

    def publish_pair(self, pair) -> None:  # pair: gpr_preproc.bscan.BScanPair
        rows, cols = pair.curr.shape
        self.pub.publish(
            BScanPair(
                header=Header(stamp=ns_to_stamp(pair.t_curr_ns), frame_id=self.frame_id),
                prev_stamp=ns_to_stamp(pair.t_prev_ns),
                pair_index=pair.pair_index,
                rows=rows,
                cols=cols,
                trace_interval_s=float(pair.trace_interval_s),
                prev=to_float32_field(pair.prev),
                curr=to_float32_field(pair.curr),
            )
        )
        self.counters.publish(PAIR_TOPIC)


def main() -> None:
    raise SystemExit(run_node(PreprocNode))


if __name__ == "__main__":
    main()
