"""Stage preproc: gpr_preproc's streaming core per trace and its batch chain on a generated sequence.

Input: a synthetic trace stream (`synthetic_sequence`: airwave, hyperbolas, wow drift, noise) of
``options.duration_s`` at 20 traces/s, 201 samples a trace. Per config (the defaults; background removal over 51
traces with resample_rows 128): `preprocess_traces` and `make_pairs` on the whole sequence, and
`StreamingPreprocessor.push` per trace. Targets (issue 5): streaming < 1 ms per trace (median, one core); the
batch chain with pairs < 2 s on 180 s (3600 traces; scaled to the sequence's length).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from gpr_eval.stages import StageOptions
from gpr_eval.timing import format_table, time_block, time_calls, verdict

DEFAULT_REPEATS = 5
RATE_HZ = 20.0
TARGET_STREAM_MS = 1.0
TARGET_BATCH_S = 2.0


def synthetic_sequence(n_traces: int, *, seed: int = 0, rate_hz: float = RATE_HZ) -> tuple[np.ndarray, np.ndarray]:
    """``(t_ns (N,), counts (N, 201) int16)``: airwave, hyperbolas, wow drift, noise."""
    rng = np.random.default_rng(seed)
    dt_ns = np.full(n_traces, 1e9 / rate_hz) + rng.normal(0, 1e6, n_traces)
    t_ns = (10**18 + np.cumsum(dt_ns)).astype(np.int64)
    x_m = 0.5 * (t_ns - t_ns[0]) * 1e-9
    t_s = np.arange(201) / 5e9

    def ricker(t: np.ndarray) -> np.ndarray:
        a = (np.pi * 500e6 * t) ** 2
        return (1 - 2 * a) * np.exp(-a)

    traces = np.repeat(3000.0 * ricker(t_s[None, :] - 6e-9), n_traces, axis=0)
    for _ in range(40):
        x0, depth = rng.uniform(x_m[0], x_m[-1]), rng.uniform(0.2, 1.4)
        two_way_s = 2 * np.sqrt(depth**2 + (x_m - x0) ** 2) / 0.1 * 1e-9
        amp = rng.uniform(300, 1200) * np.exp(-((x_m - x0) ** 2) / 0.5)
        traces += amp[:, None] * ricker(t_s[None, :] - 6e-9 - two_way_s[:, None])
    u = np.linspace(-1, 1, 201)
    traces += rng.uniform(-300, 300, (n_traces, 4)) @ np.vstack([u**3, u**2, u, np.ones_like(u)])
    traces += rng.normal(0, 40, traces.shape)
    return t_ns, np.clip(np.round(traces), -32768, 32767).astype(np.int16)


def run(options: StageOptions, say: Callable[[str], None] = print) -> dict[str, Any]:
    """Time both configs; figures per config: batch seconds, pairs, streaming ms per trace, verdicts."""
    from gpr_preproc import PreprocConfig, StreamingPreprocessor, make_pairs, preprocess_traces

    repeats = options.repeats_or(DEFAULT_REPEATS)
    n = int(options.duration_s * RATE_HZ)
    t_ns, counts = synthetic_sequence(n, seed=1)
    configs = {
        "defaults": PreprocConfig(),
        "background_51_resample_128": PreprocConfig(background_enabled=True, resample_rows=128),
    }
    say(f"preproc: {n} traces x 201 samples ({options.duration_s:g} s at {RATE_HZ:g} traces/s), {repeats} repeat(s)")
    out: dict[str, Any] = {"traces": n, "duration_s": options.duration_s, "repeats": repeats, "configs": {}}
    batch_target_s = TARGET_BATCH_S * options.duration_s / 180.0
    for name, cfg in configs.items():
        make_pairs(t_ns[:200], counts[:200], cfg)  # warm the design caches
        chain = time_block("batch preprocess_traces", lambda r, cfg=cfg: preprocess_traces(counts, cfg),
                           repeats=repeats)
        made: list[int] = []
        pairs = time_block("batch make_pairs (chain + pairs)",
                           lambda r, cfg=cfg, made=made: made.append(len(make_pairs(t_ns, counts, cfg))),
                           repeats=repeats)
        proc = StreamingPreprocessor(cfg)

        def fresh(proc=proc) -> None:  # noqa: ANN001 - the StreamingPreprocessor
            proc.reset()
            proc.push(int(t_ns[0]) - 10**10, counts[0])  # warm the caches outside the timing
            proc.reset()

        stream = time_calls("streaming push", lambda i, proc=proc: proc.push(int(t_ns[i]), counts[i]), n,
                            repeats=repeats, per="trace", setup=fresh)
        n_pairs = made[-1]
        say(format_table([chain, pairs, stream],
                         title=f"[{name}] W={cfg.window_traces} k={cfg.pair_step_traces} -> {n_pairs} pairs"))
        stream_s = stream.total_s()
        targets = {
            "stream_p50_ms": verdict(stream.median("wall", "p50"), TARGET_STREAM_MS),
            "batch_make_pairs_s": verdict(pairs.total_s(), batch_target_s),
        }
        say(f"  streaming whole sequence {stream_s:.3f} s ({n / stream_s:,.0f} traces/s); "
            + "; ".join(f"{k} {v['value']:.3f} (target < {v['target']:.3g}: {'met' if v['met'] else 'MISSED'})"
                        for k, v in targets.items()))
        out["configs"][name] = {
            "window_traces": cfg.window_traces, "pair_step_traces": cfg.pair_step_traces, "pairs": n_pairs,
            "batch_preprocess_traces": chain.summary(), "batch_make_pairs": pairs.summary(),
            "streaming_push": stream.summary(), "streaming_traces_per_s": n / stream_s, "targets": targets,
        }
    out["targets"] = {f"{c}.{k}": v for c, fig in out["configs"].items() for k, v in fig["targets"].items()}
    return out
