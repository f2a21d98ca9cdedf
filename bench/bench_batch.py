"""Benchmark: the batch solve of a whole run, gtsam's optimizer against `gpr_fusion.batch`'s loop.

Feeds one generated sequence's IMU and wheel (IMU+WE) to a recording `FusionEstimator`, then times, from the
same online estimate, one iteration of `gtsam.LevenbergMarquardtOptimizer` and the whole solve
by `gpr_fusion.batch.levenberg_marquardt`, and prints both with the graph error each reaches.

    python bench/bench_batch.py [--site nsh_b] [--seed 801] [--duration 180]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import gtsam

from gpr_fusion import FusionConfig, FusionEstimator
from gpr_fusion.batch import levenberg_marquardt


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--site", default="nsh_b", choices=("gates_g", "nsh_b", "nsh_h"))
    parser.add_argument("--seed", type=int, default=801)
    parser.add_argument("--duration", type=float, default=180.0, metavar="S")
    args = parser.parse_args()

    from bag_convert import read_sequence
    from bag_convert.wheel import forward_speed
    from gpr_sim.config import SimConfig
    from gpr_sim.sequence import simulate_to

    with tempfile.TemporaryDirectory() as tmp:
        folder = simulate_to(Path(tmp), SimConfig(site=args.site, seed=args.seed, duration_s=args.duration))
        seq = read_sequence(folder, skip_bad=True)
    imu, wheel = seq.imu, seq.wheel
    wheel_v, wheel_var = forward_speed(wheel.t_ns, wheel.dist_m)
    est = FusionEstimator(FusionConfig(use_gpr=False), record_graph=True)
    events = sorted([(int(t), 0, i) for i, t in enumerate(imu.t_ns)]
                    + [(int(t), -1, i) for i, t in enumerate(wheel.t_ns)])  # the wheel first at equal stamps
    for t_ns, kind, i in events:
        if kind < 0:
            est.add_wheel(t_ns, float(wheel_v[i]), float(wheel_var[i]))
        else:
            est.add_imu(t_ns, imu.accel_mps2[i], imu.gyro_radps[i])
    factors, initial = est.recorded_factors, est.recorded_estimate()
    print(f"{args.site} seed {args.seed}, {args.duration:g} s: {len(est.recorded_keyframes)} keyframes, "
          f"{factors.size()} factors; graph error at the online estimate {factors.error(initial):.1f}")

    params = gtsam.LevenbergMarquardtParams()
    params.setMaxIterations(1)
    t0 = time.perf_counter()
    one = gtsam.LevenbergMarquardtOptimizer(factors, initial, params).optimize()
    gtsam_s = time.perf_counter() - t0
    print(f"gtsam.LevenbergMarquardtOptimizer, 1 iteration: {gtsam_s:.2f} s (error {factors.error(one):.1f})")

    t0 = time.perf_counter()
    solution, iterations = levenberg_marquardt(factors, initial)
    ours_s = time.perf_counter() - t0
    print(f"gpr_fusion.batch.levenberg_marquardt, {iterations} iterations: {ours_s:.2f} s "
          f"({ours_s / iterations:.2f} s an iteration; error {factors.error(solution):.1f})")


if __name__ == "__main__":
    main()
