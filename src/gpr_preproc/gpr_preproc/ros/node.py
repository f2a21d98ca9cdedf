"""gpr_preproc node: /gpr/trace (gpr_msgs/GprTrace) -> /gpr/bscan_pair (gpr_msgs/BScanPair).

A thin adapter: message -> numpy -> `StreamingPreprocessor` -> message. A malformed trace is
dropped, counted by reason and reported on /diagnostics; the stream goes on. Reasons:
``sample_interval`` / ``counts_to_mv`` (not finite or not the config's), ``stamp_unset``,
``stamp_future`` (`gpr_common.stamps`), ``undecodable`` (CDR that is no GprTrace), and the
core's (wrong_length, non_finite, stamp_backwards for a repeated or older stamp, ...). A stamp
more than 1 s behind the last one (a bag loop) flushes and restarts the stream, keeping pair
indices unique.
"""

from __future__ import annotations

from std_msgs.msg import Header

from gpr_common.ros.convert import from_int16_field, ns_to_stamp, stamp_to_ns, to_float32_field
from gpr_common.ros.node import GprNode
from gpr_common.ros.qos import LINK_QOS, SENSOR_QOS
from gpr_common.ros.runner import run_node
from gpr_msgs.msg import BScanPair, GprTrace
from gpr_preproc import bscan as core
from gpr_preproc import filters
from gpr_preproc.config import PreprocConfig
from gpr_preproc.errors import MalformedTraceError
from gpr_preproc.stream import StreamingPreprocessor

TRACE_TOPIC = "/gpr/trace"
PAIR_TOPIC = "/gpr/bscan_pair"
CLOCK_JUMP_NS = 1_000_000_000  # a stamp this far behind the last one restarts the stream


class PreprocNode(GprNode[PreprocConfig]):
    watched_rates = ("trace_expected_rate_hz",)

    def __init__(self) -> None:
        super().__init__("gpr_preproc", PreprocConfig)
        self.core = StreamingPreprocessor(self.config)
        self.frame_id = "gpr_link"
        self.pub = self.create_publisher(BScanPair, PAIR_TOPIC, LINK_QOS)
        self.subscribe(GprTrace, TRACE_TOPIC, self.on_trace, SENSOR_QOS)
        self.watch(TRACE_TOPIC, "trace_expected_rate_hz", 20.0)
        self.set_diagnostic("look-ahead latency [s]", f"{self.core.lookahead_s():.3f}")
        self.last_receive_ns: int | None = None
        self.counts_to_mv = self.config.full_scale_mv / filters.COUNTS_FULL_SCALE
        self.create_timer(0.1, self.flush_when_idle)

    def on_trace(self, msg: GprTrace) -> None:
        self.counters.receive(TRACE_TOPIC)
        self.last_receive_ns = self.get_clock().now().nanoseconds
        t_ns = stamp_to_ns(msg.header.stamp)
        want_ns = self.config.sample_interval_ns
        if not abs(msg.sample_interval_s * 1e9 - want_ns) <= 1e-6 * want_ns:  # "not <=": NaN fails too
            self.drop(TRACE_TOPIC, "sample_interval")
            return
        if not abs(msg.counts_to_mv - self.counts_to_mv) <= 1e-6 * self.counts_to_mv:
            self.drop(TRACE_TOPIC, "counts_to_mv")
            return
        problem = self.stamp_problem(t_ns)
        if problem is not None:
            self.drop(TRACE_TOPIC, problem)
            return
        last_ns = self.core.last_stamp_ns
        if last_ns is not None and t_ns < last_ns - CLOCK_JUMP_NS:  # a bag loop or a restarted driver
            self.publish_pairs(self.core.flush())
            self.core.reset(keep_indices=True)
            self.counters.drop(TRACE_TOPIC, "reset: stamp jumped back")
        try:
            pairs = self.core.push(t_ns, from_int16_field(msg.samples))
        except MalformedTraceError as exc:
            self.drop(TRACE_TOPIC, exc.reason)
            return
        self.counters.accept(TRACE_TOPIC)
        self.frame_id = msg.header.frame_id or self.frame_id
        self.publish_pairs(pairs)
        self.set_diagnostic("segments (gaps start new ones)", self.core.segment)

    def flush_when_idle(self) -> None:
        """No trace for longer than a gap: the stream has stopped, so emit the segment's last pairs now."""
        idle_ns = None if self.last_receive_ns is None else self.get_clock().now().nanoseconds - self.last_receive_ns
        if idle_ns is not None and idle_ns > self.config.gap_threshold_ns:
            self.publish_pairs(self.core.flush())
            self.last_receive_ns = None

    def publish_pairs(self, pairs: list[core.BScanPair]) -> None:
        for pair in pairs:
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
