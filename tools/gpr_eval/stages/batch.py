"""Stage batch: the batch solve of a whole run, gtsam's optimizer against `gpr_fusion.batch`'s loop.

Feeds a generated sequence's IMU and wheel (IMU+WE; nsh_b seed 801, ``options.duration_s``) to a recording
`FusionEstimator`, then times, from the same online estimate, one iteration of `gtsam.LevenbergMarquardtOptimizer`
and the whole solve by `gpr_fusion.batch.levenberg_marquardt`, with the graph error each reaches.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from gpr_eval.stages import StageOptions
from gpr_eval.timing import format_table, time_block

DEFAULT_REPEATS = 1
SITE = "nsh_b"
SEED = 801


def recorded_graph(site: str, seed: int, duration_s: float) -> tuple[Any, Any, int]:
    """The factors and the online estimate a recording estimator built on a generated sequence (IMU+WE), and its
    number of keyframes."""
    from bag_convert import read_sequence
    from bag_convert.wheel import forward_speed
    from gpr_fusion import FusionConfig, FusionEstimator
    from gpr_sim import SimConfig, simulate_to

    with tempfile.TemporaryDirectory() as tmp:
        folder = simulate_to(Path(tmp), SimConfig(site=site, seed=seed, duration_s=duration_s))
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
    est.solve_pending()
    return est.recorded_factors, est.recorded_estimate(), len(est.recorded_keyframes)


def run(options: StageOptions, say: Callable[[str], None] = print) -> dict[str, Any]:
    """Figures: the graph's size and errors, gtsam's one iteration and the loop's whole solve [s]."""
    import gtsam

    from gpr_fusion.batch import levenberg_marquardt

    repeats = options.repeats_or(DEFAULT_REPEATS)
    factors, initial, keyframes = recorded_graph(SITE, SEED, options.duration_s)
    params = gtsam.LevenbergMarquardtParams()
    params.setMaxIterations(1)
    solved: dict[str, Any] = {}

    def gtsam_one(_: int) -> None:
        solved["gtsam"] = gtsam.LevenbergMarquardtOptimizer(factors, initial, params).optimize()

    def ours(_: int) -> None:
        solved["ours"] = levenberg_marquardt(factors, initial)

    one = time_block("gtsam LevenbergMarquardtOptimizer", gtsam_one, repeats=repeats, per="1 iteration")
    loop = time_block("gpr_fusion.batch.levenberg_marquardt", ours, repeats=repeats, per="whole solve")
    solution, iterations = solved["ours"]
    errors = {"online": float(factors.error(initial)), "gtsam_1_iteration": float(factors.error(solved["gtsam"])),
              "ours": float(factors.error(solution))}
    say(format_table([one, loop], title=f"batch: {SITE} seed {SEED}, {options.duration_s:g} s: {keyframes} keyframes, "
                                        f"{factors.size()} factors, {repeats} repeat(s)"))
    say(f"  graph error: online estimate {errors['online']:.1f}, gtsam after 1 iteration "
        f"{errors['gtsam_1_iteration']:.1f}, ours after {iterations} iterations {errors['ours']:.1f} "
        f"({loop.total_s() / iterations:.2f} s an iteration)")
    return {
        "site": SITE, "seed": SEED, "duration_s": options.duration_s, "keyframes": keyframes,
        "factors": int(factors.size()), "repeats": repeats, "graph_error": errors,
        "gtsam_iteration_s": one.total_s(), "ours_s": loop.total_s(), "ours_iterations": int(iterations),
        "ours_iteration_s": loop.total_s() / iterations, "gtsam_iteration": one.summary(), "ours": loop.summary(),
    }
