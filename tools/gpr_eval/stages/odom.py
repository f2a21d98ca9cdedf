"""Stage odom: GPR-OdomNet, `OdomEstimator.estimate` per B-scan pair on one torch thread.

Times the node's call (one pair: shape checks, torch forward, variance) on random windows of the model's shape,
after 10 untimed calls, and, for context, `estimate_batch` in batches of 64 per pair. Weights: ``options.
odom_weights`` or the shipped ones. Target (issue 20; issue 6 asked < 5 ms): < 3 ms per pair, both readings of
the mirror average included (the median over repeats of the per-pair median; on a shared machine the best repeat
says more about the code). With ``options.train_threads`` it also
times one training step (forward, backward, AdamW on a batch of `TrainConfig.batch_size` random pairs) per torch
thread count, so the choice of `TrainConfig.num_threads` can be checked on the machine at hand.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from gpr_eval.stages import StageOptions
from gpr_eval.timing import Timing, format_table, time_block, time_calls, torch_threads, verdict

DEFAULT_REPEATS = 7
TARGET_MS = 3.0
BATCH = 64


def training_steps(threads: Sequence[int], repeats: int, rows: int, window_traces: int) -> list[Timing]:
    """One `Timing` [ms per step] per torch thread count; two untimed steps first (they allocate)."""
    import torch

    from gpr_odom.model import GprOdomNet
    from gpr_training.odom.config import TrainConfig

    batch = TrainConfig().batch_size
    rng = np.random.default_rng(1)
    prev = torch.from_numpy(rng.normal(0.0, 1.0, (batch, rows, window_traces)).astype(np.float32))
    curr = torch.from_numpy(rng.normal(0.0, 1.0, (batch, rows, window_traces)).astype(np.float32))
    target = torch.from_numpy(rng.uniform(0.0, 0.5, batch).astype(np.float32))
    out = []
    for n in threads:
        with torch_threads(n):
            torch.manual_seed(0)
            model = GprOdomNet().train()
            opt = torch.optim.AdamW(model.parameters(), lr=1e-3)

            def step(_: int, model=model, opt=opt) -> None:  # noqa: ANN001 - torch objects
                loss = torch.sqrt(torch.mean((model(prev, curr) - target) ** 2))
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()

            step(0)
            step(1)
            out.append(time_block(f"training step, {n} thread(s)", step, repeats=repeats, per=f"batch of {batch}"))
    return out


def run(options: StageOptions, say: Callable[[str], None] = print) -> dict[str, Any]:
    """Figures: the model, per-pair timings (single and batched) [ms], training steps [ms], the target verdict."""
    import torch

    from gpr_odom.inference import OdomEstimator

    repeats = options.repeats_or(DEFAULT_REPEATS)
    with torch_threads(1):
        est = OdomEstimator.from_file(options.odom_weights, site="nsh_b", num_threads=1)
        rng = np.random.default_rng(0)
        shape = (options.pairs, est.rows, est.window_traces)
        prev = rng.normal(0.0, 1.0, shape).astype(np.float32)
        curr = rng.normal(0.0, 1.0, shape).astype(np.float32)
        single = time_calls("estimate, one pair (node)", lambda i: est.estimate(prev[i], curr[i]), options.pairs,
                            repeats=repeats, per="pair", warmup=10)
        batched = time_block(f"estimate_batch, batches of {BATCH}",
                             lambda r: est.estimate_batch(prev, curr, batch_size=BATCH), repeats=repeats,
                             items=options.pairs, per="pair")
    timings = [single, batched]
    steps = training_steps(options.train_threads, repeats, est.rows, est.window_traces)
    timings += steps
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    say(format_table(timings, title=f"odom: GPR-OdomNet {est.model_id}, windows {est.rows}x{est.window_traces}, "
                                    f"torch {torch.__version__}, load average {load:.1f}, {repeats} repeat(s)"))
    best = float(single.per_repeat("wall", "p50").min())
    target = verdict(single.median("wall", "p50"), TARGET_MS)
    say(f"  one pair: median {target['value']:.2f} ms, best repeat {best:.2f} ms; target < {TARGET_MS:g} ms: "
        f"{'met' if target['met'] else 'MISSED'}")
    if len(steps) > 1:
        base = steps[0].median("wall", "p50")
        say("  training step speed-up over the first thread count: "
            + ", ".join(f"{n} thread(s) {base / s.median('wall', 'p50'):.2f}x"
                        for n, s in zip(options.train_threads, steps, strict=True)))
    return {
        "model_id": est.model_id, "rows": est.rows, "window_traces": est.window_traces, "pairs": options.pairs,
        "repeats": repeats, "load_average": load, "single": single.summary(), "single_best_repeat_p50_ms": best,
        "batched": batched.summary(),
        "training_step": {str(n): s.summary() for n, s in zip(options.train_threads, steps, strict=True)},
        "targets": {"single_p50_ms": target},
    }
