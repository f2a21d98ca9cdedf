"""Bad messages, node by node: each node keeps running, drops and counts every bad message by reason
on /diagnostics, still takes the good messages around them, and its output stays finite with
strictly increasing stamps.

One process per node and test: a valid stream with each bad case interleaved. Before and after a
case the test waits until the node's /diagnostics show every message sent so far received (the
node is single-threaded and publishes its counters from the same executor, so by then it has
handled them all); the difference of the counters is that case's. A case survived, per bad
message, when the node dropped it under one of the expected reasons, every good message of the
case was accepted, nothing else was dropped, and at the end the node is alive, its output finite
with increasing stamps, and it stops cleanly on SIGINT.

"CDR cut to half its bytes" is a message whose bytes were cut short (the nodes decode their own
subscriptions to count these; rmw would drop them unseen). Not sent: NaN in integer fields
(GprTrace.samples is int16, stamps and sizes are integers), and wrong lengths of fixed-size arrays
(the Imu and Odometry covariances: CDR carries no length for them, rclpy always writes the
declared size). The burst: 10x the nominal message rate for about 1 s (stamps at the nominal
spacing, so 10 s of data, as a replay at --rate 10 gives). Best-effort subscriptions may lose
messages in a burst; the node cannot count what never reached it, so the test counts those on the
publisher's side (sent - received), and the burst's "survived" is the number of burst messages
the node received and accepted or counted as dropped.
"""

from __future__ import annotations

import copy
import math
import sys
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pytest

pytestmark = pytest.mark.ros

AREA = "bad messages"
DAY_NS = 86_400 * 10**9
DIAG_PERIOD = ("-p", "diagnostics_period_s:=0.1")


def now_ns() -> int:
    return time.time_ns()


def stamp_of(msg) -> int:  # noqa: ANN001 - any stamped message
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def drop_key(topic: str, reason: str) -> str:
    """The /diagnostics key of a drop; a reason ending in "*" is a prefix (the key then ends in "*" too)."""
    return f"dropped {topic} ({reason[:-1]}*" if reason.endswith("*") else f"dropped {topic} ({reason})"


def half(msg) -> bytes:  # noqa: ANN001 - any message
    """The first half of the message's CDR bytes (a publisher takes bytes as a serialised message)."""
    from rclpy.serialization import serialize_message

    data = serialize_message(msg)
    return data[: len(data) // 2]


def pace(probe, duration_s: float) -> None:  # noqa: ANN001 - the conftest Probe
    """Spin the probe for `duration_s` (publishing pace; nothing is asserted on it)."""
    deadline = time.monotonic() + duration_s
    while (left := deadline - time.monotonic()) > 0:
        probe.executor.spin_once(timeout_sec=left)


@dataclass
class CaseResult:
    name: str
    tried: int
    dropped: int
    good_ok: bool
    detail: str
    all_required: bool = True  # False for a burst: losses on the way are counted by the publisher


@dataclass
class Harness:
    """Sends to one node, counts what was sent per topic, reads the node's counters from /diagnostics."""

    probe: object
    node_name: str
    sent: Counter = field(default_factory=Counter)
    latest: dict = field(default_factory=dict)
    reports: int = 0  # /diagnostics messages of this node seen so far
    results: list = field(default_factory=list)

    def __post_init__(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        from gpr_common.ros.qos import RELIABLE_QOS

        self.probe.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, RELIABLE_QOS)

    def _on_diagnostics(self, msg) -> None:  # noqa: ANN001
        for status in msg.status:
            if status.name == f"gpr_loc/{self.node_name}":
                self.latest = {kv.key: kv.value for kv in status.values}
                self.reports += 1

    def count(self, key: str, counters: dict | None = None) -> int:
        value = (self.latest if counters is None else counters).get(key, "0")
        return int(value) if value.lstrip("-").isdigit() else 0

    def start(self, start_process, pubs: list, *args: str, diagnostics: bool = True):  # noqa: ANN001, ANN201
        """The node in its own process (``--ros-args`` DIAG_PERIOD + `args`), returned once each of the
        probe's publishers `pubs` has its one subscriber (and, with `diagnostics`, a first report came)."""
        node = start_process(sys.executable, "-m", f"{self.node_name}.ros.node", "--ros-args", *DIAG_PERIOD, *args,
                             name=self.node_name)
        ready = self.probe.spin_until(
            lambda: sum(p.get_subscription_count() for p in pubs) == len(pubs) and (self.latest or not diagnostics),
            timeout_s=60)
        assert ready, node.output()
        return node

    def publish(self, pub, topic: str, msg) -> None:  # noqa: ANN001
        pub.publish(msg)
        self.sent[topic] += 1

    def settle(self, timeout_s: float = 30.0) -> bool:
        """Wait until the node's counters show every message sent so far received."""
        return self.probe.spin_until(
            lambda: all(self.count(f"received {t}") >= n for t, n in self.sent.items()), timeout_s=timeout_s
        )

    def drops(self, counters: dict) -> dict[str, int]:
        return {k: self.count(k, counters) for k in counters if k.startswith("dropped ")}

    def case(self, name: str, reasons: list[str], send: Callable[[], tuple[int, Counter]]) -> None:
        """Run one case: `send()` publishes the bad messages and the good ones around them and returns
        (bad messages sent, good messages sent per topic); `reasons` are the expected counter keys
        (one ending in "*": a prefix)."""
        assert self.settle(), f"{self.node_name}: counters never caught up before {name!r}: {self.latest}"
        before = dict(self.latest)
        tried, good = send()
        caught_up = self.settle()
        after = dict(self.latest)
        d_before, d_after = self.drops(before), self.drops(after)
        delta = {k: v - d_before.get(k, 0) for k, v in d_after.items() if v - d_before.get(k, 0)}
        expected = {k for k in delta if any(k == r or (r.endswith("*") and k.startswith(r[:-1])) for r in reasons)}
        dropped = sum(delta[k] for k in expected)
        others = {k: v for k, v in delta.items() if k not in expected}
        short = {t: (self.count(f"accepted {t}", after) - self.count(f"accepted {t}", before), n)
                 for t, n in good.items()}
        good_ok = caught_up and not others and all(got >= n for got, n in short.values())
        detail = f"dropped {delta}, accepted/good {short}" + ("" if caught_up else ", counters never caught up")
        self.results.append(CaseResult(name, tried, dropped, good_ok, detail))

    def record(self, trials, component: str, *, final_ok: bool) -> list[str]:  # noqa: ANN001
        """Record every case (survived: dropped as expected, good ones taken, node fine at the end)."""
        failures = []
        for r in self.results:
            survived = min(r.dropped, r.tried) if (r.good_ok and final_ok) else 0
            trials.record(AREA, component, r.name, tried=r.tried, survived=survived)
            print(f"{component}: {r.name}: tried {r.tried}, survived {survived} ({r.detail})")
            if (survived != r.tried) if r.all_required else not (r.good_ok and final_ok):
                failures.append(f"{r.name}: {survived}/{r.tried} ({r.detail})")
        return failures


def burst(harness: Harness, name: str, send: Callable[[], Counter], *, quiet_reports: int = 10,
          timeout_s: float = 90.0) -> None:
    """A burst: `send()` publishes it and returns the messages sent per topic. Waits until the node has
    received them all, or until its `received` counts stayed the same over `quiet_reports` of its
    /diagnostics (messages lost on the way; a node busy with a backlog publishes no diagnostics, so
    only its reports count as time); survived: the messages the node received, when each was
    accepted or counted as dropped."""
    assert harness.settle(), f"counters never caught up before the burst: {harness.latest}"
    before = dict(harness.latest)
    sent = send()
    deadline = time.monotonic() + timeout_s
    last, reports_then = None, harness.reports
    while time.monotonic() < deadline:
        harness.probe.spin_until(lambda: False, 0.2)
        received = tuple(harness.count(f"received {t}") for t in sent)
        if all(harness.count(f"received {t}") >= harness.sent[t] for t in sent):
            break
        if received != last:
            last, reports_then = received, harness.reports
        elif harness.reports - reports_then >= quiet_reports:
            break
    after = dict(harness.latest)
    got = {t: harness.count(f"received {t}", after) - harness.count(f"received {t}", before) for t in sent}
    accepted = {t: harness.count(f"accepted {t}", after) - harness.count(f"accepted {t}", before) for t in sent}
    d_before = harness.drops(before)
    delta = {k: v - d_before.get(k, 0) for k, v in harness.drops(after).items() if v - d_before.get(k, 0)}
    tried = sum(sent.values())
    lost = {t: sent[t] - got[t] for t in sent}
    for t, n in lost.items():
        harness.sent[t] -= n  # they will never arrive
    print(f"{harness.node_name} burst: sent {dict(sent)}, received {got}, lost on the way {lost}, "
          f"accepted {accepted}, dropped by the node {delta}")
    # every message that arrived was accepted, or dropped and counted (a pair accepted on arrival and
    # dropped later, e.g. without wheel direction, shows in both)
    accounted = all(accepted[t] + sum(n for k, n in delta.items() if k.startswith(f"dropped {t} (")) >= got[t]
                    for t in sent)
    harness.results.append(CaseResult(name, tried, sum(got.values()) if accounted else sum(accepted.values()),
                                      accounted, f"sent {dict(sent)}, received {got}, accepted {accepted}, "
                                      f"dropped {delta}", all_required=False))


def check_end(node, outputs: list, finite: Callable[[object], bool], *, min_outputs: int) -> str:  # noqa: ANN001
    """'' when the node is alive, its outputs finite with strictly increasing stamps and it stops
    cleanly on SIGINT; else what went wrong."""
    problems = []
    if node.proc.poll() is not None:
        problems.append(f"node died with exit code {node.proc.returncode}")
    if len(outputs) < min_outputs:
        problems.append(f"only {len(outputs)} outputs (expected >= {min_outputs})")
    stamps = [stamp_of(m) for m in outputs]
    if not all(b > a for a, b in zip(stamps, stamps[1:], strict=False)):
        problems.append("output stamps not strictly increasing")
    if not all(finite(m) for m in outputs):
        problems.append("non-finite output")
    code = node.interrupt()
    if code != 0:
        problems.append(f"exit code {code} on SIGINT")
    if "Traceback" in node.output():
        problems.append("a traceback in the node's output")
    return "; ".join(problems)


# --------------------------------------------------------------------------------------- gpr_preproc


def test_preproc_drops_and_counts_every_bad_trace_and_keeps_making_finite_pairs_in_order(
    probe, start_process, trials
):
    from std_msgs.msg import Header

    from gpr_common.ros.convert import ns_to_stamp, to_int16_field
    from gpr_common.ros.qos import LINK_QOS, RELIABLE_QOS
    from gpr_msgs.msg import BScanPair, GprTrace

    topic = "/gpr/trace"
    rng = np.random.default_rng(1)
    t_smp = np.arange(201) * 0.2e-9
    airwave = 3000.0 * (1 - 2 * (np.pi * 5e8 * (t_smp - 6e-9)) ** 2) * np.exp(-((np.pi * 5e8 * (t_smp - 6e-9)) ** 2))
    pairs: list = []
    probe.node.create_subscription(BScanPair, "/gpr/bscan_pair", pairs.append, LINK_QOS)
    pub = probe.node.create_publisher(GprTrace, topic, RELIABLE_QOS)
    h = Harness(probe, "gpr_preproc")
    node = h.start(start_process, [pub])
    state = {"t": now_ns() - 300 * 10**9}

    def trace(t_ns: int) -> GprTrace:
        counts = airwave + rng.normal(0, 200.0, 201)
        return GprTrace(header=Header(stamp=ns_to_stamp(t_ns), frame_id="gpr_link"),
                        samples=to_int16_field(np.round(counts)), sample_interval_s=2e-10, counts_to_mv=50 / 32767)

    def good(n: int, dt_s: float = 0.025) -> Counter:
        for _ in range(n):
            state["t"] += 50_000_000
            h.publish(pub, topic, trace(state["t"]))
            pace(probe, dt_s)
        return Counter({topic: n})

    def bad_case(name: str, reasons: list[str], make: Callable[[], GprTrace], n: int = 2) -> None:
        def send() -> tuple[int, Counter]:
            sent = Counter()
            for _ in range(n):
                h.publish(pub, topic, make())
                sent += good(3)
            return n, sent

        h.case(name, [drop_key(topic, r) for r in reasons], send)

    def with_(**fields) -> Callable[[], GprTrace]:
        def make() -> GprTrace:
            msg = trace(state["t"] + 50_000_000)
            for k, v in fields.items():
                setattr(msg, k, v)
            return msg
        return make

    def stamped(offset_ns: int) -> Callable[[], GprTrace]:
        return lambda: trace(state["t"] + offset_ns)

    good(80)  # W + look-ahead + a step: pairs come out
    bad_case("NaN sample_interval_s", ["sample_interval"], with_(sample_interval_s=math.nan))
    bad_case("+inf sample_interval_s", ["sample_interval"], with_(sample_interval_s=math.inf))
    bad_case("NaN counts_to_mv", ["counts_to_mv"], with_(counts_to_mv=math.nan))
    bad_case("-inf counts_to_mv", ["counts_to_mv"], with_(counts_to_mv=-math.inf))
    bad_case("100 samples instead of 201", ["wrong_length"], with_(samples=to_int16_field(np.zeros(100))))
    bad_case("no samples", ["wrong_length"], with_(samples=to_int16_field(np.zeros(0))))
    bad_case("202 samples", ["wrong_length"], with_(samples=to_int16_field(np.zeros(202))))
    bad_case("empty message", ["sample_interval", "counts_to_mv", "stamp_unset", "wrong_length"], GprTrace)
    bad_case("CDR cut to half its bytes", ["undecodable"], lambda: half(with_()()))
    bad_case("stamp unset (0)", ["stamp_unset"], lambda: trace(0))
    bad_case("stamp 10 ms behind the last", ["stamp_backwards"], stamped(-10_000_000))
    bad_case("stamp equal to the last", ["stamp_backwards"], stamped(0))
    bad_case("stamp 1 day after the clock", ["stamp_future"], lambda: trace(now_ns() + DAY_NS))
    burst(h, "burst: 10x the trace rate for 1 s", lambda: good(200, dt_s=0.005))
    good(20)
    assert h.settle()
    probe.spin_for(1.0)  # the idle flush emits the last segment's pairs

    def finite(p) -> bool:  # noqa: ANN001
        prev, curr = np.frombuffer(p.prev, np.float32), np.frombuffer(p.curr, np.float32)
        return (prev.size == curr.size == p.rows * p.cols > 0 and np.isfinite(prev).all() and np.isfinite(curr).all()
                and p.prev_stamp.sec * 10**9 + p.prev_stamp.nanosec < stamp_of(p))

    end = check_end(node, pairs, finite, min_outputs=30)
    failures = h.record(trials, "gpr_preproc", final_ok=not end)
    assert not end, end + "\n" + node.output()[-3000:]
    assert not failures, "\n".join(failures)


# -------------------------------------------------------------------------------------- gpr_saliency

ROWS, COLS = 201, 64
PAIR_STEP_NS = 400_000_000


def pair_msg(index: int, t_curr_ns: int, rng: np.random.Generator):  # noqa: ANN201 - gpr_msgs/BScanPair
    from std_msgs.msg import Header

    from gpr_common.ros.convert import ns_to_stamp, to_float32_field
    from gpr_msgs.msg import BScanPair

    return BScanPair(header=Header(stamp=ns_to_stamp(t_curr_ns), frame_id="gpr_link"),
                     prev_stamp=ns_to_stamp(t_curr_ns - PAIR_STEP_NS), pair_index=index, rows=ROWS, cols=COLS,
                     trace_interval_s=0.05, prev=to_float32_field(rng.normal(0, 1, (ROWS, COLS))),
                     curr=to_float32_field(rng.normal(0, 1, (ROWS, COLS))))


def pair_cases(make: Callable[..., object], state: dict, shape_reason: Callable[[int, int], str]) -> list:
    """(name, reasons, message factory) of the bad pairs both GPR nodes get; `make(**fields)` builds the
    next pair with some fields replaced, `state["t"]` is the last good pair's stamp."""
    from gpr_common.ros.convert import ns_to_stamp, to_float32_field
    from gpr_msgs.msg import BScanPair

    nan = np.zeros((ROWS, COLS), np.float32)
    nan[100, 10] = np.nan
    inf = np.zeros((ROWS, COLS), np.float32)
    inf[0, 0] = np.inf

    def stamped(offset_ns: int, prev_offset_ns: int = PAIR_STEP_NS) -> Callable[[], object]:
        def f():  # noqa: ANN202
            t = state["t"] + offset_ns
            return make(header_stamp=ns_to_stamp(t), prev_stamp=ns_to_stamp(t - prev_offset_ns))
        return f

    return [
        ("NaN in prev", ["non_finite"], lambda: make(prev=to_float32_field(nan))),
        ("+inf in curr", ["non_finite"], lambda: make(curr=to_float32_field(inf))),
        ("NaN trace_interval_s", ["trace_interval"], lambda: make(trace_interval_s=math.nan)),
        ("-inf trace_interval_s", ["trace_interval"], lambda: make(trace_interval_s=-math.inf)),
        ("prev one row short", ["wrong_length", "data_length"], lambda: make(prev=to_float32_field(nan[:-1]))),
        ("curr empty", ["wrong_length", "data_length"], lambda: make(curr=to_float32_field(nan[:0]))),
        ("rows/cols not the model's", ["wrong_shape", shape_reason(ROWS - 1, COLS)], lambda: make(rows=ROWS - 1)),
        ("empty message", ["wrong_shape", shape_reason(0, 0)], BScanPair),
        ("stamp 0.1 s behind the last", ["stamp_backwards"], stamped(-100_000_000)),
        ("stamp equal to the last", ["stamp_duplicate"], stamped(0)),
        ("stamp 1 day after the clock", ["stamp_future"], lambda: make(header_stamp=ns_to_stamp(now_ns() + DAY_NS),
                                                                       prev_stamp=ns_to_stamp(now_ns() + DAY_NS - 1))),
        ("prev_stamp after the stamp", ["interval_not_positive"], stamped(PAIR_STEP_NS, -1)),
        ("CDR cut to half its bytes", ["undecodable"], lambda: half(make())),
    ]


def test_saliency_drops_and_counts_every_bad_pair_and_keeps_deciding_in_order(probe, start_process, trials):
    from gpr_common.ros.qos import LINK_QOS
    from gpr_msgs.msg import BScanPair, SaliencyDecision

    topic = "/gpr/bscan_pair"
    rng = np.random.default_rng(2)
    decisions: list = []
    probe.node.create_subscription(SaliencyDecision, "/gpr/saliency", decisions.append, LINK_QOS)
    pub = probe.node.create_publisher(BScanPair, topic, LINK_QOS)
    h = Harness(probe, "gpr_saliency")
    node = h.start(start_process, [pub])
    state = {"t": now_ns() - 300 * 10**9, "i": 0}

    def good(n: int, dt_s: float = 0.05) -> Counter:
        for _ in range(n):
            state["t"] += PAIR_STEP_NS
            state["i"] += 1
            h.publish(pub, topic, pair_msg(state["i"], state["t"], rng))
            pace(probe, dt_s)
        return Counter({topic: n})

    def make(**fields):  # noqa: ANN202
        msg = pair_msg(state["i"] + 1000, state["t"] + PAIR_STEP_NS, rng)
        for k, v in fields.items():
            if k == "header_stamp":
                msg.header.stamp = v
            else:
                setattr(msg, k, v)
        return msg

    good(5)
    for name, reasons, factory in pair_cases(make, state, lambda r, c: "wrong_shape"):
        def send(factory=factory) -> tuple[int, Counter]:
            sent = Counter()
            for _ in range(2):
                h.publish(pub, topic, factory())
                sent += good(2)
            return 2, sent

        h.case(name, [drop_key(topic, r) for r in reasons], send)
    burst(h, "burst: 10x the pair rate for 1 s", lambda: good(25, dt_s=0.04))
    good(3)
    assert h.settle()
    probe.spin_until(lambda: len(decisions) >= h.count(f"accepted {topic}"), timeout_s=10)

    def finite(d) -> bool:  # noqa: ANN001
        return math.isfinite(d.score) and 0.0 <= d.score <= 1.0 and math.isfinite(d.threshold)

    end = check_end(node, decisions, finite, min_outputs=40)
    failures = h.record(trials, "gpr_saliency", final_ok=not end)
    assert not end, end + "\n" + node.output()[-3000:]
    assert not failures, "\n".join(failures)


# ------------------------------------------------------------------------------------------ gpr_odom


def test_odom_drops_and_counts_every_bad_pair_decision_and_wheel_message_and_keeps_its_velocity_in_order(
    probe, start_process, trials
):
    from geometry_msgs.msg import TwistWithCovarianceStamped
    from nav_msgs.msg import Odometry
    from std_msgs.msg import Header

    from gpr_common.ros.convert import ns_to_stamp
    from gpr_common.ros.qos import LINK_QOS, RELIABLE_QOS
    from gpr_msgs.msg import BScanPair, SaliencyDecision

    pair_topic, decision_topic, wheel_topic = "/gpr/bscan_pair", "/gpr/saliency", "/wheel/odometry"
    rng = np.random.default_rng(3)
    velocities: list = []
    probe.node.create_subscription(TwistWithCovarianceStamped, "/gpr/velocity", velocities.append, LINK_QOS)
    pair_pub = probe.node.create_publisher(BScanPair, pair_topic, LINK_QOS)
    decision_pub = probe.node.create_publisher(SaliencyDecision, decision_topic, LINK_QOS)
    wheel_pub = probe.node.create_publisher(Odometry, wheel_topic, RELIABLE_QOS)
    h = Harness(probe, "gpr_odom")
    node = h.start(start_process, [pair_pub, decision_pub, wheel_pub],
                   "-p", "site:=nsh_b", "-p", "gate:=true", "-p", "direction_source:=wheel")
    probe.spin_for(0.5)  # the node's side of the wheel match may come a little after ours
    state = {"t": now_ns() - 300 * 10**9, "i": 0, "wheel_t": None}
    state["wheel_t"] = state["t"] - PAIR_STEP_NS

    def wheel_msg(t_ns: int, v_mps: float = 0.4) -> Odometry:
        msg = Odometry(header=Header(stamp=ns_to_stamp(t_ns), frame_id="odom"), child_frame_id="base_link")
        msg.twist.twist.linear.x = v_mps
        msg.twist.covariance[0] = 1e-4
        return msg

    def decision_msg(i: int, t_ns: int) -> SaliencyDecision:
        return SaliencyDecision(header=Header(stamp=ns_to_stamp(t_ns), frame_id="gpr_link"), pair_index=i,
                                salient=i % 4 != 0, score=0.9 if i % 4 else 0.1, threshold=0.5, model_id="test")

    def good(n: int, dt_s: float = 0.05) -> Counter:
        sent = Counter()
        for _ in range(n):
            state["t"] += PAIR_STEP_NS
            state["i"] += 1
            # 50 Hz, 2 s ahead of the pair: a pair leaves preproc W/2 + look-ahead traces (1.75 s) after its stamp
            while state["wheel_t"] < state["t"] + 2_000_000_000:
                state["wheel_t"] += 20_000_000
                h.publish(wheel_pub, wheel_topic, wheel_msg(state["wheel_t"]))
                sent[wheel_topic] += 1
            first, second = ((pair_pub, pair_topic, pair_msg(state["i"], state["t"], rng)),
                             (decision_pub, decision_topic, decision_msg(state["i"], state["t"])))
            for pub, topic, msg in (first, second) if state["i"] % 2 else (second, first):
                h.publish(pub, topic, msg)
                sent[topic] += 1
            pace(probe, dt_s)
        return sent

    def run(name: str, topic: str, reasons: list[str], factory: Callable[[], object], pub) -> None:  # noqa: ANN001
        def send() -> tuple[int, Counter]:
            sent = Counter()
            for _ in range(2):
                h.publish(pub, topic, factory())
                sent += good(2)
            return 2, sent

        h.case(name, [drop_key(topic, r) for r in reasons], send)

    def make(**fields):  # noqa: ANN202
        msg = pair_msg(state["i"] + 1000, state["t"] + PAIR_STEP_NS, rng)
        for k, v in fields.items():
            if k == "header_stamp":
                msg.header.stamp = v
            else:
                setattr(msg, k, v)
        return msg

    good(5)
    shape = lambda r, c: f"window_shape {r}x{c} (model {ROWS}x{COLS})"  # noqa: E731
    for name, reasons, factory in pair_cases(make, state, shape):
        run(f"pair: {name}", pair_topic, reasons, factory, pair_pub)

    def decision_with(**fields) -> Callable[[], SaliencyDecision]:
        def f() -> SaliencyDecision:
            msg = decision_msg(state["i"] + 1000, state["t"])
            for k, v in fields.items():
                setattr(msg, k, v)
            return msg
        return f

    run("decision: NaN score", decision_topic, ["non_finite"], decision_with(score=math.nan), decision_pub)
    run("decision: +inf threshold", decision_topic, ["non_finite"], decision_with(threshold=math.inf), decision_pub)
    run("decision: empty message", decision_topic, ["stamp_unset"], SaliencyDecision, decision_pub)
    run("decision: stamp 1 day after the clock", decision_topic, ["stamp_future"],
        decision_with(header=Header(stamp=ns_to_stamp(now_ns() + DAY_NS))), decision_pub)
    run("decision: CDR cut to half its bytes", decision_topic, ["undecodable"], lambda: half(decision_with()()),
        decision_pub)
    run("decision: pair index already decided", decision_topic, ["duplicate_index", "stale_index"],
        lambda: decision_msg(state["i"], state["t"]), decision_pub)

    def wheel_at(offset_ns: int, v_mps: float = 0.4, var: float = 1e-4) -> Callable[[], Odometry]:
        def f() -> Odometry:
            msg = wheel_msg(state["wheel_t"] + offset_ns, v_mps)
            msg.twist.covariance[0] = var
            return msg
        return f

    run("wheel: NaN speed", wheel_topic, ["non_finite"], wheel_at(1, math.nan), wheel_pub)
    run("wheel: -inf speed", wheel_topic, ["non_finite"], wheel_at(1, -math.inf), wheel_pub)
    run("wheel: empty message", wheel_topic, ["stamp_unset"], Odometry, wheel_pub)
    run("wheel: CDR cut to half its bytes", wheel_topic, ["undecodable"], lambda: half(wheel_at(1)()), wheel_pub)
    run("wheel: stamp 10 ms behind the last", wheel_topic, ["stamp_backwards"], wheel_at(-10_000_000), wheel_pub)
    run("wheel: stamp equal to the last", wheel_topic, ["stamp_backwards"], wheel_at(0), wheel_pub)
    run("wheel: stamp 1 day after the clock", wheel_topic, ["stamp_future"],
        lambda: wheel_msg(now_ns() + DAY_NS), wheel_pub)
    burst(h, "burst: 10x the pair and wheel rates for 1 s", lambda: good(25, dt_s=0.03))
    good(3)
    assert h.settle()
    probe.spin_until(lambda: len(velocities) >= h.count("published /gpr/velocity"), timeout_s=10)

    def finite(v) -> bool:  # noqa: ANN001
        return math.isfinite(v.twist.twist.linear.x) and all(map(math.isfinite, v.twist.covariance))

    end = check_end(node, velocities, finite, min_outputs=60)
    failures = h.record(trials, "gpr_odom", final_ok=not end)
    assert not end, end + "\n" + node.output()[-3000:]
    assert not failures, "\n".join(failures)


# ---------------------------------------------------------------------------------------- gpr_fusion


@pytest.mark.slow
def test_fusion_drops_and_counts_every_bad_imu_wheel_and_gpr_message_and_keeps_its_odometry_in_order(
    probe, start_process, trials
):
    from geometry_msgs.msg import TwistWithCovarianceStamped
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu
    from std_msgs.msg import Header

    from gpr_common.ros.convert import ns_to_stamp
    from gpr_common.ros.qos import LINK_QOS, RELIABLE_QOS

    imu_topic, wheel_topic, gpr_topic = "/imu/data", "/wheel/odometry", "/gpr/velocity"
    rng = np.random.default_rng(4)
    odometry: list = []
    probe.node.create_subscription(Odometry, "/odometry", odometry.append, RELIABLE_QOS)
    imu_pub = probe.node.create_publisher(Imu, imu_topic, RELIABLE_QOS)
    wheel_pub = probe.node.create_publisher(Odometry, wheel_topic, RELIABLE_QOS)
    gpr_pub = probe.node.create_publisher(TwistWithCovarianceStamped, gpr_topic, LINK_QOS)
    clock_pub = probe.node.create_publisher(Clock, "/clock", RELIABLE_QOS)
    h = Harness(probe, "gpr_fusion")
    node = h.start(start_process, [imu_pub, wheel_pub, gpr_pub, clock_pub], "-p", "use_sim_time:=true",
                   diagnostics=False)
    t0 = 1_700_000_000 * 10**9
    state = {"k": 0, "t": t0, "last_wheel": None, "last_gpr": None}
    clock_pub.publish(Clock(clock=ns_to_stamp(t0)))
    assert probe.spin_until(lambda: bool(h.latest), timeout_s=30), node.output()  # diagnostics run on sim time

    def speed(t_ns: int) -> tuple[float, float]:
        """(forward speed m/s, forward acceleration m/s^2): still 1.5 s, 1 s at 0.3 m/s^2, then 0.3 m/s."""
        s = (t_ns - t0) * 1e-9
        if s < 1.5:
            return 0.0, 0.0
        if s < 2.5:
            return 0.3 * (s - 1.5), 0.3
        return 0.3, 0.0

    def imu_msg(t_ns: int) -> Imu:
        _, a = speed(t_ns)
        msg = Imu(header=Header(stamp=ns_to_stamp(t_ns), frame_id="imu_link"))
        acc = np.array([a, 0.0, 9.80665]) + rng.normal(0, 0.01, 3)
        gyro = rng.normal(0, 0.001, 3)
        msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = map(float, acc)
        msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = map(float, gyro)
        msg.orientation.w = 1.0
        return msg

    def wheel_msg(t_ns: int) -> Odometry:
        msg = Odometry(header=Header(stamp=ns_to_stamp(t_ns), frame_id="odom"), child_frame_id="base_link")
        msg.twist.twist.linear.x = speed(t_ns)[0]
        msg.twist.covariance[0] = 1e-4
        return msg

    def gpr_msg(t_ns: int) -> TwistWithCovarianceStamped:
        msg = TwistWithCovarianceStamped(header=Header(stamp=ns_to_stamp(t_ns), frame_id="base_link"))
        msg.twist.twist.linear.x = speed(t_ns)[0]
        msg.twist.covariance[0] = 1e-3
        return msg

    def good(n: int, per_pace: int = 4, dt_s: float = 0.01) -> Counter:
        """n IMU samples at 200 Hz, wheel at 50 Hz, GPR at 2.5 Hz (stamped 0.2 s back, as a pair's midpoint)
        and /clock, `per_pace` samples per `dt_s` of wall time (2x real time by default)."""
        sent = Counter()
        for _ in range(n):
            state["k"] += 1
            state["t"] = t = t0 + state["k"] * 5_000_000
            clock_pub.publish(Clock(clock=ns_to_stamp(t)))
            if state["k"] % 4 == 0:
                h.publish(wheel_pub, wheel_topic, wheel_msg(t))
                state["last_wheel"] = t
                sent[wheel_topic] += 1
            h.publish(imu_pub, imu_topic, imu_msg(t))
            sent[imu_topic] += 1
            if state["k"] % 80 == 0 and state["k"] > 600:
                state["last_gpr"] = t - 200_000_000
                h.publish(gpr_pub, gpr_topic, gpr_msg(state["last_gpr"]))
                sent[gpr_topic] += 1
            if state["k"] % per_pace == 0:
                pace(probe, dt_s)
        return sent

    def run(name: str, topic: str, reasons: list[str], factory: Callable[[], object], pub, *,  # noqa: ANN001
            good_n: int = 40) -> None:
        def send() -> tuple[int, Counter]:
            sent = Counter()
            for _ in range(2):
                h.publish(pub, topic, factory())
                sent += good(good_n)
            return 2, sent

        h.case(name, [drop_key(topic, r) for r in reasons], send)

    def changed(msg, path: str, value):  # noqa: ANN001, ANN202
        msg = copy.deepcopy(msg)
        *parents, leaf = path.split(".")
        obj = msg
        for p in parents:
            obj = getattr(obj, p)
        if leaf.startswith("covariance"):
            obj.covariance[int(leaf.removeprefix("covariance"))] = value
        else:
            setattr(obj, leaf, value)
        return msg

    def at(make: Callable[[int], object], t_ns: Callable[[], int]) -> Callable[[], object]:
        return lambda: make(t_ns())

    good(800)  # start-up (standing still), then moving: keyframes and GPR factors
    assert probe.spin_until(lambda: len(odometry) > 5, timeout_s=30), node.output()[-3000:]
    nxt = lambda: state["t"] + 1  # noqa: E731 - a stamp after the last good one, before the next
    future = lambda: state["t"] + DAY_NS  # noqa: E731 - the node's clock is /clock, at the last good stamp
    imu_cases = [
        ("NaN linear_acceleration.x", ["imu_rejected_nonfinite"],
         lambda: changed(imu_msg(nxt()), "linear_acceleration.x", math.nan)),
        ("+inf angular_velocity.z", ["imu_rejected_nonfinite"],
         lambda: changed(imu_msg(nxt()), "angular_velocity.z", math.inf)),
        ("empty message", ["stamp_unset"], Imu),
        ("CDR cut to half its bytes", [f"gpr_fusion: {imu_topic}: truncated message*"], lambda: half(imu_msg(nxt()))),
        ("stamp 2.5 ms behind the last", ["imu_rejected_backwards"], at(imu_msg, lambda: state["t"] - 2_500_000)),
        ("stamp equal to the last", ["imu_rejected_duplicate"], at(imu_msg, lambda: state["t"])),
        ("stamp 1 day after the clock", ["stamp_future"], at(imu_msg, future)),
    ]
    for name, reasons, factory in imu_cases:
        run(f"imu: {name}", imu_topic, reasons, factory, imu_pub)
    wheel_cases = [
        ("NaN twist.linear.x", ["wheel_rejected_nonfinite"], lambda: changed(wheel_msg(nxt()), "twist.twist.linear.x",
                                                                             math.nan)),
        ("+inf speed variance", ["wheel_rejected_nonfinite"], lambda: changed(wheel_msg(nxt()), "twist.covariance0",
                                                                              math.inf)),
        ("empty message", ["stamp_unset"], Odometry),
        ("CDR cut to half its bytes", [f"gpr_fusion: {wheel_topic}: truncated message*"],
         lambda: half(wheel_msg(nxt()))),
        ("stamp 10 ms behind the last", ["wheel_rejected_backwards"],
         at(wheel_msg, lambda: state["last_wheel"] - 10_000_000)),
        ("stamp equal to the last", ["wheel_rejected_duplicate"], at(wheel_msg, lambda: state["last_wheel"])),
        ("stamp 1 day after the clock", ["stamp_future"], at(wheel_msg, future)),
    ]
    for name, reasons, factory in wheel_cases:
        run(f"wheel: {name}", wheel_topic, reasons, factory, wheel_pub)
    gpr_cases = [
        ("NaN twist.linear.x", ["gpr_rejected_nonfinite"],
         lambda: changed(gpr_msg(state["last_gpr"] + 1), "twist.twist.linear.x", math.nan)),
        ("NaN speed variance", ["gpr_rejected_nonfinite"],
         lambda: changed(gpr_msg(state["last_gpr"] + 1), "twist.covariance0", math.nan)),
        ("empty message", ["stamp_unset"], TwistWithCovarianceStamped),
        ("CDR cut to half its bytes", ["undecodable"], lambda: half(gpr_msg(state["last_gpr"] + 1))),
        ("stamp 0.1 s behind the last", ["gpr_rejected_backwards"],
         at(gpr_msg, lambda: state["last_gpr"] - 100_000_000)),
        ("stamp equal to the last", ["gpr_rejected_duplicate"], at(gpr_msg, lambda: state["last_gpr"])),
        # the node's own check of GPR stamps against the clock (bag loops) comes first
        ("stamp 1 day after the clock", ["stamp_future", "stamp ahead of the clock*"], at(gpr_msg, future)),
    ]
    for name, reasons, factory in gpr_cases:
        run(f"gpr: {name}", gpr_topic, reasons, factory, gpr_pub, good_n=80)
    burst(h, "burst: 10x the IMU, wheel and GPR rates for 1 s", lambda: good(2000, per_pace=20, dt_s=0.01))
    good(100)
    assert h.settle()
    probe.spin_until(lambda: len(odometry) >= h.count("published /odometry"), timeout_s=10)

    def finite(m) -> bool:  # noqa: ANN001
        p, q, v = m.pose.pose.position, m.pose.pose.orientation, m.twist.twist.linear
        values = [p.x, p.y, p.z, q.x, q.y, q.z, q.w, v.x, v.y, v.z, *m.pose.covariance, *m.twist.covariance]
        return all(map(math.isfinite, values))

    end = check_end(node, odometry, finite, min_outputs=100)
    failures = h.record(trials, "gpr_fusion", final_ok=not end)
    assert not end, end + "\n" + node.output()[-3000:]
    assert not failures, "\n".join(failures)
