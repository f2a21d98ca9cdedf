"""The shipped parameters YAML is generated from the configs and validates back into them."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from gpr_common.errors import ConfigError
from gpr_graph.graph import GRAPH, default_params_file
from gpr_graph.params import load_params_file, render_params_yaml

REPO = Path(__file__).resolve().parents[3]


def test_the_shipped_yaml_is_exactly_what_the_configs_render():
    shipped = default_params_file()
    assert shipped == REPO / "src" / "gpr_fusion" / "config" / "gpr_loc.yaml"
    assert shipped.read_text() == render_params_yaml(), "regenerate: gpr-loc launch --write-params FILE"


def test_the_shipped_yaml_loads_into_the_default_configs():
    configs = load_params_file(default_params_file())
    for spec in GRAPH:
        assert configs[spec.name] == spec.config_class()()


def test_every_parameter_line_carries_a_comment_with_its_default():
    lines = render_params_yaml().splitlines()
    for i, line in enumerate(lines):
        if line.startswith("    ") and not line.lstrip().startswith("#"):
            assert lines[i - 1].lstrip().startswith("# ") and "default " in lines[i - 1], line


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("gpr_odom:\n  ros__parameters:\n    gate: maybe\n", "gpr_odom.gate: expected bool"),
        ("gpr_odom:\n  ros__parameters:\n    match_buffer: 0\n", "gpr_odom.match_buffer: 0 is below the minimum 1"),
        ("gpr_odm:\n  ros__parameters: {}\n", "unknown node 'gpr_odm'"),
        ("gpr_odom: [1, 2]\n", "section 'gpr_odom' must hold a 'ros__parameters' mapping"),
        ("gpr_odom:\n  ros__parameters:\n    gate: [\n", "not valid YAML"),
        ("gpr_loc_launch:\n  remap: {imu: /robot/imu}\n", "must be absolute topic names"),
        ("gpr_loc_launch:\n  remaps: {}\n", "may hold only 'remap'"),
    ],
)
def test_a_bad_params_file_gives_one_error_naming_the_file(tmp_path, text, message):
    path = tmp_path / "p.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_params_file(path)
    assert str(path) in str(info.value) and message in str(info.value)


def test_the_ros2_launch_file_starts_the_same_nodes_as_the_launcher():
    launch = REPO / "src" / "gpr_fusion" / "launch" / "gpr_loc.launch.py"
    tree = ast.parse(launch.read_text())
    nodes = next(ast.literal_eval(n.value) for n in tree.body
                 if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "NODES")
    assert nodes == [(s.package, s.executable, s.name) for s in GRAPH]


def test_the_launchers_section_is_read_apart_and_stripped_from_what_the_nodes_get(tmp_path):
    import yaml

    from gpr_graph.params import launch_section, node_sections_yaml

    path = tmp_path / "p.yaml"
    path.write_text("gpr_loc_launch:\n  remap:\n    /imu/data: /robot/imu\n"
                    "gpr_fusion:\n  ros__parameters:\n    publish_tf: false\n")
    assert launch_section(path) == {"/imu/data": "/robot/imu"}
    assert load_params_file(path)["gpr_fusion"].publish_tf is False
    assert yaml.safe_load(node_sections_yaml(path)) == {"gpr_fusion": {"ros__parameters": {"publish_tf": False}}}
