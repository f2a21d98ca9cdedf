"""The estimator: a fixed-lag factor graph of IMU, wheel-encoder and intermittent GPR factors.

`FusionEstimator` is the front: it checks and orders the inputs and runs the parts, each in its own module:
start-up (`startup`, `alignment`), the keyframe builder (`keyframes`, its trigger in `trigger`), the smoother window
and the run's history (`window`), GPR attachment (`gpr_queue`) and estimate assembly (`assembly`); the wheel's slips
(`slips`, a slip's onset taken back by `retraction`) and scale (`wheel_scale`, from the IMU's `speed_changes` and
GPR), the published pose's continuity (`continuity`) and the sensors' mounting (`mounting`) sit beside.
No relinearization by default (`relinearize` turns it on); why, and what the window costs: docs/DESIGN.md,
sections 2.7 and 4.8. `history()` stitches each keyframe's estimate as it left the window to the window's current
one; offline, `gpr_fusion.batch` solves every recorded factor of the run instead.

Failure handling: a gtsam exception, a non-finite or absurd state or marginal, or a keyframe interval longer than
`max_keyframe_gap_s` resets the graph (counted, with a reason); the next keyframe re-initialises from a fresh
gravity alignment at the last good position and yaw, so odom stays continuous. A stamp or the clock going back by
more than `clock_jump_back_s` (a bag loop) restarts from scratch: origin at zero, history cleared.
"""

from __future__ import annotations

import time

import gtsam
import numpy as np

from gpr_common import stamps
from gpr_fusion import inputs
from gpr_fusion.alignment import initial_priors
from gpr_fusion.assembly import keyframe_estimate, predicted_estimate, problem_of, update_stats
from gpr_fusion.config import FusionConfig
from gpr_fusion.continuity import ContinuousPose
from gpr_fusion.gpr_queue import GprObservation, GprQueue
from gpr_fusion.imu import ImuInterval, preintegration_params
from gpr_fusion.keyframes import Keyframe, KeyframeStep, WheelQueue, interval_factors
from gpr_fusion.mounting import Mounting
from gpr_fusion.retraction import RecentWheelFactors, Retraction, WheelFactor
from gpr_fusion.slips import SlipDetector
from gpr_fusion.speed_changes import SpeedChanges
from gpr_fusion.startup import Origin, StartupWindow, origin_at
from gpr_fusion.state import Estimate, ResetEvent, TrajectoryHistory, Update, UpdateStats
from gpr_fusion.trigger import IMU_COUNT, TIMER, KeyframeTrigger
from gpr_fusion.wheel_scale import WheelScaleFilter
from gpr_fusion.window import HistoryBuffer, RunHistory, SmootherWindow, isam2_params

INIT = "init"


class FusionEstimator:
    """IMU + wheel + GPR fusion on a fixed-lag smoother; feed it measurements in stamp order.

    Inputs (stamps int ns): `add_imu` (200 Hz specific force, REP-145), `add_wheel` (forward body speed and its
    variance), `add_gpr` (forward speed over a window [t_start, t_end]), `tick` (the node's clock, for the timer
    trigger). `add_imu` and `tick` return an `Update` when they made a keyframe. With `odom_publish_before_solve`,
    the `Update` of an IMU-count keyframe is its IMU prediction (`Update.pending`): publish it, then call
    `solve_pending`, which every later input and `propagated`, `history` or `recorded_estimate` run first if the
    caller did not. With `record_graph`, every factor
    and initial value added is also kept in `recorded_factors` / `recorded_values`, and every keyframe's
    (index, t_ns) in `recorded_keyframes` (since the last restart), for a batch solve of the whole run
    (`gpr_fusion.batch`) started from `recorded_estimate()`.
    """

    def __init__(self, config: FusionConfig | None = None, *, record_graph: bool = False) -> None:
        self.config = c = config if config is not None else FusionConfig()
        self._params = preintegration_params(c)
        self._gap_params = preintegration_params(c, noise_scale=c.imu_gap_noise_scale)
        self._isam_params = isam2_params(c)
        jump_ns = int(round(c.clock_jump_back_s * 1e9))
        self._gates = {name: stamps.StampOrder(jump_back_ns=jump_ns) for name in ("imu", "wheel", "gpr", "clock")}
        self._counters = dict.fromkeys(inputs.COUNTER_NAMES, 0)
        self._resets: list[ResetEvent] = []
        self._run = RunHistory(record_graph)
        self._next_index = 0
        # last good (t_ns, position, odom velocity, yaw, yaw rate) before a failure reset
        self._origin: Origin | None = None
        self._last_wheel: tuple[int, float] | None = None
        self._last_estimate: Estimate | None = None
        self._last_stats: UpdateStats | None = None
        self._last_output_ns: int | None = None
        self._gpr_dropped_since_update = 0
        self._scale = WheelScaleFilter(
            prior_sigma=c.wheel_scale_prior_sigma, random_walk=c.wheel_scale_random_walk,
            history_s=c.wheel_scale_history_s, min_speed_mps=c.wheel_scale_min_speed_mps,
            gate_sigmas=c.wheel_scale_gate_sigmas, gpr_bias_sigma=c.wheel_scale_gpr_bias_sigma,
            window_pad_s=c.wheel_scale_window_pad_s, imu_bias_sigma=c.wheel_scale_imu_bias_sigma,
            imu_bias_walk=c.wheel_scale_imu_bias_walk,
        )
        self._speed_changes = SpeedChanges(  # a slip shows a window of the detector's after its onset
            window_s=c.wheel_scale_imu_window_s, max_gap_s=c.wheel_scale_imu_max_gap_s,
            hold_s=c.wheel_slip_window_s + c.wheel_slip_average_s,
        )
        self._continuity = ContinuousPose(c.odom_max_correction_mps, c.odom_max_correction_radps)
        self._mount = Mounting(c.imu_mount_rpy_rad, c.imu_mount_xyz_m, c.gpr_antenna_xyz_m)
        self._slips = SlipDetector(threshold_mps=c.wheel_slip_threshold_mps, window_s=c.wheel_slip_window_s,
                                   average_s=c.wheel_slip_average_s, max_s=c.wheel_slip_max_s,
                                   bias_window_s=c.wheel_slip_bias_window_s)
        self._retract = c.wheel_slip_detection and c.wheel_slip_retract
        self._begin_init()

    # ----------------------------------------------------------------------------- inputs

    def add_imu(self, t_ns: int, accel_mps2: np.ndarray, gyro_radps: np.ndarray) -> Update | None:
        """One IMU sample: (3,) specific force (reads +g on z at rest) and (3,) rate, in the IMU's axes (base_link's
        unless the config gives its mounting)."""
        self._settle()
        t_ns = inputs.as_stamp(t_ns, "t_ns")
        accel = inputs.as_vec3(accel_mps2, "accel_mps2")
        gyro = inputs.as_vec3(gyro_radps, "gyro_radps")
        bad = inputs.check_imu(accel, gyro, self.config)
        if bad is not None:
            self._counters[f"imu_rejected_{bad}"] += 1
            return None
        if not self._stamp_ok("imu", t_ns):
            return None
        accel, gyro = self._mount.imu_to_body(t_ns, accel, gyro)
        self._counters["imu_accepted"] += 1
        if self.config.wheel_slip_detection:
            self._slips.add_imu(t_ns, float(accel[0]))
        if self.config.wheel_scale_from_imu:
            self._speed_changes.add_imu(t_ns, float(accel[0]))
        if self._startup is not None:
            return self._initialize() if self._startup.add_imu((t_ns, accel, gyro), self._last_wheel) else None
        return self._add_running_imu(t_ns, accel, gyro)

    def _add_running_imu(self, t_ns: int, accel: np.ndarray, gyro: np.ndarray) -> Update | None:
        if t_ns <= self._interval.t_start_ns:
            self._counters["imu_late"] += 1
            return None
        self._interval.add(t_ns, accel, gyro)
        self._trigger.count_imu()
        if not self._trigger.due_on_count():
            return None
        if self.config.odom_publish_before_solve and not self._interval.gap and self._last_estimate is not None:
            self._pending_ns = t_ns
            return Update(predicted_estimate(self._state, self._interval, self._continuity, self._last_estimate,
                                             self._scale.scale), None)
        return self._keyframe(t_ns, IMU_COUNT)

    def solve_pending(self) -> Update | None:
        """Solve the keyframe whose prediction `add_imu` returned (`Update.pending`); its `Update` (the solved
        estimate and the stats), or None when none was pending or the solve failed (a reset, counted)."""
        t_ns, self._pending_ns = self._pending_ns, None
        return self._keyframe(t_ns, IMU_COUNT) if t_ns is not None else None

    def _settle(self) -> None:
        """Solve a keyframe left pending before anything else reads or changes the estimator."""
        if self._pending_ns is not None:
            self.solve_pending()

    def add_wheel(self, t_ns: int, v_fwd_mps: float, variance_m2ps2: float) -> bool:
        """One wheel-encoder forward body speed and its variance; True when it will be used."""
        self._settle()
        t_ns = inputs.as_stamp(t_ns, "t_ns")
        v, var = float(v_fwd_mps), float(variance_m2ps2)
        bad = inputs.check_wheel(v, var, self.config)
        if bad is not None:
            self._counters[f"wheel_rejected_{bad}"] += 1
            return False
        if not self._stamp_ok("wheel", t_ns):
            return False
        self._counters["wheel_accepted"] += 1
        if self.config.wheel_slip_detection and self._slips.slipping(t_ns, v):
            self._counters["wheel_slipping"] += 1
            self._speed_changes.slip(t_ns)
            if self._retract and self._slips.began:
                self._retract_wheel(self._slips.onset_ns)
            return False
        self._last_wheel = (t_ns, v)
        self._scale.add_wheel(t_ns, v)
        if self.config.wheel_scale_from_imu:
            self._speed_changes.add_wheel(t_ns, v, var)
            for change in self._speed_changes.ready():
                self._scale.add_speed_change(change, self.config.imu_accel_noise_density)
        if self._startup is not None:
            self._startup.add_wheel(t_ns, v)
            return False
        if t_ns <= self._state.t_ns:
            self._counters["wheel_late"] += 1
            return False
        self._wheel.append(t_ns, v, var)
        return True

    def add_gpr(self, t_start_ns: int, t_end_ns: int, v_fwd_mps: float, variance_m2ps2: float) -> bool:
        """One GPR forward speed over the window [t_start, t_end] (stamped at the midpoint).

        True when it is queued for a factor; it is attached (or counted too late) at the first block-boundary
        update with a keyframe at or after its midpoint (`gpr_queue`).
        """
        self._settle()
        t_start_ns = inputs.as_stamp(t_start_ns, "t_start_ns")
        t_end_ns = inputs.as_stamp(t_end_ns, "t_end_ns")
        v, var = float(v_fwd_mps), float(variance_m2ps2)
        bad = inputs.check_gpr(t_start_ns, t_end_ns, v, var, self.config)
        if bad is not None:
            self._counters[f"gpr_rejected_{bad}"] += 1
            return False
        v = self._mount.gpr_to_body(t_start_ns, t_end_ns, v)  # the antenna's speed -> the body origin's
        t_mid_ns = (t_start_ns + t_end_ns) // 2
        if not self._stamp_ok("gpr", t_mid_ns):
            return False
        self._counters["gpr_accepted"] += 1
        if not self.config.use_gpr:
            self._counters["gpr_disabled"] += 1
            return False
        if self.config.wheel_scale_state:
            self._scale.add_gpr(t_start_ns, t_end_ns, v, var)
        if self._startup is not None or len(self._gpr) >= self.config.gpr_max_pending:
            self._counters["gpr_dropped"] += 1
            self._gpr_dropped_since_update += 1
            return False
        self._gpr.append(GprObservation(t_mid_ns, v, var))
        return True

    def tick(self, now_ns: int) -> Update | None:
        """The caller's clock (ROS time): makes a keyframe when the timer interval elapsed."""
        self._settle()
        now_ns = inputs.as_stamp(now_ns, "now_ns")
        gate = self._gates["clock"]
        verdict = gate.check(now_ns)
        if verdict == stamps.JUMP_BACK:
            self._reset(f"clock jumped back by {(gate.last_ns - now_ns) * 1e-9:.3f} s", now_ns, restart=True)
            self._gates["clock"].accept(now_ns)
            return None
        if verdict is not None:
            return None
        gate.accept(now_ns)
        if self._startup is not None or not self._trigger.due_on_timer(now_ns):
            return None
        return self._keyframe(max(now_ns, self._interval.last_sample_ns), TIMER)

    # ---------------------------------------------------------------------------- outputs

    initialized = property(lambda self: self._startup is None, doc="True once the first keyframe exists.")
    counters = property(lambda self: dict(self._counters), doc="A copy of the counters (`inputs.COUNTER_NAMES`).")
    resets = property(lambda self: tuple(self._resets), doc="Every reset so far, oldest first.")
    last_estimate = property(lambda self: self._last_estimate, doc="The estimate of the latest update.")
    last_stats = property(lambda self: self._last_stats, doc="The stats of the latest update.")
    wheel_scale = property(lambda self: (self._scale.scale, self._scale.sigma),
                           doc="The scale on new wheel speeds and its sigma (1 and the prior until the IMU or GPR "
                               "calibrates it).")
    smoother = property(lambda self: self._window.smoother if self._window is not None else None,
                        doc="The underlying smoother (read it, do not update it), None while initialising.")
    window_stamps_ns = property(lambda self: [row[0] for row in self._window.rows] if self._window else [],
                                doc="The stamps of the keyframes in the smoother's window, oldest first.")
    imu_samples_to_keyframe = property(
        lambda self: self._trigger.samples_to_keyframe if self._startup is None else None,
        doc="IMU samples until the count makes the next keyframe (1: the next sample); None while initialising.")
    recorded_factors = property(lambda self: self._run.factors, doc="Every factor added (with `record_graph`).")
    recorded_values = property(lambda self: self._run.values, doc="Every initial value added (`record_graph`).")
    recorded_keyframes = property(lambda self: self._run.keyframes, doc="(index, t_ns) of every keyframe.")

    def propagated(self) -> Estimate | None:
        """IMU-rate prediction at the newest IMU stamp from the last keyframe (None if none newer); its covariances
        are those of the last keyframe (a lower bound)."""
        self._settle()
        last = self._last_estimate
        if self._startup is not None or self._interval.n_samples == 0 or last is None:
            return None
        t_ns = self._interval.last_sample_ns
        if self._last_output_ns is not None and t_ns <= self._last_output_ns:
            return None
        self._last_output_ns = t_ns
        return predicted_estimate(self._state, self._interval, self._continuity, last, self._scale.scale)

    def recorded_estimate(self) -> gtsam.Values:
        """The online estimate of every recorded state: as it left the window, or the smoother's current one inside
        it; the initial value (IMU prediction) of states a failure reset lost."""
        self._settle()
        out = gtsam.Values(self._run.values)
        out.update(self._run.frozen)
        if self._window is not None and self._run.record:
            for _, index, _ in self._window.rows:
                out.update(self._window.state_values(index))
        return out

    def history(self) -> TrajectoryHistory:
        """All keyframes since the start (or the last restart), smoothed where still in the window."""
        self._settle()
        recent = HistoryBuffer()
        if self._window is not None:
            for t_ns, index, _ in self._window.rows:
                recent.append(*self._window.read(index, t_ns))
        return self._run.rows.joined(recent)

    # --------------------------------------------------------------------------- internals

    def _begin_init(self) -> None:
        c = self.config
        self._pending_ns: int | None = None  # the IMU-count keyframe whose prediction was returned, to solve
        self._startup: StartupWindow | None = StartupWindow(c)
        self._window: SmootherWindow | None = None
        self._interval: ImuInterval | None = None
        self._state: Keyframe | None = None
        self._wheel = WheelQueue()
        # the graph segment's recent wheel factors, and those to replace in the next update (`retraction`)
        self._recent_wheel = RecentWheelFactors(keep_s=2.0 * (c.wheel_slip_window_s + c.wheel_slip_average_s))
        self._retracting: list[Retraction] = []
        self._gpr = GprQueue(c)
        self._last_covs: tuple[np.ndarray, ...] | None = None
        self._trigger = KeyframeTrigger(
            imu_samples=c.keyframe_imu_samples, interval_ns=int(round(c.keyframe_timer_interval_s * 1e9))
        )

    def _stamp_ok(self, stream: str, t_ns: int) -> bool:
        gate = self._gates[stream]
        verdict = gate.check(t_ns)
        if verdict == stamps.JUMP_BACK:
            jump_s = (gate.last_ns - t_ns) * 1e-9
            self._reset(f"{stream} stamp jumped back by {jump_s:.3f} s (bag loop?)", t_ns, restart=True)
        elif verdict is not None:
            self._counters[f"{stream}_rejected_{inputs.STAMP_REJECTIONS[verdict]}"] += 1
            return False
        gate.accept(t_ns)
        return True

    def _initialize(self) -> Update | None:
        """The first keyframe of a graph from the closed start-up window (`startup`), at the origin or the last
        good keyframe before a failure; the window's trailing motion goes into the first interval."""
        t_perf = (time.perf_counter(), time.process_time())
        start = self._startup.close(self._last_wheel)
        self._startup = None
        origin_p, origin_yaw = origin_at(self._origin, start.t0_ns, self.config.max_keyframe_gap_s)
        k = self._next_index
        self._next_index += 1
        graph, values = initial_priors(self.config, start.align(self.config, origin_yaw), k=k,
                                       position_m=origin_p, v_fwd_mps=start.v_fwd_mps)
        self._window = SmootherWindow(self.config, self._isam_params, start.t0_ns, k)
        step = KeyframeStep(k, start.t0_ns, 0.0, INIT, t_perf, held=start.held,
                            mean_gyro_radps=start.gyro_radps.mean(axis=0), interval_s=start.span_s,
                            imu_samples=len(start.t_ns))
        update = self._commit(graph, values, step)
        for t_ns, accel, gyro in start.moving if self._window is not None else ():
            self._add_running_imu(t_ns, accel, gyro)  # fewer than a keyframe's worth: no update here
        return update

    def _keyframe(self, t_ns: int, reason: str) -> Update | None:
        """Close the IMU interval at `t_ns` and add keyframe k: its factors (`keyframes`), the window's
        marginalisation, and at a block boundary the GPR factors that are due (`gpr_queue`)."""
        c, prev, interval = self.config, self._state, self._interval
        t_perf = (time.perf_counter(), time.process_time())
        if (t_ns - prev.t_ns) * 1e-9 > c.max_keyframe_gap_s:
            gap_s = (t_ns - prev.t_ns) * 1e-9
            self._reset(f"keyframe interval of {gap_s:.3f} s exceeds max_keyframe_gap_s", t_ns, restart=False)
            return None
        pim, imu_gap = interval.close(t_ns, prev.pose.rotation())
        k = self._next_index
        self._next_index += 1
        scale = self._scale.scale
        f = interval_factors(c, prev, k, t_ns, interval, pim, imu_gap, self._wheel, scale)
        if f.stationary is not None:
            self._counters[f.stationary] += 1
        t_s = self._window.stamp(t_ns)
        self._window.rows.append((t_ns, k, t_s))
        self._window.marginalise_before(t_s - c.smoother_lag_s, self._run)
        gpr = (0, 0)
        if t_s != prev.t_s:  # late GPR factors go in at block boundaries only
            gpr = self._gpr.attach(f.graph, self._window.rows, t_ns)
            self._counters["gpr_used"] += gpr[0]
            self._counters["gpr_too_late"] += gpr[1]
        # a factor to replace whose keyframes leave the window in this update stays (only with a lag under a second)
        retractions = [r for r in self._retracting if self._window.holds(r.old.prev.index)]
        self._retracting = []
        first_replacement = f.graph.size()
        for r in retractions:
            f.graph.add(r.factor)
            self._run.remove(r.old.recorded_at)
        recorded_at = self._run.factors.size()  # where this update's factors go in the recorded graph
        step = KeyframeStep(k, t_ns, t_s, reason, t_perf, held=interval.held,
                            mean_gyro_radps=interval.mean_gyro_radps(), interval_s=(t_ns - prev.t_ns) * 1e-9,
                            imu_samples=interval.n_samples, imu_gap=imu_gap, wheel_samples=len(f.wheel_used), gpr=gpr)
        update = self._commit(f.graph, f.values, step, remove=[r.old.slot for r in retractions])
        if update is not None and self._retract:  # where this update's wheel factors went, for a slip found later
            slots = self._window.new_slots()
            self._recent_wheel.add(WheelFactor(prev, k, t_ns, f.wheel_used, scale, slots[f.wheel_at],
                                               recorded_at + f.wheel_at))
            for n, r in enumerate(retractions, start=first_replacement):
                self._recent_wheel.add(r.placed(slots[n], recorded_at + n))
        return update

    def _commit(self, graph: gtsam.NonlinearFactorGraph, values: gtsam.Values, step: KeyframeStep,
                remove: list[int] | None = None) -> Update | None:
        """Solve with keyframe `step.k` added (and the factors in the slots `remove` taken out); publish its
        estimate, or reset on a failure."""
        c = self.config
        self._run.add(graph, values, step.k, step.t_ns)
        carried = self._last_covs if c.compute_covariance and step.gpr[0] > 0 else None
        try:
            sol = self._window.update(graph, values, step.k, step.t_s, carried, remove)
        except Exception as exc:  # any gtsam failure resets the graph instead of killing the node
            self._reset(f"gtsam {type(exc).__name__}: {exc}", step.t_ns, restart=False)
            return None
        problem = problem_of(c, sol)
        if problem is not None:
            self._reset(problem, step.t_ns, restart=False)
            return None
        previous_now = self._window.pose(self._state.index) if self._state is not None else None
        published = self._continuity.follow(step.t_ns, sol.pose, previous_now)
        estimate = keyframe_estimate(c, step, sol, published, self._scale.scale)
        self._state = Keyframe(step.k, step.t_ns, step.t_s, sol.pose, sol.velocity, sol.bias)
        self._last_covs = sol.covs
        self._interval = ImuInterval(self._params, self._gap_params, sol.bias, step.t_ns, step.held,
                                     max_hold_ns=int(round(c.imu_max_hold_s * 1e9)), gravity_mps2=c.gravity_mps2)
        self._trigger.restart(step.t_ns)
        self._counters["keyframes"] += 1
        self._counters["keyframes_timer"] += step.reason == TIMER
        self._counters["keyframes_imu_gap"] += step.imu_gap
        stats = update_stats(step, graph.size(), sol, self._gpr_dropped_since_update, len(self._window.rows))
        self._gpr_dropped_since_update = 0
        self._last_estimate, self._last_stats, self._last_output_ns = estimate, stats, step.t_ns
        return Update(estimate, stats)

    def _retract_wheel(self, since_ns: int) -> None:
        """A slip whose span began at `since_ns`: its readings leave the queue now and the recent wheel factors in
        the next update (`retraction`)."""
        if self._startup is not None:
            return
        retractions = self._recent_wheel.retract(since_ns, self.config)
        self._retracting.extend(retractions)
        self._counters["wheel_retracted"] += self._wheel.drop_from(since_ns) + sum(r.taken_back for r in retractions)

    def _reset(self, reason: str, t_ns: int, *, restart: bool) -> None:
        self._counters["resets"] += 1
        self._counters["gpr_dropped"] += len(self._gpr)
        self._gpr_dropped_since_update += len(self._gpr)
        self._resets.append(ResetEvent(t_ns=t_ns, reason=reason, count=self._counters["resets"]))
        if restart:
            self._continuity.reset()
            self._origin = None
            self._run.restart()
            self._last_wheel = None
            self._last_output_ns = None
            self._scale.reset()
            self._speed_changes.reset()
            self._slips.reset()
            for gate in self._gates.values():
                gate.clear()
        elif self._state is not None:
            # Keyframes still in the window at a failure are lost from the history (their
            # estimates may be the bad ones); odom continues from the last good keyframe.
            s, last = self._state, self._last_estimate
            yaw_rate = float(last.omega_body_radps[2]) if last is not None else 0.0
            self._origin = Origin(s.t_ns, s.pose.translation(), s.velocity, s.pose.rotation().yaw(), yaw_rate)
        self._begin_init()
