"""Stage saliency: HVS-Net and its ablations, `SaliencyGate.decide` per B-scan pair on one torch thread.

Times the node's call (shape and value checks, the network, the sigmoid, the comparison) on random 201 x 64
windows, one pair at a time, after 20 untimed calls. Uses the weights in ``options.saliency_weights_dir`` or the
shipped ones; an untrained model of the default architecture where a variant has none (the cost is the same).
Target: < 3 ms per pair (the median over repeats of the mean per pair).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from gpr_eval.stages import StageOptions
from gpr_eval.timing import format_table, time_calls, torch_threads, verdict

DEFAULT_REPEATS = 7
TARGET_MS = 3.0
WARMUP = 20


def make_gate(variant: str, weights_dir: Path | None) -> tuple[Any, str]:
    """The variant's `SaliencyGate` on one thread and where its weights came from ("untrained" without any)."""
    import torch

    from gpr_saliency.config import HvsModelConfig
    from gpr_saliency.errors import SaliencyWeightsError
    from gpr_saliency.inference import SaliencyGate
    from gpr_saliency.model import HvsNet
    from gpr_saliency.weights import shipped_weights_path

    path = weights_dir / f"{variant}.pt" if weights_dir is not None else shipped_weights_path(variant)
    try:
        return SaliencyGate.from_file(path, variant=variant, num_threads=1), "weights " + path.name
    except SaliencyWeightsError:
        torch.manual_seed(0)
        return SaliencyGate(HvsNet(HvsModelConfig(variant=variant)), threshold=0.5), "untrained"


def run(options: StageOptions, say: Callable[[str], None] = print) -> dict[str, Any]:
    """Figures per variant: parameters, weights source, timing summary [ms per pair], target verdict."""
    from gpr_saliency.config import VARIANTS
    from gpr_saliency.model import parameter_count

    repeats = options.repeats_or(DEFAULT_REPEATS)
    rng = np.random.default_rng(0)
    prev = rng.normal(size=(options.pairs, 201, 64)).astype(np.float32)
    curr = rng.normal(size=(options.pairs, 201, 64)).astype(np.float32)
    out: dict[str, Any] = {"pairs": options.pairs, "repeats": repeats, "variants": {}, "targets": {}}
    timings = []
    with torch_threads(1):
        for variant in VARIANTS:
            gate, source = make_gate(variant, options.saliency_weights_dir)
            t = time_calls(f"{variant.upper()} decide ({source})", lambda i, g=gate: g.decide(prev[i], curr[i]),
                           options.pairs, repeats=repeats, per="pair", warmup=WARMUP)
            timings.append(t)
            out["targets"][f"{variant}_mean_ms"] = verdict(t.median("wall", "mean"), TARGET_MS)
            out["variants"][variant] = {"source": source, "parameters": parameter_count(gate.model),
                                        "decide": t.summary()}
    say(format_table(timings, title=f"saliency: {options.pairs} pairs of 201 x 64 windows, one thread, "
                                    f"{repeats} repeat(s)"))
    slowest = max(out["targets"], key=lambda k: out["targets"][k]["value"])
    worst = out["targets"][slowest]
    say(f"  slowest {slowest.split('_')[0].upper()}: mean {worst['value']:.2f} ms per pair, target < {TARGET_MS:g} ms: "
        f"{'met' if all(v['met'] for v in out['targets'].values()) else 'MISSED'}")
    return out
