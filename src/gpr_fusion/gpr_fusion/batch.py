"""The batch optimum of a whole run: Levenberg–Marquardt over every factor the smoother received.

The fixed-lag smoother is what runs online; its history is stitched from estimates frozen as
each keyframe left the window, so a correction that arrives later never reaches them and the
stitched path can step sideways where the window's edge was. Offline, the paper's final
trajectory is the batch solve of the same factors (`FusionEstimator(record_graph=True)` keeps
them), started from the online estimate: one consistent trajectory, with every measurement
acting on every state.
"""

from __future__ import annotations

from dataclasses import dataclass

import gtsam
import numpy as np
from gtsam.symbol_shorthand import V, X

from gpr_fusion.frames import quat_xyzw
from gpr_fusion.graph import FusionEstimator
from gpr_fusion.state import TrajectoryHistory

_LAMBDA_MIN = 1e-12


@dataclass(frozen=True)
class BatchResult:
    """The batch trajectory and how the solve went.

    ``history``: every recorded keyframe (the online history's rows where the solve failed);
    ``error_initial`` / ``error_final``: the graph's error (0.5 Σ whitened residual²) at the
    online estimate and at the solution; ``iterations``; ``failure``: why the solve was
    abandoned, "" when it converged or stopped at its iteration limit.
    """

    history: TrajectoryHistory
    error_initial: float
    error_final: float
    iterations: int
    failure: str = ""


def batch_trajectory(
    estimator: FusionEstimator, *, max_iterations: int = 100, relative_error_tol: float = 1e-7
) -> BatchResult:
    """Solve the estimator's recorded graph by Levenberg–Marquardt from its online estimate.

    The estimator must have been built with ``record_graph=True``. Keyframes lost from the
    online history by a failure reset are part of the graph and of the result; a keyframe still to be solved
    (`FusionEstimator.solve_pending`) is solved first.
    """
    estimator.solve_pending()
    if not estimator.recorded_keyframes:
        return BatchResult(estimator.history(), 0.0, 0.0, 0)
    factors, initial = estimator.recorded_factors, estimator.recorded_estimate()
    error_initial = float(factors.error(initial))
    try:
        solution, iterations = levenberg_marquardt(
            factors, initial, max_iterations=max_iterations, relative_error_tol=relative_error_tol
        )
        error_final = float(factors.error(solution))
        history = _history_of(solution, estimator.recorded_keyframes)
    except Exception as exc:  # an indeterminate graph: keep the online history, say why
        return BatchResult(estimator.history(), error_initial, error_initial, 0, f"gtsam {type(exc).__name__}: {exc}")
    if not (np.isfinite(history.p_odom_m).all() and np.isfinite(error_final)):
        return BatchResult(estimator.history(), error_initial, error_initial, iterations, "non-finite solution")
    return BatchResult(history, error_initial, error_final, iterations)


def levenberg_marquardt(
    factors: gtsam.NonlinearFactorGraph,
    initial: gtsam.Values,
    *,
    max_iterations: int = 100,
    relative_error_tol: float = 1e-7,
    lambda_initial: float = 1e-5,
    lambda_factor: float = 10.0,
    lambda_max: float = 1e10,
) -> tuple[gtsam.Values, int]:
    """gtsam's Levenberg–Marquardt (isotropic damping λI, λ / 10 after a step that lowers the
    error, × 10 and retry after one that does not), iterated from Python: (solution, iterations).

    Why not `gtsam.LevenbergMarquardtOptimizer` itself: it holds its values in C++, and pybind
    hands every `gtsam.CustomFactor` callback a copy of the whole `Values`, so one
    linearization of a run costs O(keyframes²) (`gpr-loc bench --stage batch` times one iteration of
    each; see docs/DESIGN.md, section 4.8); a Python-owned `Values` is passed by reference.
    Both reach the same optimum (tested). Linear steps are solved by multifrontal QR, as the
    smoother does.
    """
    values = gtsam.Values(initial)
    ordering = factors.orderingCOLAMD()
    zeros = values.zeroVectors()
    dims = [(key, zeros.at(key).size) for key in values.keys()]  # noqa: SIM118 - gtsam.Values
    error = float(factors.error(values))
    lam = lambda_initial
    iterations = 0
    while iterations < max_iterations:
        linear = factors.linearize(values)
        iterations += 1
        decrease = None
        while lam <= lambda_max and decrease is None:
            damped = linear.clone()
            for key, dim in dims:
                damped.add(key, np.sqrt(lam) * np.eye(dim), np.zeros(dim), gtsam.noiseModel.Unit.Create(dim))
            step = damped.eliminateMultifrontal(ordering, gtsam.EliminateQR).optimize()
            candidate = values.retract(step)
            new_error = float(factors.error(candidate))
            if np.isfinite(new_error) and new_error <= error:
                values, decrease, error = candidate, error - new_error, new_error
                lam = max(lam / lambda_factor, _LAMBDA_MIN)
            else:
                lam *= lambda_factor
        if decrease is None or decrease <= relative_error_tol * error:
            break
    return values, iterations


def _history_of(values: gtsam.Values, keyframes: list[tuple[int, int]]) -> TrajectoryHistory:
    n = len(keyframes)
    t_ns = np.empty(n, np.int64)
    p, q, v = np.empty((n, 3)), np.empty((n, 4)), np.empty((n, 3))
    for row, (index, stamp_ns) in enumerate(keyframes):
        pose = values.atPose3(X(index))
        t_ns[row], p[row], q[row] = stamp_ns, pose.translation(), quat_xyzw(pose.rotation())
        v[row] = values.atVector(V(index))
    return TrajectoryHistory(t_ns=t_ns, p_odom_m=p, quat_xyzw=q, v_odom_mps=v)
