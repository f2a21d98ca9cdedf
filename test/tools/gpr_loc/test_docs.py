"""The README shows the two commands first and its parameter tables match the configs."""

from __future__ import annotations

from pathlib import Path

from gpr_graph.graph import GRAPH
from gpr_loc.docs import render_parameter_tables, update_readme

README = Path(__file__).resolve().parents[3] / "README.md"


def test_the_readme_parameter_tables_are_what_the_configs_render():
    text = README.read_text()
    assert update_readme(text) == text, "regenerate: python -m gpr_loc.docs README.md"


def test_every_parameter_of_every_node_is_in_the_readme():
    text = README.read_text()
    for spec in GRAPH:
        for p in spec.config_class().specs():
            assert f"| `{p.name}` |" in text


def test_the_first_code_block_of_the_readme_is_the_two_make_commands():
    first_block = README.read_text().split("```")[1]
    commands = [line.split("#")[0].strip() for line in first_block.splitlines()[1:] if line.strip()]
    assert commands == ["make demo", "make test"]
    assert README.read_text().index("make demo") < 1200  # on the first screen


def test_rendered_tables_have_one_row_per_parameter():
    rows = [line for line in render_parameter_tables().splitlines() if line.startswith("| `")]
    assert len(rows) == sum(len(spec.config_class().specs()) for spec in GRAPH)
