"""`GprNode`: the base of every gpr-loc node.

It declares the node's ROS parameters from the component's frozen config (description, unit,
range and default all come from the config's `param()` fields), builds the validated config,
counts what comes in and what is dropped, and publishes those counts on /diagnostics, graded by
`gpr_common.health` (per watched input its expected and measured rate; WARN for a slow input or
drops within the last ``diagnostics_window_s``, ERROR for an input silent longer than
``input_timeout_s`` or a node event such as a fusion reset within the window, OK once the cause has
passed). It also checks header stamps for the nodes (`stamp_problem`: unset, or further than
`max_stamp_future_s` ahead of the node's clock).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from typing import Any, ClassVar, Generic, TypeVar

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription
from std_msgs.msg import Header

from gpr_common import stamps
from gpr_common.config import Config, ParamSpec
from gpr_common.counters import InputCounters
from gpr_common.health import LEVEL_NAMES, OK, WARN, InputHealth, Watch
from gpr_common.ros.convert import stamp_to_ns
from gpr_common.ros.qos import RELIABLE_QOS
from gpr_common.ros.runner import params_files
from gpr_common.stamps import stamp_problem

C = TypeVar("C", bound=Config)

#: Parameters every node has that are not part of a component config.
_ROS_PARAMETERS = {"use_sim_time", "diagnostics_period_s", "max_stamp_future_s", "diagnostics_window_s",
                   "input_timeout_s"}


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """The ROS parameter descriptor of one config field (read-only: configs are frozen)."""
    desc = ParameterDescriptor(name=spec.name, description=spec.doc(), read_only=True)
    if spec.lo is not None or spec.hi is not None:
        if spec.kind is float:
            desc.floating_point_range = [
                FloatingPointRange(
                    from_value=float(spec.lo if spec.lo is not None else -1e300),
                    to_value=float(spec.hi if spec.hi is not None else 1e300),
                    step=0.0,
                )
            ]
        elif spec.kind is int:
            desc.integer_range = [
                IntegerRange(
                    from_value=int(spec.lo if spec.lo is not None else -(2**62)),
                    to_value=int(spec.hi if spec.hi is not None else 2**62),
                    step=0,
                )
            ]
    if spec.choices:
        desc.additional_constraints = "one of: " + ", ".join(spec.choices)
    return desc


class GprNode(Node, Generic[C]):
    """A node configured by one frozen config class, with input counters on /diagnostics.

    Subclasses call `super().__init__(name, ConfigClass)` and then use `self.config`,
    `self.counters`, `self.drop(topic, reason)`, `self.subscribe(...)` (undecodable messages
    counted) and `self.stamp_problem(t_ns)`.
    """

    watched_rates: ClassVar[tuple[str, ...]] = ()
    """The expected-rate parameters of the inputs the node grades (`watch`), declared outside its config."""

    def __init__(self, node_name: str, config_cls: type[C], **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.config: C = self._declare_config(config_cls)
        self.counters = InputCounters()
        self._diag_extra: dict[str, str] = {}
        self._last_drop_log_s = 0.0
        period_s = self.declare_parameter(
            "diagnostics_period_s",
            1.0,
            ParameterDescriptor(description="period of /diagnostics messages [s]; default 1.0", read_only=True),
        ).value
        future_s = self.declare_parameter(
            "max_stamp_future_s",
            60.0,
            ParameterDescriptor(description="drop a message stamped more than this ahead of the node's clock "
                                "(0 = no check) [s]; default 60.0", read_only=True),
        ).value
        self._max_future_ns = int(round(max(0.0, float(future_s)) * 1e9))
        self._diag_window_s = float(self.declare_parameter(
            "diagnostics_window_s", 5.0,
            ParameterDescriptor(description="/diagnostics grades the inputs over this recent window: WARN for a "
                                "watched input under half its expected rate or with drops in it, ERROR for a node "
                                "event (a fusion reset) in it [s]; default 5.0", read_only=True)).value)
        self._input_timeout_s = float(self.declare_parameter(
            "input_timeout_s", 1.0,
            ParameterDescriptor(description="/diagnostics turns ERROR while a watched input with an expected rate "
                                "has been silent longer than this (node clock; 0 = no check) [s]; default 1.0",
                                read_only=True)).value)
        self._watches: list[Watch] = []
        self.health: InputHealth | None = None
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", RELIABLE_QOS)
        # on the steady clock: a paused replay (no /clock) still shows the node's counters
        self.create_timer(float(period_s), self.publish_diagnostics, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _declare_config(self, config_cls: type[C]) -> C:
        overrides = {
            name: p.value for name, p in self._parameter_overrides.items()
            if name not in _ROS_PARAMETERS and name not in self.watched_rates
        }
        files = params_files(sys.argv)
        source = f"node {self.get_name()}" + (f" (parameters from {', '.join(files)})" if files else "")
        config = config_cls.from_mapping(overrides, source=source)
        for spec, value in zip(config.specs(), config.to_mapping().values(), strict=True):
            self.declare_parameter(spec.name, value, descriptor(spec), ignore_override=True)
        return config

    def subscribe(self, msg_type: type, topic: str, callback: Callable[[Any], None], qos: QoSProfile) -> Subscription:
        """A subscription whose messages this node deserialises itself, so that one it cannot decode
        (truncated or corrupt CDR) is counted as dropped (``undecodable``) instead of vanishing in rmw."""

        def on_data(data: bytes) -> None:
            try:
                msg = deserialize_message(data, msg_type)
            except Exception:  # rclpy raises RMWError (no GprLocError) for bytes that are no such message
                self.counters.receive(topic)
                self.drop(topic, "undecodable")
                return
            callback(msg)

        return self.create_subscription(msg_type, topic, on_data, qos, raw=True)

    def stamp_problem(self, t_ns: int) -> str | None:
        """Why a header stamp [int ns] is unusable (`gpr_common.stamps`: unset, far future), or None."""
        return stamp_problem(t_ns, self.get_clock().now().nanoseconds, max_future_ns=self._max_future_ns)

    def pair_problem(self, msg: Any, order: stamps.StampOrder) -> tuple[str | None, str | None]:
        """The checks of a gpr_msgs/BScanPair's timing before it is used: the drop reason (None: use
        it) and the stream order's verdict (`stamps.JUMP_BACK` when the stream restarted). Reasons:
        ``trace_interval`` (not finite and positive), the header stamp's `stamp_problem`,
        ``interval_not_positive`` (prev_stamp not before the stamp), `stamps.DUPLICATE`,
        `stamps.BACKWARDS`. The caller accepts the stamp into `order` once it has used the pair."""
        if not (math.isfinite(msg.trace_interval_s) and msg.trace_interval_s > 0.0):
            return "trace_interval", None
        t_ns = stamp_to_ns(msg.header.stamp)
        problem = self.stamp_problem(t_ns)
        if problem is None and stamp_to_ns(msg.prev_stamp) >= t_ns:
            problem = "interval_not_positive"
        if problem is not None:
            return problem, None
        verdict = order.check(t_ns)
        return (verdict, None) if verdict not in (None, stamps.JUMP_BACK) else (None, verdict)

    def drop(self, topic: str, reason: str) -> None:
        """Count a rejected message and log it (at most once a second per node)."""
        self.counters.drop(topic, reason)
        now_s = time.monotonic()
        if now_s - self._last_drop_log_s > 1.0:
            self._last_drop_log_s = now_s
            self.get_logger().warning(
                f"dropped a message on {topic}: {reason} ({self.counters.dropped_total()} dropped so far)"
            )

    def watch(self, topic: str, parameter: str, expected_hz: float) -> None:
        """Grade the input ``topic`` on /diagnostics; its expected rate is the read-only ROS parameter ``parameter``
        [Hz] (default ``expected_hz``; 0 = no rate and no silence check)."""
        if parameter not in self.watched_rates:
            raise ValueError(f"{type(self).__name__}.watched_rates does not list {parameter!r}")
        rate = float(self.declare_parameter(
            parameter, float(expected_hz),
            ParameterDescriptor(description=f"expected rate of {topic} (/diagnostics warns under half of it; 0 = "
                                f"not checked) [Hz]; default {expected_hz:g}", read_only=True)).value)
        self._watches.append(Watch(topic, rate, self._input_timeout_s if rate > 0 else 0.0))
        self.health = InputHealth(self._watches, window_s=self._diag_window_s)

    def health_events(self) -> int:
        """A running count of the node's events that need attention (ERROR within the window); 0 by default."""
        return 0

    def set_diagnostic(self, key: str, value: object) -> None:
        """A node-specific figure to publish with the counters (update time, model id, ...)."""
        self._diag_extra[key] = str(value)

    def publish_diagnostics(self) -> None:
        level, message, graded = OK, "ok", ()
        if self.health is not None:
            dropped = {topic: self.counters.dropped_total(topic) for topic, _ in self.counters.dropped}
            report = self.health.update(self.get_clock().now().nanoseconds, self.counters.received, dropped,
                                        self.health_events())
            level, message, graded = report.level, report.message, report.values
        elif self.counters.dropped_total():  # a node without watched inputs: drops only
            level, message = WARN, f"{self.counters.dropped_total()} dropped"
        status = DiagnosticStatus(
            level=bytes([level]),
            name=f"gpr_loc/{self.get_name()}",
            message=message,
            hardware_id=self.get_name(),
            values=[KeyValue(key=k, value=v) for k, v in self.counters.as_key_values()]
            + [KeyValue(key=k, value=v) for k, v in graded]
            + [KeyValue(key="level", value=LEVEL_NAMES[level])]
            + [KeyValue(key=k, value=v) for k, v in sorted(self._diag_extra.items())],
        )
        header = Header(stamp=self.get_clock().now().to_msg())
        self._diag_pub.publish(DiagnosticArray(header=header, status=[status]))
