"""`colcon build` of ros2_ws with colcon from PyPI against the venv's Jazzy wheels, and an installed node that
runs the way `ros2 run` would start it (its executable from install/, the workspace's setup sourced)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.slow, pytest.mark.ros]

ROOT = Path(__file__).resolve().parents[1]
VENV = Path(sys.executable).parent.parent


@pytest.fixture(scope="module")
def workspace(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """ros2_ws built into a temporary build / install / log tree (about 30 s)."""
    ws = tmp_path_factory.mktemp("colcon")
    env = {**os.environ, "PATH": f"{VENV / 'bin'}{os.pathsep}{os.environ.get('PATH', '')}",
           "AMENT_PREFIX_PATH": str(VENV), "CMAKE_PREFIX_PATH": str(VENV)}
    cmd = [str(VENV / "bin" / "colcon"), "--log-base", str(ws / "log"), "build",
           "--base-paths", str(ROOT / "ros2_ws" / "src"), "--build-base", str(ws / "build"),
           "--install-base", str(ws / "install"),
           "--cmake-args", f"-DPython3_EXECUTABLE={sys.executable}", "-DBUILD_TESTING=OFF"]
    done = subprocess.run(cmd, cwd=ws, env=env, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return ws


def test_colcon_builds_every_package_of_the_workspace(workspace: Path):
    installed = {p.name for p in (workspace / "install").iterdir() if p.is_dir()}
    assert {"gpr_msgs", "gpr_common", "gpr_preproc", "gpr_saliency", "gpr_odom", "gpr_fusion"} <= installed
    for package, script in (("gpr_preproc", "gpr_preproc_node"), ("gpr_saliency", "gpr_saliency_node"),
                            ("gpr_odom", "gpr_odom_node"), ("gpr_fusion", "gpr_fusion_node")):
        assert (workspace / "install" / package / "lib" / package / script).is_file()  # where ros2 run looks
    assert not list((ROOT / "src").glob("*/build")), "colcon wrote into the source tree"


def test_an_installed_node_imports_from_install_and_publishes_its_diagnostics(workspace: Path, probe, start_process):
    from diagnostic_msgs.msg import DiagnosticArray

    from gpr_common.ros.qos import RELIABLE_QOS

    install = workspace / "install"
    where = subprocess.run(["sh", "-c", f". {install}/setup.sh && {sys.executable} -c "
                            "'import gpr_fusion, gpr_msgs.msg; print(gpr_fusion.__file__); print(gpr_msgs.__file__)'"],
                           capture_output=True, text=True, timeout=60)
    assert where.returncode == 0, where.stderr
    assert all(line.startswith(str(install)) for line in where.stdout.split()), where.stdout
    reports: list = []
    probe.node.create_subscription(DiagnosticArray, "/diagnostics",
                                   lambda m: reports.extend(s for s in m.status if s.name == "gpr_loc/gpr_fusion"),
                                   RELIABLE_QOS)
    node = start_process("sh", "-c", f". {install}/setup.sh && exec {install}/gpr_fusion/lib/gpr_fusion/"
                         "gpr_fusion_node --ros-args -p diagnostics_period_s:=0.2", name="gpr_fusion")
    assert probe.spin_until(lambda: len(reports) >= 2, timeout_s=60), node.output()
    assert node.interrupt() == 0
    assert "Traceback" not in node.output()
