"""Benchmark: fusion update time over a long generated run (default 30 min), on one core.

Generates a cart-like planar run (lanes forward and back, 180-degree turns, stops, speed
changes) with Xsens-like IMU noise and bias drift, a noisy wheel encoder with a scale error,
late intermittent GPR speed observations, a ROS-like clock ticking at 50 Hz and a 1 s IMU
dropout every 10 minutes; feeds it to `FusionEstimator` in stamp order and prints the update
time p50/p99/max, the mean of the first and the last 10 % of updates (no growth), and
accuracy figures for context. Target: p99 < 5 ms.

    python bench/bench_fusion.py [--minutes 30] [--repeats 3] [--seed 0] [--no-gpr] [--cpu N]
                                 [--set FIELD=VALUE ...]   # FusionConfig fields, e.g. wheel_scale_state=true
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from gpr_fusion import FusionConfig, FusionEstimator

G_MPS2 = 9.80665
IMU_DT_NS = 5_000_000
T0_NS = 1_700_000_000_000_000_000
TARGET_P99_MS = 5.0


def cart_profile(minutes: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample commanded forward acceleration (m/s²) and yaw rate (rad/s) at 200 Hz."""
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
    """Truth and noisy sensor streams of a planar cart run."""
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


def run_once(data: dict[str, np.ndarray], config: FusionConfig) -> dict[str, float]:
    """Feed the run in stamp order; returns the update-time and accuracy figures."""
    est = FusionEstimator(config)
    t_ns, accel, gyro, imu_ok = data["t_ns"], data["accel"], data["gyro"], data["imu_ok"]
    wheel_at = dict(zip(data["wheel_idx"].tolist(), data["wheel_v"].tolist(), strict=True))
    gpr = list(data["gpr"])
    gpr_delay_ns = 2_500_000_000
    next_gpr = 0
    times_ms: list[float] = []
    cpu_ms: list[float] = []
    errors_m: list[float] = []
    origin = None
    t_wall = time.perf_counter()
    for i in range(len(t_ns)):
        t = int(t_ns[i])
        while next_gpr < len(gpr) and gpr[next_gpr][1] + gpr_delay_ns <= t:
            t_start, t_end, v = gpr[next_gpr]
            est.add_gpr(t_start, t_end, v, 0.03**2)
            next_gpr += 1
        if i in wheel_at:
            est.add_wheel(t, wheel_at[i], 0.02**2)
        updates = []
        if imu_ok[i]:
            updates.append(est.add_imu(t, accel[i], gyro[i]))
        if i % 4 == 0:  # 50 Hz clock timer
            updates.append(est.tick(t))
        for up in updates:
            if up is None:
                continue
            if origin is None:
                origin = (i, data["p"][i])
            times_ms.append(up.stats.update_time_ms)
            cpu_ms.append(up.stats.update_cpu_ms)
            errors_m.append(float(np.linalg.norm(up.estimate.p_odom_m - (data["p"][i] - origin[1]))))
    wall_s = time.perf_counter() - t_wall
    counters = est.counters
    out: dict[str, float] = {"updates": len(times_ms)}
    for name, values in (("wall", np.array(times_ms)), ("cpu", np.array(cpu_ms))):
        tenth = max(1, len(values) // 10)
        out[f"{name}_p50_ms"] = float(np.percentile(values, 50))
        out[f"{name}_p99_ms"] = float(np.percentile(values, 99))
        out[f"{name}_max_ms"] = float(values.max())
        out[f"{name}_first10_mean_ms"] = float(values[:tenth].mean())
        out[f"{name}_last10_mean_ms"] = float(values[-tenth:].mean())
    return out | {
        "final_error_m": errors_m[-1],
        "max_error_m": float(max(errors_m)),
        "gpr_used": counters["gpr_used"],
        "gpr_too_late": counters["gpr_too_late"],
        "timer_keyframes": counters["keyframes_timer"],
        "resets": counters["resets"],
        "wall_s": wall_s,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=30.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-gpr", action="store_true", help="IMU + wheel only (use_gpr: false)")
    parser.add_argument("--cpu", type=int, default=None, help="core to pin to (default: the last allowed)")
    parser.add_argument("--set", nargs="+", default=[], metavar="FIELD=VALUE",
                        help="FusionConfig fields (JSON values: true, 0.001, ...)")
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):  # one core
        os.sched_setaffinity(0, {args.cpu if args.cpu is not None else max(os.sched_getaffinity(0))})
    load_before = " ".join(f"{x:.2f}" for x in os.getloadavg())
    data = generate(args.minutes, args.seed)
    fields = {k: json.loads(v) for k, _, v in (item.partition("=") for item in args.set)}
    config = FusionConfig(use_gpr=not args.no_gpr, **fields)
    runs = [run_once(data, config) for _ in range(args.repeats)]
    n_updates = int(runs[0]["updates"])
    print(f"fusion benchmark: {args.minutes:g} min run, {n_updates} updates, pinned to one core, "
          f"use_gpr={config.use_gpr}{''.join(f', {a}' for a in args.set)}, "
          f"{args.repeats} repeat(s), figures are medians over repeats; "
          f"wall = elapsed time per update, cpu = process CPU time per update (not inflated by other "
          f"processes sharing the core)")
    for name in ("wall", "cpu"):
        for key in ("p50_ms", "p99_ms", "max_ms", "first10_mean_ms", "last10_mean_ms"):
            values = [r[f"{name}_{key}"] for r in runs]
            per_repeat = ", ".join(f"{v:.3f}" for v in values)
            print(f"  {name:4s} update {key:16s} {np.median(values):8.3f}   (per repeat: {per_repeat})")
    r = runs[0]
    print(f"  context: final position error {r['final_error_m']:.3f} m, max {r['max_error_m']:.3f} m; "
          f"GPR used {r['gpr_used']}, too late {r['gpr_too_late']}; timer keyframes {r['timer_keyframes']}; "
          f"resets {r['resets']}; wall {np.median([x['wall_s'] for x in runs]):.1f} s per repeat; "
          f"load average before the run {load_before}")
    for name in ("wall", "cpu"):
        p99 = np.median([x[f"{name}_p99_ms"] for x in runs])
        verdict = "met" if p99 < TARGET_P99_MS else "NOT met"
        print(f"  target p99 < {TARGET_P99_MS} ms ({name}): {p99:.3f} ms -> {verdict}")


if __name__ == "__main__":
    main()
