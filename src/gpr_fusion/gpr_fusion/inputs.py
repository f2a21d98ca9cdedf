"""Input validation: value checks per measurement and a stamp gate per stream.

A check returns None for a good measurement or the reason it is rejected ("nonfinite",
"range", "variance", "window"); the estimator counts `<stream>_rejected_<reason>`.
"""

from __future__ import annotations

import math

import numpy as np

from gpr_common import stamps
from gpr_fusion.config import FusionConfig
from gpr_fusion.errors import FusionInputError

#: The counter suffix of each `gpr_common.stamps.StampOrder` verdict that rejects a sample.
STAMP_REJECTIONS = {stamps.DUPLICATE: "duplicate", stamps.BACKWARDS: "backwards"}


def as_stamp(value: object, name: str) -> int:
    """An int-ns stamp from an int (numpy ints included); anything else is a `FusionInputError`."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise FusionInputError(f"gpr_fusion: {name} must be an int stamp in ns, got {type(value).__name__}")
    return int(value)


def as_vec3(value: object, name: str) -> np.ndarray:
    """A (3,) float array; another shape is a `FusionInputError`."""
    out = np.asarray(value, dtype=float)
    if out.shape != (3,):
        raise FusionInputError(f"gpr_fusion: {name} must have shape (3,), got {out.shape}")
    return out


def check_imu(accel_mps2: np.ndarray, gyro_radps: np.ndarray, config: FusionConfig) -> str | None:
    """Reject non-finite or out-of-range IMU readings (both (3,))."""
    accel, gyro = accel_mps2.tolist(), gyro_radps.tolist()  # plain floats: this runs at 200 Hz
    if not all(map(math.isfinite, accel + gyro)):
        return "nonfinite"
    if max(map(abs, accel)) > config.imu_max_accel_mps2 or max(map(abs, gyro)) > config.imu_max_gyro_radps:
        return "range"
    return None


def check_wheel(v_fwd_mps: float, variance_m2ps2: float, config: FusionConfig) -> str | None:
    """Reject a non-finite speed, a variance <= 0 (ROS's -1 = unknown) or absurd, a speed out of range."""
    if not (math.isfinite(v_fwd_mps) and math.isfinite(variance_m2ps2)):
        return "nonfinite"
    if not 0.0 < variance_m2ps2 <= config.wheel_max_variance:
        return "variance"
    if abs(v_fwd_mps) > config.wheel_max_speed_mps:
        return "range"
    return None


def check_gpr(
    t_start_ns: int, t_end_ns: int, v_fwd_mps: float, variance_m2ps2: float, config: FusionConfig
) -> str | None:
    """Reject a non-finite or out-of-range GPR speed, a bad variance, or a reversed/overlong window.

    A zero-length window (t_start == t_end) is a speed stamped at one instant (a message that
    carries only its midpoint stamp).
    """
    if not (math.isfinite(v_fwd_mps) and math.isfinite(variance_m2ps2)):
        return "nonfinite"
    if not 0.0 < variance_m2ps2 <= config.gpr_max_variance:
        return "variance"
    if abs(v_fwd_mps) > config.gpr_max_speed_mps:
        return "range"
    if not 0 <= t_end_ns - t_start_ns <= config.gpr_max_window_s * 1e9:
        return "window"
    return None


#: Every counter the estimator keeps (the node publishes them on /diagnostics):
#: `<stream>_accepted` / `_rejected_<reason>` per input; `imu_late`, `wheel_late`: stamped at or
#: before the last keyframe (after a timer keyframe, or arriving after their keyframe was made);
#: `wheel_slipping`: accepted wheel readings left out as a slip (`slips`); `wheel_retracted`: readings of a
#: slip's onset taken back out of the graph after it (`retraction`);
#: `gpr_used` (a factor), `gpr_too_late` (its keyframes already marginalised), `gpr_dropped`
#: (while initialising, over `gpr_max_pending`, or pending at a reset), `gpr_disabled`
#: (`use_gpr` false); keyframes made, by the timer, over an IMU gap; graph resets.
COUNTER_NAMES: tuple[str, ...] = (
    *(
        f"{stream}_{what}"
        for stream, reasons in (
            ("imu", ("nonfinite", "range")),
            ("wheel", ("nonfinite", "variance", "range")),
            ("gpr", ("nonfinite", "variance", "range", "window")),
        )
        for what in (
            "accepted", *(f"rejected_{r}" for r in reasons), "rejected_duplicate", "rejected_backwards"
        )
    ),
    "imu_late",
    "wheel_late",
    "wheel_slipping",
    "wheel_retracted",
    "gpr_used",
    "gpr_too_late",
    "gpr_dropped",
    "gpr_disabled",
    "keyframes",
    "keyframes_timer",
    "keyframes_imu_gap",
    "stationary_updates",
    "stationary_skipped_rate",
    "resets",
)
