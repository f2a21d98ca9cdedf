"""The estimator: a fixed-lag factor graph of IMU, wheel-encoder and intermittent GPR factors.

Keyframe k holds X(k) Pose3 (body in odom), V(k) velocity in odom, B(k) IMU bias (15-D).
Factors, per keyframe interval (k-1, k]:

- `CombinedImuFactor(X, V, X', V', B, B')`: IMU preintegration *and* the bias random walk in
  one factor (chosen over ImuFactor + a bias BetweenFactor: it keeps the correlation between
  the preintegrated motion and the bias drift, and is one factor fewer to relinearize);
- a wheel factor on the full body velocity, interpolated inside the interval at the mean
  stamp of its wheel samples: forward = their mean speed, lateral = vertical = 0 (the
  non-holonomic constraint). An interval without wheel data gets the non-holonomic rows
  alone, on keyframe k;
- a GPR factor on the forward body speed for each GPR observation whose midpoint t_mid lies
  in the interval, t_(k-1) < t_mid <= t_k: it constrains the forward speed interpolated at
  t_mid between keyframes k-1 and k, nothing else. An interval without a GPR observation
  gets none: there is no interpolation across GPR gaps.

Wheel scale (`wheel_scale_state`): the wheel factors use s x the wheel's speed, where s (its
radius error) is calibrated against the GPR speeds beside the graph (`wheel_scale.py`); GPR
factors alone cannot move it (white-noise wheel factors outvote them). Without GPR, s = 1.

Trigger: a keyframe when N IMU samples have accumulated (stamp: the N-th sample's), or when
`tick(now_ns)` finds the timer interval elapsed on the caller's (ROS) clock (stamp:
max(now, newest IMU stamp)). `imu.py` says what an interval with little or no IMU gets.

Late GPR: an observation waits until a keyframe at or after its midpoint exists, and goes
into the graph at the next block-boundary update (below, at most `marginalize_block_s`
later) if both keyframes of its interval are still in the smoother after that update's
marginalisation; otherwise it is counted `gpr_too_late`.

Bounded cost, from measurements on this machine (200 Hz IMU, N = 20, see bench_fusion.py):
- `gtsam.IncrementalFixedLagSmoother` marginalises keyframes older than `smoother_lag_s`,
  so the Bayes tree keeps the window's size; plain iSAM2 keeps every state and its update
  time grows with the run (field notes: 0.4 ms -> 9.7 ms over 500 keyframes).
- Keyframe stamps handed to the smoother are floored to blocks of `marginalize_block_s`, so
  keyframes leave a block at a time. One keyframe per update made the re-eliminated part of
  the tree grow by a keyframe per update until iSAM2's 65 % rule forced a full batch
  re-elimination and relinearization (11 ms every ~3 s); in blocks it stays at ~5 keyframes.
- A late GPR factor re-eliminates the tree from its keyframe to the root (~2 ms for 3 s of
  lateness). A path over 65 % of the window triggers the batch step again, hence a lag of
  more than twice the GPR latency (default 8 s).
- GPR factors go in at block-boundary updates only: there the smoother passes its own
  ordering constraints, so iSAM2 does not pull the old GPR keyframes up to the root (which
  makes their later marginalisation re-eliminate most of the window). Before marginalisation
  starts (the first `smoother_lag_s`) there are no such constraints, which costs one batch
  step (~18 ms) soon after: the benchmark's maximum.
- After such an update the newest state sits deep in the tree and its marginal needs a long
  walk (3-7 ms): that one estimate carries the previous keyframe's marginals
  (`UpdateStats.covariance_carried`).
- QR factorization by default: with Cholesky (and relinearization on) the benchmark reset 4
  times in 3 minutes, as the field notes warned.
- Net (bench_fusion.py, 30 min, one core, CPU time per update): p50 1.3 ms, p99 3.2 ms, the
  first and last 10 % of updates 1.5 ms on average.

No relinearization by default: each factor keeps its first linearization point (the IMU
prediction for a new keyframe), as first-estimate Jacobians do. Yaw and position are
unobservable; factors relinearized at different points gave the estimate spurious yaw
information, the whole window's heading drifted away from its linearization points, and the
resulting relinearization (of old keyframes: a full batch step, 17 ms) diverged (a reset about
every 15 minutes of the benchmark, with any rotation threshold from 0.05 to 0.5 rad). Without
it: no reset in 30 minutes, and the same or better accuracy on the 6-minute run. The noise-free
tests are unaffected (the predictions are exact); `relinearize` turns it back on.

History: `history()` stitches each keyframe's estimate as it left the window to the window's
current one, so corrections that came later (a standstill's gyro bias, say) never reach the
older part; offline, `gpr_fusion.batch` solves every recorded factor of the run instead.

Failure handling: a gtsam exception, a non-finite or absurd state or marginal, or a keyframe
interval longer than `max_keyframe_gap_s` resets the graph (counted, with a reason); the next
keyframe re-initialises from a fresh gravity alignment at the last good position and yaw, so
odom stays continuous. A stamp or the clock going back by more than `clock_jump_back_s` (a
bag loop) restarts from scratch: origin at zero, history cleared.
"""

from __future__ import annotations

import bisect
import math
import time
from array import array
from dataclasses import dataclass

import gtsam
import numpy as np
from gtsam.symbol_shorthand import B, V, X

from gpr_common import stamps
from gpr_fusion import inputs
from gpr_fusion.alignment import align_gravity, initial_priors
from gpr_fusion.config import FusionConfig
from gpr_fusion.continuity import ContinuousPose
from gpr_fusion.factors import gpr_speed_factor, interpolation_alpha, non_holonomic_factor, wheel_factor
from gpr_fusion.frames import pose_cov_ros, quat_xyzw, twist_cov_ros
from gpr_fusion.imu import ImuInterval, preintegration_params
from gpr_fusion.mounting import Mounting
from gpr_fusion.state import Estimate, ResetEvent, TrajectoryHistory, Update, UpdateStats
from gpr_fusion.trigger import IMU_COUNT, TIMER, KeyframeTrigger
from gpr_fusion.wheel_scale import WheelScaleFilter

INIT = "init"
RUNNING = "running"

_WHEEL_FOR_INIT_NS = 500_000_000  # a wheel sample this recent sets the initial speed
_RECENT_GYRO_SAMPLES = 40  # the start-up window's last samples compared with its mean (0.2 s at 200 Hz)
_FREE_ACCEL_BIAS_SIGMA = 1e3  # m/s^2: a stationary update says nothing about the accelerometer bias


class _HistoryBuffer:
    """Keyframe rows in flat typed arrays: no Python object per row for the collector to walk."""

    def __init__(self) -> None:
        self.t_ns, self.p, self.q, self.v = array("q"), array("d"), array("d"), array("d")

    def append(self, t_ns: int, p: np.ndarray, q: np.ndarray, v: np.ndarray) -> None:
        self.t_ns.append(t_ns)
        self.p.extend(p.tolist())
        self.q.extend(q.tolist())
        self.v.extend(v.tolist())

    def joined(self, other: _HistoryBuffer) -> TrajectoryHistory:
        """These rows followed by `other`'s, as arrays (copies)."""

        def cat(a: array, b: array, dtype: type, width: int) -> np.ndarray:
            return np.concatenate([np.frombuffer(a, dtype), np.frombuffer(b, dtype)]).reshape(-1, width)

        return TrajectoryHistory(
            t_ns=cat(self.t_ns, other.t_ns, np.int64, 1).ravel(),
            p_odom_m=cat(self.p, other.p, np.float64, 3),
            quat_xyzw=cat(self.q, other.q, np.float64, 4),
            v_odom_mps=cat(self.v, other.v, np.float64, 3),
        )


@dataclass(frozen=True)
class _GprObservation:
    t_mid_ns: int
    v_fwd_mps: float
    variance: float


@dataclass(frozen=True)
class _Keyframe:
    index: int
    t_ns: int
    t_s: float  # smoother timestamp (block-floored seconds since the segment's first keyframe)
    pose: gtsam.Pose3
    velocity: np.ndarray
    bias: gtsam.imuBias.ConstantBias


class FusionEstimator:
    """IMU + wheel + GPR fusion on a fixed-lag smoother; feed it measurements in stamp order.

    Inputs (stamps int ns): `add_imu` (200 Hz specific force, REP-145), `add_wheel` (forward
    body speed and its variance), `add_gpr` (forward speed over a window [t_start, t_end]),
    `tick` (the node's clock, for the timer trigger). `add_imu` and `tick` return an `Update`
    when they made a keyframe. With `record_graph`, every factor and initial value added is
    also kept in `recorded_factors` / `recorded_values`, and every keyframe's (index, t_ns) in
    `recorded_keyframes` (since the last restart), for a batch solve of the whole run
    (`gpr_fusion.batch`) started from `recorded_estimate()`.
    """

    def __init__(self, config: FusionConfig | None = None, *, record_graph: bool = False) -> None:
        self.config = config if config is not None else FusionConfig()
        c = self.config
        self._params = preintegration_params(c)
        self._gap_params = preintegration_params(c, noise_scale=c.imu_gap_noise_scale)
        self._isam_params = gtsam.ISAM2Params()
        self._isam_params.setFactorization(c.factorization)
        thresholds = gtsam.ISAM2ThresholdMap()
        pose_thresholds = [c.relinearize_rotation_rad] * 3 + [c.relinearize_translation_m] * 3
        thresholds.insert(("x", np.array(pose_thresholds)))
        thresholds.insert(("v", np.full(3, c.relinearize_velocity_mps)))
        thresholds.insert(("b", np.full(6, c.relinearize_bias)))
        self._isam_params.setRelinearizeThreshold(thresholds)
        self._isam_params.relinearizeSkip = c.relinearize_skip
        self._isam_params.enableRelinearization = c.relinearize
        # reuse the factor slots that marginalisation empties: the factor list stays the window's size
        self._isam_params.findUnusedFactorSlots = True
        self._isam_params.setOptimizationParams(gtsam.ISAM2GaussNewtonParams(c.wildfire_threshold))
        jump_ns = int(round(c.clock_jump_back_s * 1e9))
        self._gates = {
            name: stamps.StampOrder(jump_back_ns=jump_ns) for name in ("imu", "wheel", "gpr", "clock")
        }
        self._counters = dict.fromkeys(inputs.COUNTER_NAMES, 0)
        self._resets: list[ResetEvent] = []
        self._record = record_graph
        self.recorded_factors = gtsam.NonlinearFactorGraph()
        self.recorded_values = gtsam.Values()
        self.recorded_keyframes: list[tuple[int, int]] = []
        self._frozen = gtsam.Values()  # recorded keyframes' estimates as they left the window
        self._history = _HistoryBuffer()
        self._next_index = 0
        # last good (t_ns, position, odom velocity, yaw, yaw rate) before a failure reset
        self._origin: tuple[int, np.ndarray, np.ndarray, float, float] | None = None
        self._last_wheel: tuple[int, float] | None = None
        self._last_estimate: Estimate | None = None
        self._last_stats: UpdateStats | None = None
        self._last_output_ns: int | None = None
        self._gpr_dropped_since_update = 0
        self._scale = WheelScaleFilter(
            prior_sigma=c.wheel_scale_prior_sigma, random_walk=c.wheel_scale_random_walk,
            history_s=c.wheel_scale_history_s, min_speed_mps=c.wheel_scale_min_speed_mps,
            gate_sigmas=c.wheel_scale_gate_sigmas, gpr_bias_sigma=c.wheel_scale_gpr_bias_sigma,
        )
        self._continuity = ContinuousPose(c.odom_max_correction_mps, c.odom_max_correction_radps)
        self._mount = Mounting(c.imu_mount_rpy_rad, c.imu_mount_xyz_m, c.gpr_antenna_xyz_m)
        self._begin_init()

    # ----------------------------------------------------------------------------- inputs

    def add_imu(self, t_ns: int, accel_mps2: np.ndarray, gyro_radps: np.ndarray) -> Update | None:
        """One IMU sample: (3,) specific force (reads +g on z at rest) and (3,) rate, in the IMU's axes (base_link's
        unless the config gives its mounting)."""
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
        if self._phase == INIT:
            self._init_samples.append((t_ns, accel, gyro))
            if len(self._init_samples) >= self.config.init_imu_samples and not self._standing_still(t_ns):
                return self._initialize()
            return None
        return self._add_running_imu(t_ns, accel, gyro)

    def _add_running_imu(self, t_ns: int, accel: np.ndarray, gyro: np.ndarray) -> Update | None:
        if t_ns <= self._interval.t_start_ns:
            self._counters["imu_late"] += 1
            return None
        self._interval.add(t_ns, accel, gyro)
        self._trigger.count_imu()
        if self._trigger.due_on_count():
            return self._keyframe(t_ns, IMU_COUNT)
        return None

    def add_wheel(self, t_ns: int, v_fwd_mps: float, variance_m2ps2: float) -> bool:
        """One wheel-encoder forward body speed and its variance; True when it will be used."""
        t_ns = inputs.as_stamp(t_ns, "t_ns")
        v, var = float(v_fwd_mps), float(variance_m2ps2)
        bad = inputs.check_wheel(v, var, self.config)
        if bad is not None:
            self._counters[f"wheel_rejected_{bad}"] += 1
            return False
        if not self._stamp_ok("wheel", t_ns):
            return False
        self._counters["wheel_accepted"] += 1
        self._last_wheel = (t_ns, v)
        self._scale.add_wheel(t_ns, v)
        if self._phase == INIT:
            if abs(v) <= self.config.still_speed_mps:
                self._init_still_ns = t_ns
            return False
        if t_ns <= self._state.t_ns:
            self._counters["wheel_late"] += 1
            return False
        self._wheel.append((t_ns, v, var))
        return True

    def add_gpr(self, t_start_ns: int, t_end_ns: int, v_fwd_mps: float, variance_m2ps2: float) -> bool:
        """One GPR forward speed over the window [t_start, t_end] (stamped at the midpoint).

        True when it is queued for a factor; it is attached (or counted too late) at the first
        block-boundary update with a keyframe at or after its midpoint.
        """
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
        if self._phase == INIT or len(self._gpr_pending) >= self.config.gpr_max_pending:
            self._counters["gpr_dropped"] += 1
            self._gpr_dropped_since_update += 1
            return False
        self._gpr_pending.append(_GprObservation(t_mid_ns, v, var))
        return True

    def tick(self, now_ns: int) -> Update | None:
        """The caller's clock (ROS time): makes a keyframe when the timer interval elapsed."""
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
        if self._phase == INIT or not self._trigger.due_on_timer(now_ns):
            return None
        return self._keyframe(max(now_ns, self._interval.last_sample_ns), TIMER)

    # ---------------------------------------------------------------------------- outputs

    @property
    def initialized(self) -> bool:
        """True once the first keyframe exists (after gravity alignment)."""
        return self._phase != INIT

    @property
    def counters(self) -> dict[str, int]:
        """A copy of all counters (names in `inputs.COUNTER_NAMES`)."""
        return dict(self._counters)

    @property
    def resets(self) -> tuple[ResetEvent, ...]:
        """Every reset so far, oldest first."""
        return tuple(self._resets)

    @property
    def last_estimate(self) -> Estimate | None:
        """The estimate of the latest update."""
        return self._last_estimate

    @property
    def last_stats(self) -> UpdateStats | None:
        """The stats of the latest update."""
        return self._last_stats

    @property
    def wheel_scale(self) -> tuple[float, float]:
        """The wheel-speed scale s applied to new wheel factors and its sigma (1 and the prior without GPR)."""
        return self._scale.scale, self._scale.sigma

    @property
    def smoother(self) -> gtsam.IncrementalFixedLagSmoother | None:
        """The underlying smoother (read it, do not update it), None while initialising."""
        return self._smoother

    def propagated(self) -> Estimate | None:
        """IMU-rate prediction at the newest IMU stamp from the last keyframe (None if none newer).

        Its covariances are those of the last keyframe (a lower bound).
        """
        last = self._last_estimate
        if self._phase == INIT or self._interval.n_samples == 0 or last is None:
            return None
        t_ns = self._interval.last_sample_ns
        if self._last_output_ns is not None and t_ns <= self._last_output_ns:
            return None
        s = self._state
        nav = self._interval.pim.predict(gtsam.NavState(s.pose, s.velocity), s.bias)
        pose = self._continuity.published_of(nav.pose())
        R = pose.rotation().matrix()
        v_odom = R @ (nav.attitude().matrix().T @ np.asarray(nav.velocity()))
        held = self._interval.held
        omega = (held[1] if held is not None else np.zeros(3)) - s.bias.gyroscope()
        out = Estimate(
            t_ns=t_ns,
            p_odom_m=pose.translation(),
            quat_xyzw=quat_xyzw(pose.rotation()),
            v_odom_mps=v_odom,
            v_body_mps=R.T @ v_odom,
            omega_body_radps=omega,
            pose_cov_ros=last.pose_cov_ros,
            twist_cov_ros=last.twist_cov_ros,
            gyro_bias_radps=s.bias.gyroscope(),
            accel_bias_mps2=s.bias.accelerometer(),
            propagated=True,
            wheel_scale=self._scale.scale,
        )
        self._last_output_ns = t_ns
        return out

    def recorded_estimate(self) -> gtsam.Values:
        """The online estimate of every recorded state: as it left the window, or the smoother's
        current one inside it; the initial value (IMU prediction) of states a failure reset lost."""
        out = gtsam.Values(self.recorded_values)
        out.update(self._frozen)
        if self._smoother is not None and self._record:
            for _, index, _ in self._window:
                out.update(self._state_values(index))
        return out

    def _state_values(self, index: int) -> gtsam.Values:
        """The smoother's current estimate of keyframe `index`'s pose, velocity and bias."""
        s, values = self._smoother, gtsam.Values()
        values.insert(X(index), s.calculateEstimatePose3(X(index)))
        values.insert(V(index), s.calculateEstimateVector(V(index)))
        values.insert(B(index), s.calculateEstimateConstantBias(B(index)))
        return values

    def history(self) -> TrajectoryHistory:
        """All keyframes since the start (or the last restart), smoothed where still in the window."""
        recent = _HistoryBuffer()
        if self._smoother is not None:
            for t_ns, index, _ in self._window:
                recent.append(*self._read_keyframe(index, t_ns))
        return self._history.joined(recent)

    # --------------------------------------------------------------------------- internals

    def _begin_init(self) -> None:
        c = self.config
        self._phase = INIT
        self._init_samples: list[tuple[int, np.ndarray, np.ndarray]] = []
        self._init_still_ns: int | None = None  # the last wheel reading of standstill during start-up
        self._smoother: gtsam.IncrementalFixedLagSmoother | None = None
        # (t_ns, index, smoother stamp) of the keyframes still in the smoother, oldest first
        self._window: list[tuple[int, int, float]] = []
        self._interval: ImuInterval | None = None
        self._state: _Keyframe | None = None
        self._wheel: list[tuple[int, float, float]] = []
        self._gpr_pending: list[_GprObservation] = []
        self._t0_ns = 0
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

    def _standing_still(self, t_ns: int) -> bool:
        """Whether the start-up window may grow: room left and a recent wheel reading of standstill.

        Without a wheel encoder (or with a stale one) the window closes at `init_imu_samples`.
        """
        c = self.config
        if len(self._init_samples) >= c.init_max_imu_samples or self._last_wheel is None:
            return False
        t_wheel_ns, v_mps = self._last_wheel
        if abs(t_ns - t_wheel_ns) > _WHEEL_FOR_INIT_NS or abs(v_mps) > c.still_speed_mps:
            return False
        # turning in place leaves the wheel still: the recent gyro must agree with the window's mean
        recent = np.mean([s[2] for s in self._init_samples[-_RECENT_GYRO_SAMPLES:]], axis=0)
        window = np.mean([s[2] for s in self._init_samples], axis=0)
        return bool(np.linalg.norm(recent - window) <= c.stationary_max_rate_radps)

    def _initialize(self) -> Update | None:
        """The first keyframe from the start-up window.

        When the window closes because the wheel started turning, the samples after its last
        standstill reading are motion: they are kept out of the gravity and gyro-bias averages
        and go into the first interval instead (if the window stays long enough without them).
        """
        c = self.config
        samples, moving = self._init_samples, []
        still_ns = self._init_still_ns
        if still_ns is not None and self._last_wheel is not None and self._last_wheel[0] > still_ns:
            n_keep = sum(1 for s in samples if s[0] <= still_ns)
            if n_keep >= c.init_imu_samples and len(samples) - n_keep < c.keyframe_imu_samples:
                samples, moving = samples[:n_keep], samples[n_keep:]
        self._init_samples = samples
        update = self._initialize_from_window()
        for t_ns, accel, gyro in moving:
            self._add_running_imu(t_ns, accel, gyro)  # fewer than a keyframe's worth: no update here
        return update

    def _initialize_from_window(self) -> Update | None:
        c = self.config
        t_perf = (time.perf_counter(), time.process_time())
        stamps = [s[0] for s in self._init_samples]
        accel = np.array([s[1] for s in self._init_samples])
        gyro = np.array([s[2] for s in self._init_samples])
        t0 = stamps[-1]
        origin_p, origin_yaw = self._origin_at(t0)
        al = align_gravity(
            accel,
            gyro,
            static_accel_std_mps2=c.init_static_accel_std_mps2,
            static_gyro_std_radps=c.init_static_gyro_std_radps,
            yaw_rad=origin_yaw,
            window_s=(stamps[-1] - stamps[0]) * 1e-9 * len(stamps) / max(len(stamps) - 1, 1),
        )
        v_wheel = 0.0
        if self._last_wheel is not None and abs(t0 - self._last_wheel[0]) <= _WHEEL_FOR_INIT_NS:
            v_wheel = self._last_wheel[1]
        k = self._next_index
        self._next_index += 1
        graph, values = initial_priors(c, al, k=k, position_m=origin_p, v_fwd_mps=v_wheel)
        self._smoother = gtsam.IncrementalFixedLagSmoother(c.smoother_lag_s, self._isam_params)
        self._t0_ns = t0
        self._window = [(t0, k, 0.0)]
        self._phase = RUNNING
        mean_gyro = gyro.mean(axis=0)
        held = (self._init_samples[-1][1], self._init_samples[-1][2])
        self._init_samples = []
        return self._commit(
            graph, values, k, t0, 0.0, INIT, t_perf,
            held=held, mean_gyro=mean_gyro, interval_s=(stamps[-1] - stamps[0]) * 1e-9 or 1.0 / 200.0,
            imu_samples=len(stamps), imu_gap=False, wheel_samples=0, gpr=(0, 0),
        )

    def _keyframe(self, t_ns: int, reason: str) -> Update | None:
        c = self.config
        t_perf = (time.perf_counter(), time.process_time())
        prev = self._state
        if (t_ns - prev.t_ns) * 1e-9 > c.max_keyframe_gap_s:
            gap_s = (t_ns - prev.t_ns) * 1e-9
            self._reset(f"keyframe interval of {gap_s:.3f} s exceeds max_keyframe_gap_s", t_ns, restart=False)
            return None
        interval = self._interval
        pim, imu_gap = interval.close(t_ns, prev.pose.rotation())
        i, k = prev.index, self._next_index
        self._next_index += 1
        graph = gtsam.NonlinearFactorGraph()
        graph.add(gtsam.CombinedImuFactor(X(i), V(i), X(k), V(k), B(i), B(k), pim))
        nav = pim.predict(gtsam.NavState(prev.pose, prev.velocity), prev.bias)
        values = gtsam.Values()
        values.insert(X(k), nav.pose())
        values.insert(V(k), np.asarray(nav.velocity()))
        values.insert(B(k), prev.bias)

        standing = self._standing_between(prev.t_ns, t_ns)
        n_wheel = self._add_wheel_factor(graph, prev, k, t_ns)
        if standing and not imu_gap and interval.n_samples >= 2:
            self._add_stationary_bias_factor(graph, prev, k, interval, (t_ns - prev.t_ns) * 1e-9)
        t_s = self._smoother_stamp(t_ns)
        self._window.append((t_ns, k, t_s))
        self._marginalise_before(t_s - c.smoother_lag_s)
        # Late GPR factors go in at block boundaries only (see the module docstring).
        gpr = self._attach_gpr(graph, t_ns) if t_s != prev.t_s else (0, 0)
        return self._commit(
            graph, values, k, t_ns, t_s, reason, t_perf,
            held=interval.held, mean_gyro=interval.mean_gyro_radps(),
            interval_s=(t_ns - prev.t_ns) * 1e-9, imu_samples=interval.n_samples, imu_gap=imu_gap,
            wheel_samples=n_wheel, gpr=gpr,
        )

    def _add_wheel_factor(self, graph: gtsam.NonlinearFactorGraph, prev: _Keyframe, k: int, t_ns: int) -> int:
        c = self.config
        used = [w for w in self._wheel if w[0] <= t_ns]
        self._wheel = [w for w in self._wheel if w[0] > t_ns]
        i = prev.index
        if not used:
            sigmas = np.array([c.wheel_lateral_sigma_mps, c.wheel_vertical_sigma_mps])
            graph.add(non_holonomic_factor(X(k), V(k), sigmas))
            return 0
        n = len(used)
        t_mean_ns = prev.t_ns + sum(w[0] - prev.t_ns for w in used) // n
        alpha = interpolation_alpha(t_mean_ns, prev.t_ns, t_ns)
        # Not divided by the sample count: wheel errors (slip, scale) are correlated in time.
        sigma_fwd = max(c.wheel_forward_sigma_scale * math.sqrt(sum(w[2] for w in used) / n),
                        c.wheel_forward_sigma_min_mps)
        sigmas = np.array([sigma_fwd, c.wheel_lateral_sigma_mps, c.wheel_vertical_sigma_mps])
        v_wheel = self._scale.scale * sum(w[1] for w in used) / n
        graph.add(wheel_factor((X(i), X(k)), (V(i), V(k)), alpha, v_wheel, sigmas))
        return len(used)

    def _standing_between(self, t0_ns: int, t1_ns: int) -> bool:
        """Whether the wheel read standstill through (t0, t1]: at least two readings, all of them still."""
        if not self.config.stationary_gyro_bias:
            return False
        speeds = [w[1] for w in self._wheel if t0_ns < w[0] <= t1_ns]
        return len(speeds) >= 2 and max(abs(v) for v in speeds) <= self.config.still_speed_mps

    def _add_stationary_bias_factor(
        self, graph: gtsam.NonlinearFactorGraph, prev: _Keyframe, k: int, interval: ImuInterval, dt_s: float
    ) -> None:
        """Zero angular-rate update: the mean gyro over a standing interval is the gyro bias, to the
        white noise's sigma over the interval (density / sqrt(dt)); the accelerometer part is left free."""
        c = self.config
        mean_gyro = interval.mean_gyro_radps()
        if np.linalg.norm(mean_gyro - prev.bias.gyroscope()) > c.stationary_max_rate_radps:
            self._counters["stationary_skipped_rate"] += 1
            return
        sigma = c.imu_gyro_noise_density / math.sqrt(max(dt_s, 1e-3))
        noise = gtsam.noiseModel.Diagonal.Sigmas(np.array([_FREE_ACCEL_BIAS_SIGMA] * 3 + [sigma] * 3))
        measured = gtsam.imuBias.ConstantBias(prev.bias.accelerometer(), mean_gyro)
        graph.add(gtsam.PriorFactorConstantBias(B(k), measured, noise))
        self._counters["stationary_updates"] += 1

    def _smoother_stamp(self, t_ns: int) -> float:
        # Block-floored seconds since the segment start (see FusionConfig.marginalize_block_s).
        block_ns = int(round(self.config.marginalize_block_s * 1e9))
        return ((t_ns - self._t0_ns) // block_ns) * self.config.marginalize_block_s

    def _marginalise_before(self, cutoff_s: float) -> None:
        # The smoother drops keys stamped < newest - lag in this update: freeze their estimates first.
        while self._window and self._window[0][2] < cutoff_s:
            t_ns, index, _ = self._window.pop(0)
            self._history.append(*self._read_keyframe(index, t_ns))
            if self._record:
                self._frozen.insert(self._state_values(index))

    def _attach_gpr(self, graph: gtsam.NonlinearFactorGraph, t_ns: int) -> tuple[int, int]:
        c = self.config
        used = too_late = 0
        robust = (c.gpr_robust_kernel, c.gpr_robust_k)
        keep: list[_GprObservation] = []
        stamps = [w[0] for w in self._window]
        for obs in self._gpr_pending:
            if obs.t_mid_ns > t_ns:
                keep.append(obs)
                continue
            j = bisect.bisect_left(stamps, obs.t_mid_ns)
            if j == 0:  # its interval starts before the oldest keyframe that survives this update
                too_late += 1
                continue
            (t_a, a, _), (t_b, b, _) = self._window[j - 1], self._window[j]
            sigma = max(c.gpr_sigma_scale * math.sqrt(obs.variance), c.gpr_sigma_min_mps)
            alpha = interpolation_alpha(obs.t_mid_ns, t_a, t_b)
            graph.add(gpr_speed_factor((X(a), X(b)), (V(a), V(b)), alpha, obs.v_fwd_mps, sigma, robust))
            used += 1
        self._gpr_pending = keep
        self._counters["gpr_used"] += used
        self._counters["gpr_too_late"] += too_late
        return used, too_late

    def _commit(
        self,
        graph: gtsam.NonlinearFactorGraph,
        values: gtsam.Values,
        k: int,
        t_ns: int,
        t_s: float,
        reason: str,
        t_perf: tuple[float, float],
        *,
        held: tuple[np.ndarray, np.ndarray] | None,
        mean_gyro: np.ndarray,
        interval_s: float,
        imu_samples: int,
        imu_gap: bool,
        wheel_samples: int,
        gpr: tuple[int, int],
    ) -> Update | None:
        c = self.config
        if self._record:
            for n in range(graph.size()):
                self.recorded_factors.add(graph.at(n))
            self.recorded_values.insert(values)
            self.recorded_keyframes.append((k, t_ns))
        try:
            self._smoother.update(graph, values, {X(k): t_s, V(k): t_s, B(k): t_s})
            pose = self._smoother.calculateEstimatePose3(X(k))
            velocity = np.asarray(self._smoother.calculateEstimateVector(V(k)))
            bias = self._smoother.calculateEstimateConstantBias(B(k))
            covs = None
            carried = c.compute_covariance and gpr[0] > 0 and self._last_covs is not None
            if carried:
                # After a late GPR factor the newest state is deep in the Bayes tree and its
                # marginal costs a long walk; the previous keyframe's (0.1 s older, without
                # the GPR information: conservative) stands in until the next update.
                covs = self._last_covs
            elif c.compute_covariance:
                # One joint marginal from the smoother's iSAM2 (a reference, not a copy): one
                # Bayes-tree walk instead of three, and the rotation-velocity cross term.
                joint = self._smoother.getISAM2().jointMarginalCovariance([X(k), V(k), B(k)])
                blocks = ((X(k), X(k)), (X(k), V(k)), (V(k), V(k)), (B(k), B(k)))
                covs = tuple(joint.at(a, b) for a, b in blocks)
        except Exception as exc:  # any gtsam failure resets the graph instead of killing the node
            self._reset(f"gtsam {type(exc).__name__}: {exc}", t_ns, restart=False)
            return None
        problem = self._sanity(pose, velocity, bias, covs)
        if problem is not None:
            self._reset(problem, t_ns, restart=False)
            return None

        previous = self._state  # None for the first keyframe of a graph
        previous_now = self._smoother.calculateEstimatePose3(X(previous.index)) if previous is not None else None
        published = self._continuity.follow(t_ns, pose, previous_now)
        v_body = pose.rotation().matrix().T @ velocity
        R = published.rotation().matrix()  # the published frame: velocity and covariances follow it
        omega = np.asarray(mean_gyro) - bias.gyroscope()
        if covs is not None:
            cov_pose, cov_pose_v, cov_v, cov_bias = covs
            cov_omega = (c.imu_gyro_noise_density**2 / max(interval_s, 1e-3)) * np.eye(3) + cov_bias[3:, 3:]
            cov_rot_v = np.empty((6, 6))
            cov_rot_v[:3, :3], cov_rot_v[:3, 3:] = cov_pose[:3, :3], cov_pose_v[:3, :]
            cov_rot_v[3:, :3], cov_rot_v[3:, 3:] = cov_pose_v[:3, :].T, cov_v
            pose_cov = pose_cov_ros(cov_pose, R)
            twist_cov = twist_cov_ros(cov_rot_v, cov_omega, R, v_body)
        else:
            pose_cov = twist_cov = np.full((6, 6), np.nan)
        estimate = Estimate(
            t_ns=t_ns,
            p_odom_m=published.translation(),
            quat_xyzw=quat_xyzw(published.rotation()),
            v_odom_mps=R @ v_body,
            v_body_mps=v_body,
            omega_body_radps=omega,
            pose_cov_ros=pose_cov,
            twist_cov_ros=twist_cov,
            gyro_bias_radps=bias.gyroscope(),
            accel_bias_mps2=bias.accelerometer(),
            wheel_scale=self._scale.scale,
        )
        self._state = _Keyframe(k, t_ns, t_s, pose, velocity, bias)
        self._last_covs = covs
        self._interval = ImuInterval(
            self._params, self._gap_params, bias, t_ns, held,
            max_hold_ns=int(round(c.imu_max_hold_s * 1e9)), gravity_mps2=c.gravity_mps2,
        )
        self._trigger.restart(t_ns)
        self._counters["keyframes"] += 1
        self._counters["keyframes_timer"] += reason == TIMER
        self._counters["keyframes_imu_gap"] += imu_gap
        stats = UpdateStats(
            t_ns=t_ns,
            keyframe_index=k,
            reason=reason,
            update_time_ms=(time.perf_counter() - t_perf[0]) * 1e3,
            update_cpu_ms=(time.process_time() - t_perf[1]) * 1e3,
            factors_added=graph.size(),
            imu_samples=imu_samples,
            imu_gap=imu_gap,
            wheel_samples=wheel_samples,
            gpr_used=gpr[0],
            gpr_too_late=gpr[1],
            gpr_dropped=self._gpr_dropped_since_update,
            window_keyframes=len(self._window),
            covariance_carried=carried,
        )
        self._gpr_dropped_since_update = 0
        self._last_estimate, self._last_stats, self._last_output_ns = estimate, stats, t_ns
        return Update(estimate, stats)

    def _sanity(
        self,
        pose: gtsam.Pose3,
        velocity: np.ndarray,
        bias: gtsam.imuBias.ConstantBias,
        covs: tuple[np.ndarray, ...] | None,
    ) -> str | None:
        c = self.config
        state = (pose.matrix(), velocity, bias.vector())
        if not all(np.isfinite(x).all() for x in state):
            return "non-finite state"
        if covs is not None and not all(np.isfinite(C).all() for C in covs):
            return "non-finite marginal covariance"
        speed = float(np.linalg.norm(velocity))
        if speed > c.sanity_max_speed_mps:
            return f"absurd speed {speed:.2f} m/s"
        bg = float(np.abs(bias.gyroscope()).max())
        if bg > c.sanity_max_gyro_bias_radps:
            return f"absurd gyro bias {bg:.3f} rad/s"
        ba = float(np.abs(bias.accelerometer()).max())
        if ba > c.sanity_max_accel_bias_mps2:
            return f"absurd accel bias {ba:.3f} m/s^2"
        return None

    def _read_keyframe(self, index: int, t_ns: int) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        pose = self._smoother.calculateEstimatePose3(X(index))
        velocity = np.asarray(self._smoother.calculateEstimateVector(V(index)))
        return t_ns, pose.translation(), quat_xyzw(pose.rotation()), velocity

    def _reset(self, reason: str, t_ns: int, *, restart: bool) -> None:
        self._counters["resets"] += 1
        self._counters["gpr_dropped"] += len(self._gpr_pending)
        self._gpr_dropped_since_update += len(self._gpr_pending)
        self._resets.append(ResetEvent(t_ns=t_ns, reason=reason, count=self._counters["resets"]))
        if restart:
            self._continuity.reset()
            self._origin = None
            self._history = _HistoryBuffer()
            self.recorded_factors, self.recorded_values = gtsam.NonlinearFactorGraph(), gtsam.Values()
            self.recorded_keyframes, self._frozen = [], gtsam.Values()
            self._last_wheel = None
            self._last_output_ns = None
            self._scale.reset()
            for gate in self._gates.values():
                gate.clear()
        elif self._state is not None:
            # Keyframes still in the window at a failure are lost from the history (their
            # estimates may be the bad ones); odom continues from the last good keyframe.
            s = self._state
            last = self._last_estimate
            yaw_rate = float(last.omega_body_radps[2]) if last is not None else 0.0
            self._origin = (s.t_ns, s.pose.translation(), s.velocity, s.pose.rotation().yaw(), yaw_rate)
        self._begin_init()

    def _origin_at(self, t_ns: int) -> tuple[np.ndarray, float]:
        # Where a (re-)initialised graph starts: the odom origin, or the last good keyframe
        # before a failure, carried to `t_ns` at constant velocity if that is not too far.
        if self._origin is None:
            return np.zeros(3), 0.0
        t_last, p, v, yaw, yaw_rate = self._origin
        dt_s = (t_ns - t_last) * 1e-9
        if not 0.0 <= dt_s <= self.config.max_keyframe_gap_s:
            return p, yaw
        return p + v * dt_s, yaw + yaw_rate * dt_s
