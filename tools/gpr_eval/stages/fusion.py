"""Stage fusion: `FusionEstimator` update time over a long generated run (default 30 min), pinned to one core.

The run (`generate`) is cart-like and planar: lanes forward and back, 180-degree turns, stops, speed changes;
Xsens-like IMU noise and bias drift; a wheel encoder at 50 Hz with a 1 % scale error and 0.02 m/s noise; a 1 s
window pair every second, 60 % of them salient, read 2 % long with 0.03 m/s noise and arriving 2.5 s late; a
ROS-like clock ticking at 50 Hz; a 1 s IMU dropout every 10 minutes. It is fed in stamp order; the update times
are the estimator's own record (`UpdateStats.update_time_ms`, wall, and `update_cpu_ms`, process CPU). Figures:
p50 / p99 / max per update, the mean of the first and the last 10 % of updates (no growth), and accuracy
figures for context. ``options.fusion_set`` changes `FusionConfig` fields (``FIELD=VALUE``, values read as YAML),
``options.no_gpr`` runs IMU + wheel only. ``options.paced`` feeds the run at its real rate (each sample waits for
its stamp on the wall clock), as the node receives it: the process then sleeps between samples, and an update
costs what it costs in the node rather than in a loop that keeps the caches warm. Target: p99 < 5 ms. With
`odom_publish_before_solve` (the default) a keyframe's estimate is ready before its update: the run also times
that, the `add_imu` call that returns it (``publish_ms``).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from gpr_eval.stages import StageOptions
from gpr_eval.timing import format_table, from_samples, one_core, verdict

DEFAULT_REPEATS = 3
G_MPS2 = 9.80665
IMU_DT_NS = 5_000_000
T0_NS = 1_700_000_000_000_000_000
GPR_DELAY_NS = 2_500_000_000
TARGET_P99_MS = 5.0
FLAT_WINDOW_S = 300.0  # the first and the last 5 minutes of a run are compared
FLAT_TOLERANCE = 0.2  # the last window's p99 at most 20 % above the first's


def cart_profile(minutes: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample commanded forward acceleration [m/s²] and yaw rate [rad/s] at 200 Hz, (N,) each."""
    dt = IMU_DT_NS * 1e-9
    acc: list[np.ndarray] = []
    yaw: list[np.ndarray] = []

    def seg(duration_s: float, a: float, w: float) -> None:
        n = int(round(duration_s / dt))
        acc.append(np.full(n, a))
        yaw.append(np.full(n, w))

    seg(2.0, 0.0, 0.0)
    total_s = minutes * 60.0
    direction = 1.0
    while sum(len(x) for x in acc) * dt < total_s:
        v = rng.uniform(0.3, 1.0)
        lane_s = rng.uniform(15.0, 40.0)
        seg(2.0, v / 2.0, 0.0)  # speed up
        seg(lane_s / 2, 0.0, rng.normal(0.0, 0.01))
        dv = rng.uniform(-0.2, 0.2)
        seg(2.0, dv / 2.0, 0.0)  # speed change mid-lane
        seg(lane_s / 2, 0.0, rng.normal(0.0, 0.01))
        seg(2.0, -(v + dv) / 2.0, 0.0)  # stop
        seg(rng.uniform(1.0, 5.0), 0.0, 0.0)
        seg(1.0, 0.1, 0.0)  # slow 180-degree turn at 0.1 m/s
        seg(np.pi / 0.5, 0.0, direction * 0.5)
        seg(1.0, -0.1, 0.0)
        direction = -direction
    n_total = int(round(total_s / dt))
    return np.concatenate(acc)[:n_total], np.concatenate(yaw)[:n_total]


def generate(minutes: float, seed: int) -> dict[str, np.ndarray]:
    """Truth and noisy sensor streams of a planar cart run: ``t_ns`` (N,), ``accel`` / ``gyro`` (N, 3), ``imu_ok``
    (N,), truth ``p`` (N, 3) [m], ``wheel_idx`` / ``wheel_v`` (M,) [m/s], ``gpr`` (G,) of (t_start_ns, t_end_ns, v)."""
    from gpr_fusion import FusionConfig

    rng = np.random.default_rng(seed)
    dt = IMU_DT_NS * 1e-9
    acc_cmd, yaw_rate = cart_profile(minutes, rng)
    n = len(acc_cmd)
    speed = np.concatenate([[0.0], np.cumsum(acc_cmd * dt)])
    yaw = np.concatenate([[0.0], np.cumsum(yaw_rate * dt)])
    c, s = np.cos(yaw), np.sin(yaw)
    v = np.stack([c * speed, s * speed, np.zeros(n + 1)], axis=1)
    a_odom = (v[1:] - v[:-1]) / dt
    f_odom = a_odom + np.array([0.0, 0.0, G_MPS2])
    # specific force in the body frame (planar: rotate by -yaw)
    fx = c[:-1] * f_odom[:, 0] + s[:-1] * f_odom[:, 1]
    fy = -s[:-1] * f_odom[:, 0] + c[:-1] * f_odom[:, 1]
    accel = np.stack([fx, fy, f_odom[:, 2]], axis=1)
    gyro = np.stack([np.zeros(n), np.zeros(n), yaw_rate], axis=1)
    p = np.concatenate([np.zeros((1, 3)), np.cumsum(v[:-1] * dt + 0.5 * a_odom * dt * dt, axis=0)])
    # Xsens MTi-30 noise: white noise and bias random walks
    cfg = FusionConfig()
    rate_hz = 1.0 / dt
    gyro_walk = rng.normal(0.0, cfg.imu_gyro_bias_random_walk * np.sqrt(dt), (n, 3))
    accel_walk = rng.normal(0.0, cfg.imu_accel_bias_random_walk * np.sqrt(dt), (n, 3))
    gyro_bias = rng.normal(0.0, 2e-3, 3) + np.cumsum(gyro_walk, axis=0)
    accel_bias = rng.normal(0.0, 2e-2, 3) + np.cumsum(accel_walk, axis=0)
    gyro_meas = gyro + gyro_bias + rng.normal(0.0, cfg.imu_gyro_noise_density * np.sqrt(rate_hz), (n, 3))
    accel_meas = accel + accel_bias + rng.normal(0.0, cfg.imu_accel_noise_density * np.sqrt(rate_hz), (n, 3))
    t_ns = T0_NS + IMU_DT_NS * np.arange(n, dtype=np.int64)
    imu_ok = np.ones(n, dtype=bool)
    for k in range(1, int(minutes // 10) + 1):  # a 1 s IMU dropout every 10 minutes
        i0 = int(k * 600 / dt) - 100
        if 0 <= i0 < n:
            imu_ok[i0 : i0 + 200] = False
    # wheel encoder at 50 Hz: 1 % scale error and 0.02 m/s noise
    wheel_idx = np.arange(0, n, 4)
    wheel_v = speed[:-1][wheel_idx] * 1.01 + rng.normal(0.0, 0.02, len(wheel_idx))
    # GPR: a 1 s window pair every second, 60 % salient, 2 % scale, 0.03 m/s noise, 2.5 s late
    gpr = []
    for start in range(int(2.0 / dt), n - int(1.0 / dt), int(1.0 / dt)):
        end = start + int(1.0 / dt)
        if rng.random() < 0.6:
            v_mean = float(np.mean(speed[start:end]))
            gpr.append((int(t_ns[start]), int(t_ns[end]), v_mean * 1.02 + rng.normal(0.0, 0.03)))
    return {
        "t_ns": t_ns, "accel": accel_meas, "gyro": gyro_meas, "imu_ok": imu_ok, "p": p[:-1],
        "wheel_idx": wheel_idx, "wheel_v": wheel_v, "gpr": np.array(gpr, dtype=object),
    }


def run_once(data: dict[str, np.ndarray], config: Any, *, paced: bool = False) -> dict[str, Any]:  # noqa: ANN401
    """Feed the run (a `FusionConfig`) in stamp order, ``paced`` at its real rate or as fast as it goes: each
    update's wall and CPU time [ms] (lists) and accuracy figures."""
    from gpr_fusion import FusionEstimator

    est = FusionEstimator(config)
    t_ns, accel, gyro, imu_ok = data["t_ns"], data["accel"], data["gyro"], data["imu_ok"]
    wheel_at = dict(zip(data["wheel_idx"].tolist(), data["wheel_v"].tolist(), strict=True))
    gpr = list(data["gpr"])
    next_gpr = 0
    wall_ms: list[float] = []
    cpu_ms: list[float] = []
    publish_ms: list[float] = []
    t_s: list[float] = []
    errors_m: list[float] = []
    origin = None
    t_wall = time.perf_counter()
    t0_ns = int(t_ns[0])
    for i in range(len(t_ns)):
        t = int(t_ns[i])
        if paced and (wait_s := t_wall + (t - t0_ns) * 1e-9 - time.perf_counter()) > 0:
            time.sleep(wait_s)
        while next_gpr < len(gpr) and gpr[next_gpr][1] + GPR_DELAY_NS <= t:
            t_start, t_end, v = gpr[next_gpr]
            est.add_gpr(t_start, t_end, v, 0.03**2)
            next_gpr += 1
        if i in wheel_at:
            est.add_wheel(t, wheel_at[i], 0.02**2)
        updates = []
        if imu_ok[i]:
            t_call = time.perf_counter()
            up = est.add_imu(t, accel[i], gyro[i])
            if up is not None and up.pending:  # published now; solved right after, as the node does
                publish_ms.append((time.perf_counter() - t_call) * 1e3)
                up = est.solve_pending()
            updates.append(up)
        if i % 4 == 0:  # 50 Hz clock timer
            updates.append(est.tick(t))
        for up in updates:
            if up is None:
                continue
            if origin is None:
                origin = (i, data["p"][i])
            wall_ms.append(up.stats.update_time_ms)
            cpu_ms.append(up.stats.update_cpu_ms)
            t_s.append((up.stats.t_ns - int(t_ns[0])) * 1e-9)
            errors_m.append(float(np.linalg.norm(up.estimate.p_odom_m - (data["p"][i] - origin[1]))))
    counters = est.counters
    return {
        "wall_ms": wall_ms, "cpu_ms": cpu_ms, "t_s": t_s, "publish_ms": publish_ms,
        "final_error_m": errors_m[-1], "max_error_m": float(max(errors_m)),
        "gpr_used": int(counters["gpr_used"]), "gpr_too_late": int(counters["gpr_too_late"]),
        "timer_keyframes": int(counters["keyframes_timer"]), "resets": int(counters["resets"]),
        "run_wall_s": time.perf_counter() - t_wall,
    }


def fusion_config(items: Sequence[str], *, use_gpr: bool) -> Any:  # noqa: ANN401 - a FusionConfig
    """`FusionConfig` with ``use_gpr`` and the ``FIELD=VALUE`` items (values read as YAML) applied; ConfigError
    (one line, naming --set) for a malformed item, an unknown field or a bad value."""
    from gpr_fusion import FusionConfig

    return FusionConfig.from_items(items, option="--set", use_gpr=use_gpr)


def tenth_means_ms(per_update_ms: np.ndarray) -> tuple[float, float]:
    """The mean [ms] of the first and of the last 10 % of updates (R, N) -> medians over the repeats."""
    tenth = max(1, per_update_ms.shape[1] // 10)
    return (float(np.median(per_update_ms[:, :tenth].mean(axis=1))),
            float(np.median(per_update_ms[:, -tenth:].mean(axis=1))))


def window_p99_ms(per_update_ms: np.ndarray, t_s: np.ndarray, window_s: float = FLAT_WINDOW_S,
                  ) -> tuple[float, float] | None:
    """The p99 [ms] of the updates of the run's first and of its last `window_s` seconds, (R, N) with their
    stamps (N,) [s since the run's start] -> medians over the repeats; None for a run shorter than two windows."""
    t = np.asarray(t_s)
    if t.size == 0 or t[-1] < 2 * window_s:
        return None
    first, last = t <= window_s, t >= t[-1] - window_s
    return (float(np.median(np.percentile(per_update_ms[:, first], 99, axis=1))),
            float(np.median(np.percentile(per_update_ms[:, last], 99, axis=1))))


def run(options: StageOptions, say: Callable[[str], None] = print) -> dict[str, Any]:
    """Figures: update-time summaries (wall, CPU) [ms], first/last 10 % means, context, the p99 verdicts."""
    repeats = options.repeats_or(DEFAULT_REPEATS)
    config = fusion_config(options.fusion_set, use_gpr=not options.no_gpr)
    seed = 0
    load_before = list(os.getloadavg()) if hasattr(os, "getloadavg") else []
    data = generate(options.minutes, seed)
    with one_core(options.cpu) as core:
        runs = [run_once(data, config, paced=options.paced) for _ in range(repeats)]
    n = min(len(r["wall_ms"]) for r in runs)
    updates = from_samples("update", [r["wall_ms"][:n] for r in runs], [r["cpu_ms"][:n] for r in runs],
                           per="update")
    first_wall, last_wall = tenth_means_ms(updates.wall_ms)
    first_cpu, last_cpu = tenth_means_ms(updates.cpu_ms)
    settings = "".join(f", {a}" for a in options.fusion_set)
    say(format_table([updates], title=f"fusion: {options.minutes:g} min run (seed {seed}), {n} updates, core {core}, "
                                      f"use_gpr={config.use_gpr}{settings}, {repeats} repeat(s)"
                                      + (", paced at the real rate" if options.paced else "")))
    r = runs[0]
    say(f"  first / last 10 % of updates: wall {first_wall:.3f} / {last_wall:.3f} ms, cpu {first_cpu:.3f} / "
        f"{last_cpu:.3f} ms")
    say(f"  context: final position error {r['final_error_m']:.3f} m, max {r['max_error_m']:.3f} m; GPR used "
        f"{r['gpr_used']}, too late {r['gpr_too_late']}; timer keyframes {r['timer_keyframes']}; resets "
        f"{r['resets']}; {np.median([x['run_wall_s'] for x in runs]):.1f} s per repeat; load average before "
        + " ".join(f"{x:.2f}" for x in load_before))
    publish_ms = None
    if all(x["publish_ms"] for x in runs):
        publish_ms = {q: float(np.median([np.percentile(x["publish_ms"], q) for x in runs])) for q in (50, 99)}
        say(f"  published before the update: the add_imu call that returns a keyframe's estimate takes p50 "
            f"{publish_ms[50]:.3f} / p99 {publish_ms[99]:.3f} ms (wall)")
    targets = {f"{clock}_p99_ms": verdict(updates.median(clock, "p99"), TARGET_P99_MS) for clock in ("wall", "cpu")}
    say("  " + "; ".join(f"target p99 < {TARGET_P99_MS:g} ms ({k.split('_')[0]}): {v['value']:.3f} ms, "
                         f"{'met' if v['met'] else 'NOT met'}" for k, v in targets.items()))
    flat = window_p99_ms(updates.cpu_ms, np.asarray(runs[0]["t_s"][:n]))
    if flat is not None:
        v = targets["cpu_p99_last_over_first_5min"] = verdict(flat[1] / flat[0], 1.0 + FLAT_TOLERANCE)
        say(f"  p99 (cpu) over the first / last 5 minutes: {flat[0]:.3f} / {flat[1]:.3f} ms: ratio {v['value']:.2f}, "
            f"target < {v['target']:.1f}, {'met' if v['met'] else 'NOT met'}")
    return {
        "minutes": options.minutes, "seed": seed, "core": core, "use_gpr": config.use_gpr,
        "set": list(options.fusion_set), "paced": options.paced, "repeats": repeats, "updates": n,
        "update": updates.summary(),
        "first10_mean_ms": {"wall": first_wall, "cpu": first_cpu},
        "last10_mean_ms": {"wall": last_wall, "cpu": last_cpu},
        "p99_first_last_5min_cpu_ms": list(flat) if flat is not None else None,
        "publish_ms": {f"p{q}": v for q, v in publish_ms.items()} if publish_ms is not None else None,
        "context": {k: v for k, v in r.items() if k not in ("wall_ms", "cpu_ms", "t_s", "publish_ms")},
        "load_average_before": load_before, "targets": targets,
    }
