"""gpr_saliency node: /gpr/bscan_pair (gpr_msgs/BScanPair) -> /gpr/saliency (gpr_msgs/SaliencyDecision).

A thin adapter around `gpr_saliency.inference.SaliencyGate`: every well-formed pair gets one
decision (score, salient flag, threshold, model id), stamped and framed as the pair, with the
pair's index. A malformed pair is dropped, counted by reason (``wrong_shape``: rows/cols not
the model's; ``wrong_length``: an array that does not hold rows x cols values; ``non_finite``;
``trace_interval``: not a finite positive number; ``interval_not_positive``: prev_stamp not
before the stamp; ``stamp_unset``, ``stamp_future``, ``stamp_duplicate``, ``stamp_backwards``:
`gpr_common.stamps`; ``undecodable``: CDR that is no BScanPair) and reported on /diagnostics; the
node goes on. A stamp more than 1 s
behind the last pair's is a restarted stream (a bag loop): accepted, and counted as a restart.
"""

from __future__ import annotations

import time

import numpy as np

from gpr_common import stamps
from gpr_common.ros.convert import from_float32_field, stamp_to_ns
from gpr_common.ros.node import GprNode
from gpr_common.ros.qos import LINK_QOS
from gpr_common.ros.runner import run_node
from gpr_msgs.msg import BScanPair, SaliencyDecision
from gpr_saliency.config import SaliencyConfig
from gpr_saliency.errors import SaliencyInputError
from gpr_saliency.inference import SaliencyGate

PAIR_TOPIC = "/gpr/bscan_pair"
DECISION_TOPIC = "/gpr/saliency"
JUMP_BACK_NS = 1_000_000_000  # a pair stamp this far behind the last one is a restarted stream


class SaliencyNode(GprNode[SaliencyConfig]):
    watched_rates = ("pair_expected_rate_hz",)

    def __init__(self) -> None:
        super().__init__("gpr_saliency", SaliencyConfig)
        cfg = self.config
        self.gate = SaliencyGate.from_file(
            cfg.weights or None, variant=cfg.variant, threshold=cfg.threshold, num_threads=cfg.num_threads
        )
        self.n_salient = 0
        self.order = stamps.StampOrder(jump_back_ns=JUMP_BACK_NS)
        self.restarts = 0
        self.infer_s_total = 0.0
        self.pub = self.create_publisher(SaliencyDecision, DECISION_TOPIC, LINK_QOS)
        self.subscribe(BScanPair, PAIR_TOPIC, self.on_pair, LINK_QOS)
        self.watch(PAIR_TOPIC, "pair_expected_rate_hz", 0.0)  # pairs pause a window's worth at every trace gap
        self.set_diagnostic("model", self.gate.model_id)
        self.set_diagnostic("threshold", f"{self.gate.threshold:.4f}")
        self.get_logger().info(f"HVS-Net {self.gate.model_id}, threshold {self.gate.threshold:.4f}")

    def on_pair(self, msg: BScanPair) -> None:
        self.counters.receive(PAIR_TOPIC)
        shape = (int(msg.rows), int(msg.cols))
        if shape != (self.gate.rows, self.gate.window_traces):
            self.drop(PAIR_TOPIC, "wrong_shape")
            return
        prev = from_float32_field(msg.prev)
        curr = from_float32_field(msg.curr)
        if prev.size != shape[0] * shape[1] or curr.size != shape[0] * shape[1]:
            self.drop(PAIR_TOPIC, "wrong_length")
            return
        problem, order = self.pair_problem(msg, self.order)
        if problem is not None:
            self.drop(PAIR_TOPIC, problem)
            return
        t_ns = stamp_to_ns(msg.header.stamp)
        t0 = time.perf_counter()
        try:
            decision = self.gate.decide(prev.reshape(shape), curr.reshape(shape))
        except SaliencyInputError:
            self.drop(PAIR_TOPIC, "non_finite")  # shape and length are checked above
            return
        self.infer_s_total += time.perf_counter() - t0
        self.order.accept(t_ns)
        if order == stamps.JUMP_BACK:
            self.restarts += 1
            self.set_diagnostic("restarts (pair stamp jumped back)", self.restarts)
        self.counters.accept(PAIR_TOPIC)
        self.pub.publish(
            SaliencyDecision(
                header=msg.header,
                pair_index=msg.pair_index,
                salient=bool(decision.salient),
                score=float(np.float32(decision.score)),
                threshold=float(np.float32(decision.threshold)),
                model_id=decision.model_id,
            )
        )
        self.counters.publish(DECISION_TOPIC)
        self.n_salient += int(decision.salient)
        n = self.counters.published[DECISION_TOPIC]
        self.set_diagnostic("salient fraction", f"{self.n_salient / n:.3f}")
        self.set_diagnostic("mean inference time [ms]", f"{1e3 * self.infer_s_total / n:.2f}")


def main() -> None:
    raise SystemExit(run_node(SaliencyNode))


if __name__ == "__main__":
    main()
