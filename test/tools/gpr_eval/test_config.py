"""The evaluation's timing model uses the graph's own constants."""

from __future__ import annotations

import pytest

from gpr_eval.config import EvalConfig


@pytest.mark.ros
def test_the_timing_defaults_are_the_nodes_and_the_replayers_constants():
    from bag_convert.ros.replayer import ReplayOptions
    from gpr_fusion.ros.node import TIMER_CHECK_S

    cfg = EvalConfig()
    assert cfg.fusion_timer_period_s == TIMER_CHECK_S
    assert cfg.clock_period_s == ReplayOptions().clock_period_s


def test_the_preproc_idle_check_default_is_the_nodes_timer_period():
    import ast
    import importlib.util
    from pathlib import Path

    source = Path(importlib.util.find_spec("gpr_preproc").submodule_search_locations[0]) / "ros" / "node.py"
    timers = [n for n in ast.walk(ast.parse(source.read_text())) if isinstance(n, ast.Call)
              and getattr(n.func, "attr", "") == "create_timer"]
    assert [ast.literal_eval(t.args[0]) for t in timers] == [EvalConfig().preproc_idle_check_s]
