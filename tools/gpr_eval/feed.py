"""Feed `FusionEstimator` what the fusion node would receive, in the order it would receive it.

The node graph during a replay, as seen from the fusion node:

- every bag message is published at its stamp (in stamp order; at equal stamps in the order
  of the topic names, as the bag writer merged them); before a message the replayer publishes
  ``/clock`` = its stamp when the bag time moved by at least ``clock_period_s`` since the last
  ``/clock``;
- IMU and wheel messages go to `add_imu` / `add_wheel` (the wheel's forward speed and variance
  as the bag carries them, `bag_convert.wheel.forward_speed`);
- the node's timer checks the keyframe timer every ``fusion_timer_period_s`` of ROS time: a
  ROS timer fires once ROS time (the last ``/clock``) reaches its next deadline, then the
  deadline moves to the next multiple of the period, and `tick` gets the ROS time;
- a GPR velocity goes to `add_gpr` at its arrival time (`GprObservations.arrival_ns`, bag
  time), after the bag messages stamped at or before it, as a zero-length window at its midpoint
  stamp: the message carries nothing else;
- every update whose stamp is newer than the last published one becomes one ``/odometry``.

`run_fusion` plays this and returns the published (causal) trajectory and the final one (the
batch solve of every factor the estimator received, or its fixed-lag history).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from gpr_eval.config import EvalConfig
from gpr_eval.errors import SequenceError
from gpr_fusion import FusionConfig, FusionEstimator, TrajectoryHistory
from gpr_fusion.batch import BatchResult, batch_trajectory

# Event kinds; at equal stamps they are handled in this order (bag topics sort by name).
_TRACE, _GROUND_TRUTH, _IMU, _WHEEL, _GPR = range(5)


@dataclass(frozen=True, eq=False)
class SensorStreams:
    """The bag's messages as the fusion node sees them.

    Shapes: ``imu_t_ns`` (N,), ``accel_mps2`` and ``gyro_radps`` (N, 3); ``wheel_t_ns``,
    ``wheel_v_mps``, ``wheel_var_m2ps2`` (M,); ``trace_t_ns`` (T,) and ``ground_truth_t_ns``
    (G,) are the stamps of the other topics, which move the clock only.
    """

    imu_t_ns: np.ndarray
    accel_mps2: np.ndarray
    gyro_radps: np.ndarray
    wheel_t_ns: np.ndarray
    wheel_v_mps: np.ndarray
    wheel_var_m2ps2: np.ndarray
    trace_t_ns: np.ndarray
    ground_truth_t_ns: np.ndarray

    @property
    def end_ns(self) -> int:
        """Stamp of the bag's last message: the clock stops there."""
        last = [int(a[-1]) for a in (self.imu_t_ns, self.wheel_t_ns, self.trace_t_ns, self.ground_truth_t_ns)
                if a.size]
        return max(last) if last else 0


@dataclass(frozen=True, eq=False)
class GprObservations:
    """GPR forward-speed observations and when they reach the fusion node. Shapes (K,).

    ``arrival_ns`` bag time of arrival; ``t_start_ns``/``t_end_ns`` the pair's window stamps
    (the observation is stamped at their midpoint); ``v_fwd_mps`` signed speed and its
    variance ``variance_m2ps2``.
    """

    arrival_ns: np.ndarray
    t_start_ns: np.ndarray
    t_end_ns: np.ndarray
    v_fwd_mps: np.ndarray
    variance_m2ps2: np.ndarray

    def __len__(self) -> int:
        return int(self.arrival_ns.size)

    @classmethod
    def empty(cls) -> GprObservations:
        z = np.zeros(0, np.int64)
        return cls(z, z, z, np.zeros(0), np.zeros(0))


@dataclass(frozen=True, eq=False)
class FusionRun:
    """What one fusion run published and kept.

    ``causal_t_ns`` (U,), ``causal_p_m`` (U, 3), ``causal_quat_xyzw`` (U, 4): every published
    /odometry; ``update_ms`` (U,) the estimator's update time of each (its keyframe's solve, NaN where
    that failed); ``final``: the final
    trajectory (`EvalConfig.final_trajectory`: the batch solve of the run's factors, or the
    fixed-lag smoother's history at the end); ``batch``: how the batch solve went (None for
    fixed_lag); ``wheel_scale``: the wheel's scale (true speed / reading) the estimator ended with.
    """

    causal_t_ns: np.ndarray
    causal_p_m: np.ndarray
    causal_quat_xyzw: np.ndarray
    update_ms: np.ndarray
    final: TrajectoryHistory
    batch: BatchResult | None
    counters: dict[str, int]
    resets: list[tuple[int, str]] = field(default_factory=list)
    gpr_fed: int = 0
    wall_s: float = 0.0
    wheel_scale: float = 1.0


def _events(streams: SensorStreams, gpr: GprObservations) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    parts = [
        (streams.trace_t_ns, _TRACE),
        (streams.ground_truth_t_ns, _GROUND_TRUTH),
        (streams.imu_t_ns, _IMU),
        (streams.wheel_t_ns, _WHEEL),
        (gpr.arrival_ns, _GPR),
    ]
    t = np.concatenate([np.asarray(a, dtype=np.int64) for a, _ in parts])
    kind = np.concatenate([np.full(len(a), k, dtype=np.int8) for a, k in parts])
    index = np.concatenate([np.arange(len(a)) for a, _ in parts])
    order = np.lexsort((index, kind, t))
    return t[order], kind[order], index[order]


def run_fusion(
    streams: SensorStreams,
    gpr: GprObservations | None,
    fusion: FusionConfig,
    cfg: EvalConfig | None = None,
) -> FusionRun:
    """Play the streams (and the GPR observations, None for none) into a fresh estimator."""
    cfg = cfg if cfg is not None else EvalConfig()
    gpr = gpr if gpr is not None else GprObservations.empty()
    if streams.imu_t_ns.size == 0:
        raise SequenceError("run_fusion: the sequence has no IMU samples")
    t_all, kinds, idx = _events(streams, gpr)
    est = FusionEstimator(fusion, record_graph=cfg.final_trajectory == "batch")
    clock_ns = int(round(cfg.clock_period_s * 1e9))
    period_ns = int(round(cfg.fusion_timer_period_s * 1e9))
    accel, gyro = streams.accel_mps2, streams.gyro_radps
    wheel_v, wheel_var = streams.wheel_v_mps.tolist(), streams.wheel_var_m2ps2.tolist()
    g_mid = ((gpr.t_start_ns + gpr.t_end_ns) // 2).tolist()
    g_v, g_var = gpr.v_fwd_mps.tolist(), gpr.variance_m2ps2.tolist()
    out_t: list[int] = []
    out_p: list[np.ndarray] = []
    out_q: list[np.ndarray] = []
    out_ms: list[float] = []
    last_published = -1
    now: int | None = None
    next_timer: int | None = None

    def publish(update) -> None:  # noqa: ANN001 - gpr_fusion.Update or None
        """As the node does: publish the update's estimate, then solve the keyframe if that is still to come."""
        nonlocal last_published
        if update is None:
            return
        solved = est.solve_pending() if update.pending else update  # None: the solve failed (a reset)
        stats = solved.stats if solved is not None else None
        if update.estimate.t_ns <= last_published:
            return
        last_published = update.estimate.t_ns
        out_t.append(update.estimate.t_ns)
        out_p.append(update.estimate.p_odom_m)
        out_q.append(update.estimate.quat_xyzw)
        out_ms.append(stats.update_time_ms if stats is not None else np.nan)

    wall0 = time.perf_counter()
    for t, kind, i in zip(t_all.tolist(), kinds.tolist(), idx.tolist(), strict=True):
        if kind != _GPR and (now is None or t - now >= clock_ns or t < now):
            now = t
            if next_timer is None or now >= next_timer:
                publish(est.tick(now))
                next_timer = (now // period_ns + 1) * period_ns
        if kind == _IMU:
            publish(est.add_imu(t, accel[i], gyro[i]))
        elif kind == _WHEEL:
            est.add_wheel(t, wheel_v[i], wheel_var[i])
        elif kind == _GPR:
            est.add_gpr(g_mid[i], g_mid[i], g_v[i], g_var[i])
    batch = batch_trajectory(est) if cfg.final_trajectory == "batch" else None
    wall_s = time.perf_counter() - wall0
    n = len(out_t)
    return FusionRun(
        causal_t_ns=np.array(out_t, dtype=np.int64),
        causal_p_m=np.array(out_p).reshape(n, 3),
        causal_quat_xyzw=np.array(out_q).reshape(n, 4),
        update_ms=np.array(out_ms),
        final=batch.history if batch is not None else est.history(),
        batch=batch,
        counters=est.counters,
        resets=[(r.t_ns, r.reason) for r in est.resets],
        gpr_fed=len(gpr),
        wall_s=wall_s,
        wheel_scale=est.wheel_scale[0],
    )
