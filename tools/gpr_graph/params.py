"""The graph's parameters file: ROS 2 `--params-file` YAML, one section per node.

`render_params_yaml()` writes it from the node configs (every value commented with meaning,
unit, range and default); `load_params_file()` reads one back and validates it against the
same configs, so a typo or an out-of-range value is caught before any node starts.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from gpr_common.config import Config
from gpr_common.errors import ConfigError
from gpr_graph.graph import BY_NAME, GRAPH, NodeSpec

#: Parameters rclpy itself understands; allowed in every node's section.
ROS_PARAMETERS = ("use_sim_time", "diagnostics_period_s", "max_stamp_future_s", "diagnostics_window_s",
                  "input_timeout_s")
RATE_SUFFIX = "_expected_rate_hz"
"""A node's expected input rates (`gpr_common.ros.node.GprNode.watch`) end so; the node checks their names."""

_HEADER = """\
# gpr-loc parameters: one section per node, ROS 2 --params-file format.
# Generated from the node configs by `gpr-loc launch --write-params FILE`; every value is
# documented as: meaning [unit]; range; default. Start the graph with
#   gpr-loc launch --params THIS_FILE            (this machine, one process per node)
#   ros2 launch gpr_fusion gpr_loc.launch.py params:=THIS_FILE   (a real ROS 2 Jazzy install)
"""


def _yaml_value(value: object) -> str:
    return yaml.safe_dump(value, default_flow_style=True, width=1000).strip().removesuffix("...").strip()


def render_params_yaml(nodes: tuple[NodeSpec, ...] = GRAPH) -> str:
    """The commented YAML of the defaults of every node's config."""
    lines = [_HEADER]
    for spec in nodes:
        cls = spec.config_class()
        lines += [f"# {spec.name}: {spec.summary}", f"{spec.name}:", "  ros__parameters:"]
        for p in cls.specs():
            lines.append(f"    # {p.doc()}")
            default = list(p.default) if isinstance(p.default, tuple) else p.default
            lines.append(f"    {p.name}: {_yaml_value(default)}")
        lines.append("")
    return "\n".join(lines)


LAUNCH_SECTION = "gpr_loc_launch"
"""The launcher's own section of a parameters file (not a node; stripped before the nodes read the file):
``remap``, a mapping of topic names to the names to use instead, for every node."""


def launch_section(path: Path) -> dict[str, str]:
    """The ``remap`` table of a params file's launcher section ({} without one); ConfigError names the file."""
    doc = _read_yaml(path)
    section = doc.get(LAUNCH_SECTION) or {}
    if not isinstance(section, dict) or set(section) - {"remap"}:
        raise ConfigError(f"{path}: section '{LAUNCH_SECTION}' may hold only 'remap' (a mapping of topic names)")
    remap = section.get("remap") or {}
    if not isinstance(remap, dict):
        raise ConfigError(f"{path}: {LAUNCH_SECTION}.remap must map topic names to topic names")
    for a, b in remap.items():
        if not (isinstance(a, str) and isinstance(b, str) and a.startswith("/") and b.startswith("/")):
            raise ConfigError(f"{path}: {LAUNCH_SECTION}.remap: {a!r}: {b!r} must be absolute topic names")
    return dict(remap)


def node_sections_yaml(path: Path) -> str:
    """The params file without its launcher section: what the nodes' --params-file gets."""
    doc = _read_yaml(path)
    doc.pop(LAUNCH_SECTION, None)
    return yaml.safe_dump(doc, sort_keys=False)


def _read_yaml(path: Path) -> dict:
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read parameters file ({exc.strerror})") from None
    try:
        doc = yaml.safe_load(text) or {}
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f":{mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{path}{where}: not valid YAML ({getattr(exc, 'problem', exc)})") from None
    if not isinstance(doc, dict):
        raise ConfigError(f"{path}: expected a mapping of node names to sections")
    return doc


def load_params_file(path: Path) -> dict[str, Config]:
    """Validate a params file; returns each node's config. Errors name the file and the key."""
    doc = _read_yaml(path)
    launch_section(path)
    configs: dict[str, Config] = {}
    for node, section in doc.items():
        if node == LAUNCH_SECTION:
            continue
        if node not in BY_NAME:
            raise ConfigError(f"{path}: unknown node '{node}' (known: {', '.join(BY_NAME)})")
        values = (section or {}).get("ros__parameters", {}) if isinstance(section, dict) else None
        if not isinstance(values, dict):
            raise ConfigError(f"{path}: section '{node}' must hold a 'ros__parameters' mapping")
        values = {k: v for k, v in values.items() if k not in ROS_PARAMETERS and not k.endswith(RATE_SUFFIX)}
        configs[node] = BY_NAME[node].config_class().from_mapping(values, source=f"{path} [{node}]")
    return configs
