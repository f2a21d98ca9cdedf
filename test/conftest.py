"""Test-session set-up shared by every test.

ROS isolation: each pytest session takes a ROS_DOMAIN_ID of its own (held by a lock file for
the whole session, so two runs on one machine never share one) and keeps discovery on this
host (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST). Nodes started by tests inherit both.
"""

from __future__ import annotations

import fcntl
import os
import signal
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _claim_domain_id() -> tuple[int, object]:
    for domain_id in range(11, 100):
        handle = open(f"/tmp/gpr_loc_test_domain_{domain_id}.lock", "w")  # noqa: SIM115 - held all session
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        return domain_id, handle
    raise RuntimeError("no free ROS_DOMAIN_ID between 11 and 99 for this test session")


_DOMAIN_ID, _DOMAIN_LOCK = _claim_domain_id()
os.environ["ROS_DOMAIN_ID"] = str(_DOMAIN_ID)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_LOCALHOST_ONLY", None)


class NodeProcess:
    """A node (or any command) in its own process and session, output in a log file."""

    def __init__(self, cmd: list[str], log_path: Path) -> None:
        self.cmd = cmd
        self.log_path = log_path
        self._log = open(log_path, "wb")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=self._log,
                                     stderr=subprocess.STDOUT, start_new_session=True)

    def interrupt(self, timeout_s: float = 10.0) -> int:
        """SIGINT, wait; returns the exit code (SIGKILL and -9 after the timeout)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            return self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait()
        finally:
            self._log.close()

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors="replace")


@pytest.fixture
def start_process(tmp_path: Path) -> Iterator[Callable[..., NodeProcess]]:
    """Start commands in their own processes; all are interrupted at the end of the test."""
    started: list[NodeProcess] = []

    def start(*cmd: str, name: str | None = None) -> NodeProcess:
        log = tmp_path / f"{name or Path(cmd[0]).name}-{len(started)}.log"
        process = NodeProcess(list(cmd), log)
        started.append(process)
        return process

    yield start
    for process in started:
        process.interrupt()


class Probe:
    """An rclpy node in the test process, in a context of its own, for watching the graph."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(f"pytest_probe_{os.getpid()}", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, predicate: Callable[[], bool], timeout_s: float) -> bool:
        """Spin until `predicate()` holds or the timeout passes; returns the predicate's last value."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.05)
        return predicate()

    def spin_for(self, duration_s: float) -> None:
        self.spin_until(lambda: False, duration_s)

    def close(self) -> None:
        self.node.destroy_node()
        self._rclpy.shutdown(context=self.context)


@pytest.fixture
def probe() -> Iterator[Probe]:
    """A probe node; destroyed after the test."""
    probe = Probe()
    yield probe
    probe.close()


STUCK_NODE_SOURCE = """
import threading

from rclpy.node import Node

from gpr_common.ros.runner import run_node


class StuckTeardown(Node):
    def __init__(self):
        super().__init__("stuck_teardown")

    def destroy_node(self):
        threading.Event().wait()  # a teardown that never returns, as a middleware deadlock would not


if __name__ == "__main__":
    raise SystemExit(run_node(StuckTeardown))
"""


@pytest.fixture
def stuck_node_module(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> str:
    """The name of a module, importable by child processes, whose node ``stuck_teardown`` runs under
    `gpr_common.ros.runner.run_node` and hangs in ``destroy_node``."""
    folder = tmp_path / "stuck"
    folder.mkdir()
    (folder / "stuck_teardown_node.py").write_text(STUCK_NODE_SOURCE)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(folder), os.environ.get("PYTHONPATH")])))
    return "stuck_teardown_node"


TINY_T0_NS = 1_613_063_708_123_456_789


@pytest.fixture
def tiny_sequence(tmp_path: Path) -> Path:
    """Three seconds of sensor data in the CMU-GPR layout (random values, stamps floats would round).

    For tests of formats and plumbing; physics comes from the generator (gpr_sim).
    """
    import numpy as np

    from bag_convert.csv_io import write_sequence
    from bag_convert.tables import GprTable, ImuTable, TotalStationTable, WheelTable

    rng = np.random.default_rng(7)
    t_gpr = TINY_T0_NS + np.arange(60) * 50_000_001
    t_imu = TINY_T0_NS + 3 + np.arange(600) * 5_000_000
    t_we = TINY_T0_NS + 7 + np.arange(300) * 10_000_000
    t_ts = TINY_T0_NS + 11 + np.arange(15) * 200_000_000
    tables = {
        "gpr": GprTable(t_ns=t_gpr, counts=rng.integers(-32768, 32767, (t_gpr.size, 201)).astype(np.int16)),
        "imu": ImuTable(t_ns=t_imu, accel_mps2=rng.normal(0, 1, (t_imu.size, 3)) + [0, 0, 9.81],
                        gyro_radps=rng.normal(0, 0.1, (t_imu.size, 3)),
                        orient_wxyz=np.tile([1.0, 0.0, 0.0, 0.0], (t_imu.size, 1))),
        "wheel": WheelTable(t_ns=t_we, dist_m=np.round(np.linspace(0, 1.5, t_we.size) / 6e-4) * 6e-4),
        "total_station": TotalStationTable(t_ns=t_ts, pos_m=rng.normal(0, 1, (t_ts.size, 3))),
    }
    name = f"{TINY_T0_NS // 10**9}-{TINY_T0_NS % 10**9}-nsh_b-cmu-gpr"
    return write_sequence(tables, tmp_path / "data", name=name)


@pytest.fixture
def one_torch_thread():
    """One torch intra-op thread for the test: the networks of the tests are tiny, and on a busy 2-core machine a
    second thread only waits (each small op's barrier can stall a scheduler time slice)."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
