"""Start the node graph one process per node, watch it, and stop it cleanly.

Each node runs as `python -m <module> --ros-args --params-file FILE [-p use_sim_time:=true]`
in its own session (so a Ctrl-C in the terminal reaches only the launcher), with stdout and
stderr in `<log_dir>/<node>.log`. On SIGINT/SIGTERM the launcher sends SIGINT to every node,
then, after `grace_s`, SIGUSR1 (the node writes its threads' stacks to its log) and SIGTERM, then
SIGKILL. With `fail_fast` the first node that exits on its own stops the whole graph; with
`respawn` a node that died is started again (and counted).

No rclpy here: the launcher only manages processes.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from gpr_graph.graph import GRAPH, NodeSpec


@dataclass
class Child:
    """One running node process and what happened to it."""

    spec: NodeSpec
    log_path: Path
    proc: subprocess.Popen | None = None
    restarts: int = 0
    exit_codes: list[int] = field(default_factory=list)
    started_s: float = 0.0  # time.monotonic() of the last start
    quick_exits: int = 0  # exits in a row within RESPAWN_STABLE_S of their start
    restart_at_s: float | None = None  # when a respawn is due


@dataclass(frozen=True)
class LaunchOptions:
    """How to run the graph."""

    params_file: Path
    log_dir: Path
    nodes: tuple[NodeSpec, ...] = GRAPH
    use_sim_time: bool = False
    fail_fast: bool = False
    respawn: bool = False
    grace_s: float = 5.0
    extra_ros_args: tuple[str, ...] = ()


#: A node that ran this long before it died is restarted at once; one that died sooner waits
#: RESPAWN_FIRST_DELAY_S, doubling with every quick exit in a row up to RESPAWN_MAX_DELAY_S.
RESPAWN_STABLE_S = 10.0
RESPAWN_FIRST_DELAY_S = 0.5
RESPAWN_MAX_DELAY_S = 30.0


def respawn_delay_s(quick_exits: int) -> float:
    """Seconds before a respawn after `quick_exits` exits in a row that came soon after a start."""
    return 0.0 if quick_exits <= 0 else min(RESPAWN_FIRST_DELAY_S * 2.0 ** (quick_exits - 1), RESPAWN_MAX_DELAY_S)


def node_command(spec: NodeSpec, options: LaunchOptions) -> list[str]:
    """The command line that starts one node, as `ros2 run` would with a params file."""
    cmd = [sys.executable, "-m", spec.module, "--ros-args", "-r", f"__node:={spec.name}",
           "--params-file", str(options.params_file)]
    if options.use_sim_time:
        cmd += ["-p", "use_sim_time:=true"]
    return cmd + list(options.extra_ros_args)


class Launcher:
    """Runs the graph until asked to stop (or, with fail_fast, until a node dies)."""

    def __init__(self, options: LaunchOptions, *, log: Callable[[str], None] | None = None) -> None:
        self.options = options
        self.children = [Child(spec, options.log_dir / f"{spec.name}.log") for spec in options.nodes]
        self._stop_requested = False
        self._log = log or (lambda line: print(f"[launch] {line}", file=sys.stderr, flush=True))

    def request_stop(self, *_: object) -> None:
        self._stop_requested = True

    def _start(self, child: Child) -> None:
        child.log_path.parent.mkdir(parents=True, exist_ok=True)
        with open(child.log_path, "ab") as log_file:
            child.proc = subprocess.Popen(
                node_command(child.spec, self.options),
                stdin=subprocess.DEVNULL,
                stdout=log_file,
                stderr=subprocess.STDOUT,
                start_new_session=True,
                preexec_fn=_die_with_parent,
            )
        child.started_s = time.monotonic()
        child.restart_at_s = None
        self._log(f"started {child.spec.name} (pid {child.proc.pid}, log {child.log_path})")

    def run(self, *, poll_s: float = 0.1) -> int:
        """Start every node, supervise, stop on request. Returns 0 when every node stopped cleanly."""
        for child in self.children:
            self._start(child)
        failed = False
        while not self._stop_requested:
            for child in self.children:
                if child.proc is None and child.restart_at_s is not None and time.monotonic() >= child.restart_at_s:
                    self._start(child)
                rc = child.proc.poll() if child.proc else None
                if rc is None:
                    continue
                child.exit_codes.append(rc)
                self._log(f"{child.spec.name} exited with code {rc}; see {child.log_path}")
                if self.options.respawn:
                    quick = time.monotonic() - child.started_s < RESPAWN_STABLE_S
                    child.quick_exits = child.quick_exits + 1 if quick else 0
                    delay_s = respawn_delay_s(child.quick_exits)
                    child.restarts += 1
                    self._log(f"respawning {child.spec.name} (restart {child.restarts})"
                              + (f" in {delay_s:g} s: it died {child.quick_exits} time(s) in a row soon after start"
                                 if delay_s else ""))
                    child.proc, child.restart_at_s = None, time.monotonic() + delay_s
                elif self.options.fail_fast:
                    failed = True
                    self._stop_requested = True
                    break
                else:
                    child.proc = None
            time.sleep(poll_s)
        codes = self.stop()
        if failed:
            return 1
        return 0 if all(rc == 0 for rc in codes.values()) else 1

    def stop(self) -> dict[str, int]:
        """SIGINT every running node, escalate after the grace period; returns the exit codes."""
        running = [c for c in self.children if c.proc is not None and c.proc.poll() is None]
        for child in running:
            _signal(child.proc, signal.SIGINT)
        deadline = time.monotonic() + self.options.grace_s
        for sig, wait_s in ((signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
            while time.monotonic() < deadline and any(c.proc.poll() is None for c in running):
                time.sleep(0.05)
            late = [c for c in running if c.proc.poll() is None]
            for child in late:
                note = ""
                if sig == signal.SIGTERM:  # first its stacks into its log (`gpr_common.ros.runner`): where it hangs
                    _signal(child.proc, signal.SIGUSR1)
                    note = f" (its threads' stacks are in {child.log_path})"
                self._log(f"{child.spec.name} did not stop in time: sending {sig.name}{note}")
                _signal(child.proc, sig)
            deadline = time.monotonic() + wait_s
        codes = {}
        for child in self.children:
            if child.proc is not None:
                codes[child.spec.name] = child.proc.wait()
            elif child.exit_codes:
                codes[child.spec.name] = child.exit_codes[-1]
        bad = {name: rc for name, rc in codes.items() if rc != 0}
        self._log("stopped: " + (", ".join(f"{n} exited {rc}" for n, rc in bad.items()) or "all nodes exited 0"))
        return codes


def _die_with_parent() -> None:
    """In the child, before exec: SIGTERM it if the launcher dies (even by SIGKILL), so no node is orphaned."""
    if sys.platform.startswith("linux"):
        import ctypes

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def _signal(proc: subprocess.Popen, sig: signal.Signals) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.kill(proc.pid, sig)


def install_stop_handlers(launcher: Launcher, signals: Sequence[int] = (signal.SIGINT, signal.SIGTERM)) -> None:
    """Route SIGINT/SIGTERM to `launcher.request_stop` (the main loop then stops the nodes)."""
    for sig in signals:
        signal.signal(sig, launcher.request_stop)
