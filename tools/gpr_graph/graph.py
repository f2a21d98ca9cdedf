"""The node graph: which nodes exist, how each is started, and which config it takes.

This list is the single source for the launcher, the parameters YAML
(`src/gpr_fusion/config/gpr_loc.yaml`), the README's parameter tables and the ROS 2 launch
file for a real Jazzy install (a test checks that file names the same nodes).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path

from gpr_common.config import Config


@dataclass(frozen=True)
class NodeSpec:
    """One node of the graph: its ROS name, package, console script and config class."""

    name: str
    package: str
    executable: str
    module: str
    config: str  # "module:ClassName"
    summary: str

    def config_class(self) -> type[Config]:
        module_name, class_name = self.config.split(":")
        return getattr(importlib.import_module(module_name), class_name)


GRAPH: tuple[NodeSpec, ...] = (
    NodeSpec(
        name="gpr_preproc",
        package="gpr_preproc",
        executable="gpr_preproc_node",
        module="gpr_preproc.ros.node",
        config="gpr_preproc.config:PreprocConfig",
        summary="raw traces -> preprocessed, overlapping B-scan pairs",
    ),
    NodeSpec(
        name="gpr_saliency",
        package="gpr_saliency",
        executable="gpr_saliency_node",
        module="gpr_saliency.ros.node",
        config="gpr_saliency.config:SaliencyConfig",
        summary="HVS-Net gate decision per B-scan pair",
    ),
    NodeSpec(
        name="gpr_odom",
        package="gpr_odom",
        executable="gpr_odom_node",
        module="gpr_odom.ros.node",
        config="gpr_odom.config:OdomConfig",
        summary="GPR-OdomNet displacement of gated pairs -> forward-velocity observations",
    ),
    NodeSpec(
        name="gpr_fusion",
        package="gpr_fusion",
        executable="gpr_fusion_node",
        module="gpr_fusion.ros.node",
        config="gpr_fusion.config:FusionConfig",
        summary="iSAM2 fusion of IMU, wheel encoder and GPR velocity -> /odometry",
    ),
)

BY_NAME = {spec.name: spec for spec in GRAPH}


def default_params_file() -> Path:
    """The commented parameters YAML of the whole graph, as shipped in src/gpr_fusion/config."""
    import gpr_fusion

    here = Path(gpr_fusion.__file__).resolve().parent
    for candidate in (here.parent / "config", here.parents[3] / "share" / "gpr_fusion" / "config"):
        if (candidate / "gpr_loc.yaml").is_file():
            return candidate / "gpr_loc.yaml"
    return here.parent / "config" / "gpr_loc.yaml"
