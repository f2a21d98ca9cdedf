"""The timing harness: per-call wall and CPU time, medians over repeats, per-item blocks, the table, the verdicts."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from gpr_eval import timing


def test_the_figures_are_the_medians_over_the_repeats_of_each_repeats_statistic():
    t = timing.from_samples("update", [[1, 2, 3, 4, 100], [3, 4, 5, 6, 7], [5, 6, 7, 8, 9]],
                            [[1, 1, 1, 1, 1]] * 3, per="update")
    assert (t.repeats, t.calls) == (3, 5)
    np.testing.assert_allclose(t.per_repeat("wall", "p50"), [3, 5, 7])
    np.testing.assert_allclose(t.per_repeat("wall", "max"), [100, 7, 9])
    assert t.median("wall", "p50") == 5.0
    assert t.median("wall", "max") == 9.0
    assert t.per_repeat("wall", "p99")[0] == pytest.approx(4 + 0.96 * 96)  # numpy's linear interpolation
    assert t.median("wall", "mean") == 7.0  # repeat means 22, 5, 7
    assert t.total_s() == pytest.approx(0.035)  # repeat sums 110, 25, 35 ms: the median
    s = t.summary()
    assert s["wall_ms"]["p50"] == 5.0 and s["cpu_ms"] == {"p50": 1.0, "p99": 1.0, "max": 1.0, "mean": 1.0}
    assert s["per_repeat_wall_ms"]["p50"] == [3.0, 5.0, 7.0]
    assert (s["per"], s["repeats"], s["calls"], s["items"]) == ("update", 3, 5, 1)


def test_samples_of_unequal_shape_or_none_at_all_are_refused():
    with pytest.raises(ValueError, match="update"):
        timing.from_samples("update", [[1, 2]], [[1, 2, 3]])
    with pytest.raises(ValueError, match="update"):
        timing.from_samples("update", [], [])


def test_a_sleeping_call_costs_wall_time_and_almost_no_cpu_while_a_busy_one_costs_both():
    sleep = timing.time_calls("sleep", lambda i: time.sleep(0.002), 3, repeats=2, warmup=1)
    assert (sleep.repeats, sleep.calls) == (2, 3)
    assert sleep.median("wall", "p50") >= 1.9
    assert sleep.median("cpu", "mean") < 0.5 * sleep.median("wall", "mean")

    def busy(_: int) -> None:
        t0 = time.process_time()
        while time.process_time() - t0 < 0.003:
            pass

    spin = timing.time_calls("spin", busy, 3, repeats=1)
    assert spin.median("cpu", "p50") >= 2.9
    assert spin.median("wall", "p50") >= spin.median("cpu", "p50") * 0.99


def test_setup_runs_before_every_repeat_and_warmup_calls_are_not_timed():
    seen: list[object] = []
    t = timing.time_calls("push", lambda i: seen.append(i), 2, repeats=3, warmup=2, setup=lambda: seen.append("s"))
    assert seen == [0, 1, "s", 0, 1, "s", 0, 1, "s", 0, 1]
    assert t.wall_ms.shape == (3, 2)


def test_a_block_of_several_items_is_timed_per_item():
    t = timing.time_block("batch", lambda r: time.sleep(0.01), repeats=2, items=5, per="pair")
    assert t.wall_ms.shape == (2, 1)
    assert 1.9 <= t.median("wall", "p50") < 10.0  # 10 ms over 5 pairs
    assert t.total_s() == pytest.approx(5 * t.median("wall", "p50") * 1e-3)
    assert t.summary()["items"] == 5
    with pytest.raises(ValueError):
        timing.time_block("batch", lambda r: None, repeats=0)


def test_the_table_has_a_row_per_timing_with_its_runs_and_medians():
    a = timing.from_samples("estimate, one pair", [[1.0, 3.0]] * 3, [[0.5, 0.5]] * 3, per="pair")
    b = timing.from_samples("a longer name than the column's usual width", [[2.0]], [[2.0]])
    text = timing.format_table([a, b], title="odom")
    lines = text.splitlines()
    assert lines[0] == "odom" and "wall p50" in lines[1] and len(lines) == 4
    assert lines[2].split()[-7:] == ["3x2", "2.000", "2.980", "3.000", "2.000", "0.500", "0.500"]
    assert lines[3].startswith("  a longer name than the column's usual width call")


def test_a_verdict_is_met_below_the_target_or_at_least_at_it():
    assert timing.verdict(4.0, 5.0) == {"value": 4.0, "target": 5.0, "met": True}
    assert timing.verdict(5.0, 5.0)["met"] is False
    assert timing.verdict(60_000.0, 50_000.0, below=False)["met"] is True


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="needs sched_setaffinity")
def test_one_core_pins_to_one_core_and_restores_the_affinity():
    before = os.sched_getaffinity(0)
    with timing.one_core() as core:
        assert os.sched_getaffinity(0) == {core} and core == max(before)
    assert os.sched_getaffinity(0) == before
