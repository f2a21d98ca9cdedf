"""Every core module imports with rclpy and the message packages blocked; fusion never needs torch."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
CORE_ROOTS = [REPO / "src" / name / name for name in
              ("gpr_common", "gpr_preproc", "gpr_saliency", "gpr_odom", "gpr_fusion")]
CORE_ROOTS += [REPO / "tools" / name for name in ("gpr_sim", "bag_convert", "gpr_eval")]
BLOCKED_ROS = ["rclpy", "std_msgs", "sensor_msgs", "nav_msgs", "geometry_msgs", "diagnostic_msgs",
               "builtin_interfaces", "rosgraph_msgs", "gpr_msgs", "tf2_msgs", "rcl_interfaces"]


def core_modules(root: Path) -> list[str]:
    """Dotted names of the modules under `root`, leaving out the ros/ adapters."""
    names = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root.parent).with_suffix("")
        if "ros" in rel.parts[1:]:
            continue
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        names.append(".".join(parts))
    return names


def import_blocked(modules: list[str], blocked: list[str]) -> subprocess.CompletedProcess:
    code = textwrap.dedent(
        f"""
        import importlib, sys
        for name in {blocked!r}:
            sys.modules[name] = None
        for module in {modules!r}:
            importlib.import_module(module)
        """
    )
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("root", [r for r in CORE_ROOTS if r.is_dir()], ids=lambda r: r.name)
def test_core_modules_import_with_rclpy_and_messages_blocked(root):
    modules = core_modules(root)
    assert modules
    result = import_blocked(modules, BLOCKED_ROS)
    assert result.returncode == 0, result.stderr


def test_gpr_fusion_core_imports_without_torch():
    result = import_blocked(core_modules(REPO / "src" / "gpr_fusion" / "gpr_fusion"), [*BLOCKED_ROS, "torch"])
    assert result.returncode == 0, result.stderr


def test_the_ros_adapters_are_really_left_out():
    assert not [m for m in core_modules(REPO / "src" / "gpr_preproc" / "gpr_preproc") if ".ros" in m]
