"""analyses/params: every experiment's parameters file loads as a graph parameters file and changes the fusion."""

from __future__ import annotations

from pathlib import Path

import pytest

PARAMS = sorted((Path(__file__).resolve().parents[2] / "analyses" / "params").glob("*.yaml"))


def test_the_experiments_folder_holds_parameter_files():
    assert len(PARAMS) >= 7


@pytest.mark.parametrize("path", PARAMS, ids=[p.stem for p in PARAMS])
def test_each_parameters_file_loads_and_sets_some_fusion_field_away_from_its_default(path):
    from gpr_fusion import FusionConfig
    from gpr_graph.params import load_params_file

    configs = load_params_file(path)
    assert configs["gpr_fusion"] != FusionConfig()
    assert path.read_text().lstrip().startswith("#")  # says which experiment it is and how to run it
