"""Run one node in its own process, with the shutdown pattern that held in every trial.

`rclpy.init` without rclpy's signal handlers; SIGINT/SIGTERM set a flag; the executor spins
in short slices until the flag; then the node is destroyed and the context shut down. The
stock `rclpy.spin` + `KeyboardInterrupt` pattern crashed on shutdown (docs/DESIGN.md, section 4.9).

Two escapes for a process stuck in a C call, where no Python signal handler runs (`faulthandler`
works from C): SIGUSR1 writes every thread's Python stack to stderr (the node's log) and the node
goes on; and a teardown (executor, node, context) that has not finished `TEARDOWN_TIMEOUT_S` after
the stop writes the stacks under a ``Timeout`` line and exits with code 1, instead of waiting for
a SIGKILL.
"""

from __future__ import annotations

import faulthandler
import re
import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import rclpy
import yaml
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from gpr_common.errors import GprLocError

#: Seconds the teardown after a stop may take before the process dumps its stacks and exits 1;
#: under the launcher's grace period (`gpr_graph.launcher.LaunchOptions.grace_s`, 5 s).
TEARDOWN_TIMEOUT_S = 3.0


def params_files(args: Sequence[str]) -> list[str]:
    """The files named by ``--params-file FILE`` in the ``--ros-args`` part of a command line."""
    files, in_ros_args = [], False
    for i, arg in enumerate(args):
        if arg == "--ros-args":
            in_ros_args = True
        elif arg == "--":
            in_ros_args = False
        elif in_ros_args and arg == "--params-file" and i + 1 < len(args):
            files.append(args[i + 1])
    return files


def check_params_files(args: Sequence[str]) -> None:
    """Raise `GprLocError` naming the file (and line) for a params file that cannot be read or parsed.

    rcl would refuse it too, but with a log line, an RCLError and a traceback.
    """
    for name in params_files(args):
        try:
            text = Path(name).read_text()
        except OSError as exc:
            raise GprLocError(f"{name}: cannot read parameters file ({exc.strerror})") from None
        try:
            yaml.safe_load(text)
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f":{mark.line + 1}" if mark is not None else ""
            raise GprLocError(f"{name}{where}: not valid YAML ({getattr(exc, 'problem', None) or exc})") from None


def run_node(make_node: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """Create the node, spin it until SIGINT/SIGTERM, shut down cleanly; returns the exit code.

    A `GprLocError` while building the node (bad parameters, a missing model file), an unreadable
    params file or arguments rcl refuses are printed as one line on stderr and give exit code 2,
    without a traceback.
    """
    stop = {"requested": False}

    def request_stop(signum: int, frame: object) -> None:
        stop["requested"] = True

    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    argv = list(args) if args is not None else sys.argv
    try:
        check_params_files(argv)
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except GprLocError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # rclpy's RCLError for arguments rcl refuses is no GprLocError
        text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        text = re.sub(r", at /[^,]*:[0-9]+", "", text)  # rcl's source locations
        print(f"error: cannot start the node: {type(exc).__name__}: {text}", file=sys.stderr)
        return 2
    node = None
    executor = None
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
        faulthandler.dump_traceback_later(TEARDOWN_TIMEOUT_S, exit=True)
        # the executor's own shutdown before the context's: left to its __del__, it may run after
        # try_shutdown and print a traceback (InvalidHandle) into the node's log
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        faulthandler.cancel_dump_traceback_later()
