"""Run one node in its own process, with the shutdown pattern that held in every trial.

`rclpy.init` without rclpy's signal handlers; SIGINT/SIGTERM set a flag; the executor spins
in short slices until the flag; then the node is destroyed and the context shut down. The
stock `rclpy.spin` + `KeyboardInterrupt` pattern crashed in 2 of 6 runs (field notes).
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from gpr_common.errors import GprLocError


def run_node(make_node: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """Create the node, spin it until SIGINT/SIGTERM, shut down cleanly; returns the exit code.

    A `GprLocError` while building the node (bad parameters, a missing model file) is printed as
    one line on stderr and gives exit code 2, without a traceback.
    """
    stop = {"requested": False}

    def request_stop(signum: int, frame: object) -> None:
        stop["requested"] = True

    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    rclpy.init(args=list(args) if args is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        try:
            node = make_node()
        except GprLocError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop["requested"] and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
        return 0
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
