"""`run_node`: a node stuck where no Python signal handler runs still says where, and still exits."""

from __future__ import annotations

import signal
import sys
import time

import pytest

from gpr_common.ros.runner import TEARDOWN_TIMEOUT_S

pytestmark = pytest.mark.ros


def test_a_teardown_that_hangs_writes_the_stacks_and_exits_1_after_the_timeout(probe, start_process,
                                                                               stuck_node_module):
    node = start_process(sys.executable, "-m", stuck_node_module, name="stuck")
    assert probe.spin_until(lambda: "stuck_teardown" in probe.node.get_node_names(), timeout_s=30), node.output()
    t0 = time.monotonic()
    node.proc.send_signal(signal.SIGINT)
    rc = node.proc.wait(timeout=TEARDOWN_TIMEOUT_S + 10.0)
    took_s = time.monotonic() - t0
    out = node.output()
    assert rc == 1, out
    assert TEARDOWN_TIMEOUT_S - 0.5 <= took_s < TEARDOWN_TIMEOUT_S + 5.0, out
    assert "Timeout (0:00:03)!" in out
    assert "in destroy_node" in out  # the frame it hangs in


def test_sigusr1_writes_every_threads_stack_to_the_log_and_the_node_goes_on(probe, start_process):
    node = start_process(sys.executable, "-m", "gpr_preproc.ros.node", name="gpr_preproc")
    assert probe.spin_until(lambda: "gpr_preproc" in probe.node.get_node_names(), timeout_s=30), node.output()
    node.proc.send_signal(signal.SIGUSR1)
    deadline = time.monotonic() + 10.0

    def dumped(text: str) -> bool:  # the whole stack, down to the node's loop: the dump is written in pieces
        return "in spin_once" in text or "in run_node" in text

    while not dumped(node.output()) and time.monotonic() < deadline:
        time.sleep(0.1)
    out = node.output()
    assert "in spin_once" in out or "in run_node" in out, out
    assert node.proc.poll() is None, out
    assert node.interrupt() == 0, node.output()
