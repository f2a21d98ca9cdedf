"""The reliability suite's bookkeeping: every test records what it tried and what survived.

A test asks for the ``trials`` fixture and calls ``trials.record(area, case, tried=..., survived=...)``
once per case (``tried``: how many bad inputs or faults it applied; ``survived``: how many of them
the graph came through as required). With ``GPR_LOC_RELIABILITY_JSON`` set (``make reliability``),
the session writes every record to that file; ``python -m gpr_loc.reliability README.md`` renders it
as the README's summary table. Without the variable nothing is written.

The graph tests start the launched graph and a replay of their bag with ``launch_and_replay``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import pytest

_RECORDS: list[Trial] = []


@dataclass(frozen=True)
class Trial:
    """One row of the summary: ``area`` (e.g. "bad messages"), ``component`` (node or tool), ``case``."""

    area: str
    component: str
    case: str
    tried: int
    survived: int
    test: str


class Trials:
    def __init__(self, test: str) -> None:
        self._test = test

    def record(self, area: str, component: str, case: str, *, tried: int, survived: int) -> None:
        if tried < 1 or not 0 <= survived <= tried:
            raise ValueError(f"trial {case!r}: tried {tried}, survived {survived}")
        _RECORDS.append(Trial(area, component, case, int(tried), int(survived), self._test))


@pytest.fixture
def trials(request: pytest.FixtureRequest) -> Trials:
    return Trials(request.node.nodeid)


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    out = os.environ.get("GPR_LOC_RELIABILITY_JSON")
    if not out:
        return
    rows = sorted((asdict(r) for r in _RECORDS), key=lambda r: (r["area"], r["component"], r["case"]))
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(json.dumps({"exit_status": int(exitstatus), "trials": rows}, indent=1) + "\n")


#: what a replay waits for: the fusion node's IMU, the preproc node's traces, both wheel readers
GRAPH_SUBSCRIBERS = ("/imu/data", "/gpr/trace", "/wheel/odometry:2")


@pytest.fixture
def launch_and_replay(start_process, tmp_path: Path):  # noqa: ANN001, ANN201
    """``start(bag, rate, launch_flags, replay_flags) -> (launcher, replay)``: `gpr-loc launch
    --use-sim-time` (logs in ``tmp_path / "logs"``) as a started process, then `gpr-loc replay BAG
    --rate RATE` waiting for the graph's subscribers, as a Popen with text pipes."""

    def start(bag: Path, rate: float, launch_flags: tuple[str, ...] = (), replay_flags: tuple[str, ...] = ()):  # noqa: ANN202
        launcher = start_process(sys.executable, "-m", "gpr_loc.cli", "launch", "--use-sim-time", *launch_flags,
                                 "--log-dir", str(tmp_path / "logs"), name="launch")
        replay = subprocess.Popen([sys.executable, "-m", "gpr_loc.cli", "replay", str(bag), "--rate", str(rate),
                                   *replay_flags, "--wait-for", *GRAPH_SUBSCRIBERS],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        return launcher, replay

    return start
