"""IMU preintegration over one keyframe interval, with a zero-order hold and a gap model.

Each sample is held from its stamp until the next sample (or the keyframe stamp), at most
`max_hold_ns`. An interval where a hold would be longer (including an interval with no IMU at
all) is an *IMU gap*: the part beyond the hold is filled with a constant-velocity measurement
(zero bias-corrected rate; specific force equal to gravity's reaction in the current body
frame, plus the accel bias), and the whole interval is integrated with noise densities
inflated by `imu_gap_noise_scale`, so the graph trusts it little and leans on the wheel factor.
"""

from __future__ import annotations

import gtsam
import numpy as np

from gpr_fusion.config import FusionConfig


def preintegration_params(
    config: FusionConfig, *, noise_scale: float = 1.0
) -> gtsam.PreintegrationCombinedParams:
    """CombinedImuFactor parameters for a z-up odom frame, with the noise densities times `noise_scale`."""
    params = gtsam.PreintegrationCombinedParams.MakeSharedU(config.gravity_mps2)
    I3 = np.eye(3)
    params.setGyroscopeCovariance((noise_scale * config.imu_gyro_noise_density) ** 2 * I3)
    params.setAccelerometerCovariance((noise_scale * config.imu_accel_noise_density) ** 2 * I3)
    params.setIntegrationCovariance(config.imu_integration_sigma**2 * I3)
    params.setBiasOmegaCovariance(config.imu_gyro_bias_random_walk**2 * I3)
    params.setBiasAccCovariance(config.imu_accel_bias_random_walk**2 * I3)
    return params


class ImuInterval:
    """IMU samples between the keyframe at `t_start_ns` and the next one.

    `held` is the sample (accel (3,), gyro (3,)) in force at `t_start_ns` (the last sample of
    the previous interval). Samples are integrated as they come (for the IMU-rate prediction);
    a gap makes `close` rebuild the preintegration with the gap model.
    """

    def __init__(
        self,
        params: gtsam.PreintegrationCombinedParams,
        gap_params: gtsam.PreintegrationCombinedParams,
        bias: gtsam.imuBias.ConstantBias,
        t_start_ns: int,
        held: tuple[np.ndarray, np.ndarray] | None,
        *,
        max_hold_ns: int,
        gravity_mps2: float,
    ) -> None:
        self._params = params
        self._gap_params = gap_params
        self._bias = bias
        self.t_start_ns = int(t_start_ns)
        self._max_hold_ns = int(max_hold_ns)
        self._gravity = float(gravity_mps2)
        self._held = held
        self._held_at_start = held
        self._held_since_ns = self.t_start_ns
        self._samples: list[tuple[int, np.ndarray, np.ndarray]] = []
        self._gap = False
        self.pim = gtsam.PreintegratedCombinedMeasurements(params, bias)

    @property
    def last_sample_ns(self) -> int:
        """Stamp of the newest sample, or the interval start when there is none yet."""
        return self._samples[-1][0] if self._samples else self.t_start_ns

    @property
    def n_samples(self) -> int:
        """IMU samples received in this interval."""
        return len(self._samples)

    @property
    def gap(self) -> bool:
        """Whether the interval so far is an IMU gap (`close` rebuilds it with the gap model)."""
        return self._gap

    @property
    def held(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The sample in force now (carried into the next interval)."""
        return self._held

    def add(self, t_ns: int, accel_mps2: np.ndarray, gyro_radps: np.ndarray) -> None:
        """Integrate the held sample up to `t_ns` (> last stamp), then hold this one."""
        dt_ns = t_ns - self._held_since_ns
        if self._held is not None:
            self.pim.integrateMeasurement(self._held[0], self._held[1], dt_ns * 1e-9)
        if dt_ns > self._max_hold_ns or self._held is None:
            self._gap = True
        self._samples.append((int(t_ns), accel_mps2, gyro_radps))
        self._held = (accel_mps2, gyro_radps)
        self._held_since_ns = int(t_ns)

    def mean_gyro_radps(self) -> np.ndarray:
        """(3,) mean raw gyro over the interval's samples (the held sample when there are none)."""
        if self._samples:
            return np.mean([s[2] for s in self._samples], axis=0)
        return np.array(self._held[1]) if self._held is not None else np.zeros(3)

    def close(
        self, t_end_ns: int, R_odom_start: gtsam.Rot3
    ) -> tuple[gtsam.PreintegratedCombinedMeasurements, bool]:
        """The preintegration over [t_start, t_end] and whether it is an IMU gap.

        `R_odom_start` is the orientation estimate at `t_start` (used only by the gap model).
        """
        if t_end_ns - self._held_since_ns > self._max_hold_ns or self._held is None:
            self._gap = True
        if not self._gap:
            if t_end_ns > self._held_since_ns:
                dt_s = (t_end_ns - self._held_since_ns) * 1e-9
                self.pim.integrateMeasurement(self._held[0], self._held[1], dt_s)
            return self.pim, False
        return self._rebuild_with_gaps(t_end_ns, R_odom_start), True

    def _rebuild_with_gaps(
        self, t_end_ns: int, R_odom_start: gtsam.Rot3
    ) -> gtsam.PreintegratedCombinedMeasurements:
        pim = gtsam.PreintegratedCombinedMeasurements(self._gap_params, self._bias)
        segments: list[tuple[int, int, tuple[np.ndarray, np.ndarray] | None]] = []
        t_prev, held = self.t_start_ns, self._held_at_start
        for t_ns, accel, gyro in self._samples:
            segments.append((t_prev, t_ns, held))
            t_prev, held = t_ns, (accel, gyro)
        segments.append((t_prev, t_end_ns, held))
        g_odom = np.array([0.0, 0.0, self._gravity])
        for t_a, t_b, sample in segments:
            span_ns = t_b - t_a
            if span_ns <= 0:
                continue
            hold_ns = min(span_ns, self._max_hold_ns) if sample is not None else 0
            if hold_ns > 0:
                pim.integrateMeasurement(sample[0], sample[1], hold_ns * 1e-9)
            fill_ns = span_ns - hold_ns
            if fill_ns > 0:
                R_odom_body = R_odom_start.compose(pim.deltaRij()).matrix()
                accel_cv = R_odom_body.T @ g_odom + self._bias.accelerometer()
                pim.integrateMeasurement(accel_cv, self._bias.gyroscope(), fill_ns * 1e-9)
        return pim
