"""Stage bag_convert: a CMU-GPR CSV folder to a rosbag2 bag, on a generated sequence (nsh_b seed 3).

Times the whole conversion (reading and validating the four CSVs, building and serializing every message,
writing the bag) of an ``options.duration_s`` sequence into ``options.storage``; the figure is messages per
second over the median conversion time. Target: 50k messages/s or better.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from gpr_eval.stages import StageOptions
from gpr_eval.timing import format_table, time_block, verdict

DEFAULT_REPEATS = 3
SITE = "nsh_b"
SEED = 3
TARGET_MESSAGES_PER_S = 50_000.0


def run(options: StageOptions, say: Callable[[str], None] = print) -> dict[str, Any]:
    """Figures: messages per topic and in total, the conversion's timing [s], messages per second, the verdict."""
    from bag_convert.convert import convert_sequence
    from gpr_sim import SimConfig, simulate_to

    repeats = options.repeats_or(DEFAULT_REPEATS)
    counts: dict[str, int] = {}
    with tempfile.TemporaryDirectory() as tmp:
        seq = simulate_to(Path(tmp), SimConfig(site=SITE, seed=SEED, duration_s=options.duration_s))

        def convert(r: int) -> None:
            summary = convert_sequence(seq, Path(tmp) / f"bag{r}", storage=options.storage, progress=False)
            counts.update(summary.counts)

        t = time_block(f"convert_sequence ({options.storage})", convert, repeats=repeats, per="sequence")
    n = sum(counts.values())
    rate = n / t.total_s()
    target = verdict(rate, TARGET_MESSAGES_PER_S, below=False)
    say(format_table([t], title=f"bag_convert: {options.duration_s:g} s of {SITE} seed {SEED}, {n} messages, "
                                f"{repeats} repeat(s)"))
    say(f"  {rate / 1e3:.1f}k messages/s over the median; target >= {TARGET_MESSAGES_PER_S / 1e3:g}k/s: "
        f"{'met' if target['met'] else 'MISSED'}")
    return {"duration_s": options.duration_s, "storage": options.storage, "messages": n,
            "messages_by_topic": counts, "repeats": repeats, "convert": t.summary(), "messages_per_s": rate,
            "targets": {"messages_per_s": target}}
