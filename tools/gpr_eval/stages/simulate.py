"""Stage simulate: the generator, `gpr_sim.simulate` and `write_simulation` of one sequence per site (seed 1).

Per site, times simulating an ``options.duration_s`` sequence and writing its CSVs and truth sidecar. With
``options.whole_benchmark`` it also generates and writes the whole public benchmark once. Targets: < 10 s per
180 s sequence on one core (scaled to the sequence's length); the whole benchmark < 120 s.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from gpr_eval.stages import StageOptions
from gpr_eval.timing import format_table, time_block, verdict

DEFAULT_REPEATS = 3
SITES = ("gates_g", "nsh_b", "nsh_h")
SEED = 1
TARGET_S = 10.0
BENCHMARK_TARGET_S = 120.0


def run(options: StageOptions, say: Callable[[str], None] = print) -> dict[str, Any]:
    """Figures per site: simulate and write timings, their sum [s], real-time factor; the verdicts."""
    from gpr_sim import SimConfig, simulate, write_simulation
    from gpr_sim.benchmark import load_benchmark

    repeats = options.repeats_or(DEFAULT_REPEATS)
    out: dict[str, Any] = {"duration_s": options.duration_s, "repeats": repeats, "sites": {}}
    timings = []
    with tempfile.TemporaryDirectory() as tmp:
        for site in SITES:
            cfg = SimConfig(site=site, seed=SEED, duration_s=options.duration_s)
            sims: list[Any] = []
            sim_t = time_block(f"{site} simulate", lambda r, cfg=cfg, sims=sims: sims.append(simulate(cfg)),
                               repeats=repeats, per="sequence")
            write_t = time_block(f"{site} write_simulation",
                                 lambda r, sims=sims: write_simulation(sims[-1], Path(tmp), overwrite=True),
                                 repeats=repeats, per="sequence")
            timings += [sim_t, write_t]
            total = sim_t.total_s() + write_t.total_s()
            out["sites"][site] = {"simulate": sim_t.summary(), "write": write_t.summary(), "total_s": total,
                                  "real_time_factor": options.duration_s / total}
        worst = max(s["total_s"] for s in out["sites"].values())
        out["targets"] = {"slowest_site_s": verdict(worst, TARGET_S * options.duration_s / 180.0)}
        if options.whole_benchmark:
            bench = load_benchmark()
            t0 = time.perf_counter()
            for spec in bench.sequences:
                write_simulation(simulate(spec.config()), Path(tmp) / "benchmark", overwrite=True)
            elapsed = time.perf_counter() - t0
            out["whole_benchmark"] = {"sequences": len(bench.sequences),
                                      "data_s": sum(s.duration_s for s in bench.sequences), "wall_s": elapsed}
            out["targets"]["whole_benchmark_s"] = verdict(elapsed, BENCHMARK_TARGET_S)
    say(format_table(timings, title=f"simulate: {options.duration_s:g} s sequences (seed {SEED}), {repeats} repeat(s)"))
    say("  per site, simulate + write: " + ", ".join(f"{k} {v['total_s']:.2f} s ({v['real_time_factor']:.0f}x real "
                                                     "time)" for k, v in out["sites"].items()))
    if "whole_benchmark" in out:
        w = out["whole_benchmark"]
        say(f"  whole benchmark: {w['sequences']} sequences, {w['data_s']:.0f} s of data in {w['wall_s']:.1f} s")
    say("  " + "; ".join(f"{k} {v['value']:.2f} s, target < {v['target']:.3g} s: {'met' if v['met'] else 'MISSED'}"
                         for k, v in out["targets"].items()))
    return out
