"""Run a bag through the live node graph, the way an integrator would, and keep what it published.

Three processes besides the nodes, all started as a user would start them:
`gpr-loc launch --use-sim-time` (one process per node), `gpr-loc record` (the graph's outputs and
the ground truth), and `gpr-loc replay`, which waits until the graph's inputs have their
subscribers before it sends the first message. When the replay is done and the pipeline has
drained, the recorder and the graph get SIGINT.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from gpr_common.errors import GprLocError

#: Inputs of the graph (and the recorder's ground truth) the replayer waits for.
WAIT_FOR = ("/gpr/trace", "/imu/data", "/wheel/odometry:2", "/ground_truth/position")  # wheel: fusion + gpr_odom
RECORD = ("/odometry", "/ground_truth/position", "/gpr/bscan_pair", "/gpr/saliency", "/gpr/velocity",
          "/diagnostics")


@dataclass(frozen=True)
class OnlineRun:
    """Where one online run left its results."""

    record_bag: Path
    log_dir: Path
    replay_output: str
    record_output: str
    #: set when the run completed but a node did not stop cleanly afterwards (needed SIGTERM/SIGKILL)
    stop_warning: str | None = None


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "gpr_loc.cli", *args]


def _stop(proc: subprocess.Popen, timeout_s: float = 15.0) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait()


def run_online(bag: Path, out_dir: Path, *, params: Path | None = None, rate: float = 1.0,
               drain_s: float = 3.0, record: tuple[str, ...] = RECORD) -> OnlineRun:
    """Replay `bag` through the graph; returns the recorded bag and logs under `out_dir`."""
    out_dir.mkdir(parents=True, exist_ok=True)
    log_dir, rec_bag, ready = out_dir / "logs", out_dir / "recorded", out_dir / "recorder.ready"
    ready.unlink(missing_ok=True)
    launch_cmd = _cli("launch", "--use-sim-time", "--fail-fast", "--log-dir", str(log_dir))
    if params is not None:
        launch_cmd += ["--params", str(params)]
    with open(out_dir / "launch.log", "wb") as launch_log, open(out_dir / "record.log", "wb") as record_log:
        graph = subprocess.Popen(launch_cmd, stdout=launch_log, stderr=subprocess.STDOUT, start_new_session=True)
        recorder = subprocess.Popen(_cli("record", "-o", str(rec_bag), "--use-sim-time", "--ready-file", str(ready),
                                         *record), stdout=record_log, stderr=subprocess.STDOUT,
                                    start_new_session=True)
        try:
            deadline = time.monotonic() + 60
            while not ready.exists():
                if time.monotonic() > deadline or recorder.poll() is not None or graph.poll() is not None:
                    raise GprLocError(f"online run: the graph or the recorder did not start; see {out_dir}")
                time.sleep(0.1)
            replay = subprocess.Popen(_cli("replay", str(bag), "--rate", str(rate), "--wait-for", *WAIT_FOR,
                                           "--wait-timeout", "60"), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                      text=True)
            while replay.poll() is None and graph.poll() is None:
                time.sleep(0.1)
            if graph.poll() is not None:
                _stop(replay)
                raise GprLocError(f"online run: the graph stopped during the replay; see {out_dir / 'launch.log'}")
            replay_out, replay_err = replay.communicate()
            if replay.returncode != 0:
                raise GprLocError(f"online run: replay failed: {' '.join(replay_err.strip().splitlines()[-1:])}")
            time.sleep(drain_s)
            if graph.poll() is not None:
                raise GprLocError(f"online run: a node died during the replay; see {log_dir}")
        finally:
            rec_rc = _stop(recorder)
            graph_rc = _stop(graph)
    if rec_rc != 0:
        raise GprLocError(f"online run: recorder exited {rec_rc}, graph exited {graph_rc}; see {out_dir}")
    # The replay and the recording are complete here; a node that hangs at its stop is a defect to
    # report, not a reason to throw the run away.
    warning = (None if graph_rc == 0 else
               f"the graph exited {graph_rc} when stopped after the run (see {out_dir / 'launch.log'})")
    return OnlineRun(rec_bag, log_dir, replay_out, (out_dir / "record.log").read_text(), warning)
