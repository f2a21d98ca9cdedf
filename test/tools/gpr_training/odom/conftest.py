"""Generated sequences for the GPR-OdomNet training tests (never stored)."""

from __future__ import annotations

import numpy as np
import pytest

T0_NS = 1_700_000_000 * 10**9


def ricker(t_s: np.ndarray, f_hz: float = 500e6) -> np.ndarray:
    a = (np.pi * f_hz * t_s) ** 2
    return (1.0 - 2.0 * a) * np.exp(-a)


def straight_run_sequence(
    *, duration_s: float = 20.0, speed_mps: float = 0.5, reverse_at_s: float | None = None,
    wheel_scale: float = 1.03, ts_sigma_m: float = 0.0, ts_gap_s: tuple[float, float] | None = None,
    seed: int = 0, site: str = "nsh_h",
):
    """A `CmuGprSequence` of a cart on the x axis at constant speed (optionally reversing), with
    traces of point diffractors, a wheel encoder reading ``wheel_scale`` times the distance and a
    5 Hz total station. Returns (sequence, x_of_t) with x_of_t(t_ns) the true position."""
    from bag_convert.schema import format_folder_name
    from bag_convert.tables import CmuGprSequence, GprTable, ImuTable, TotalStationTable, WheelTable

    rng = np.random.default_rng(seed)

    def x_of_t(t_ns: np.ndarray) -> np.ndarray:
        t = (np.asarray(t_ns) - T0_NS) * 1e-9
        if reverse_at_s is None:
            return speed_mps * t
        return np.where(t < reverse_at_s, speed_mps * t, speed_mps * (2 * reverse_at_s - t))

    t_gpr = T0_NS + np.arange(int(duration_s * 20)) * 50_000_000
    x = x_of_t(t_gpr)
    t_smp = np.arange(201) * 0.2e-9
    traces = np.repeat(3000.0 * ricker(t_smp - 2e-9)[None], t_gpr.size, axis=0)
    for x0 in rng.uniform(x.min() - 0.5, x.max() + 0.5, int(3 * (x.max() - x.min() + 1))):
        depth = rng.uniform(0.2, 1.2)
        two_way = 2.0 * np.sqrt(depth**2 + (x - x0) ** 2) / 0.1 * 1e-9
        amp = 800.0 * np.exp(-((x - x0) ** 2) / 0.3)
        traces += amp[:, None] * ricker(t_smp[None] - 2e-9 - two_way[:, None])
    traces += rng.normal(0, 20.0, traces.shape)
    t_imu = T0_NS + np.arange(int(duration_s * 200)) * 5_000_000
    t_we = T0_NS + np.arange(int(duration_s * 50)) * 20_000_000
    t_ts = T0_NS + 3 + np.arange(int(duration_s * 5)) * 200_000_000
    if ts_gap_s is not None:
        rel = (t_ts - T0_NS) * 1e-9
        t_ts = t_ts[(rel < ts_gap_s[0]) | (rel > ts_gap_s[1])]
    pos = np.stack([x_of_t(t_ts), np.zeros(t_ts.size), np.ones(t_ts.size)], axis=1)
    pos += rng.normal(0.0, ts_sigma_m, pos.shape)
    zeros = np.zeros((t_imu.size, 3))
    seq = CmuGprSequence(
        name=format_folder_name(int(t_gpr[0]), site),
        site=site,
        gpr=GprTable(t_ns=t_gpr, counts=np.clip(np.round(traces), -32768, 32767).astype(np.int16)),
        imu=ImuTable(t_ns=t_imu, accel_mps2=zeros + [0, 0, 9.81], gyro_radps=zeros,
                     orient_wxyz=np.tile([1.0, 0, 0, 0], (t_imu.size, 1))),
        wheel=WheelTable(t_ns=t_we, dist_m=wheel_scale * x_of_t(t_we)),
        total_station=TotalStationTable(t_ns=t_ts, pos_m=pos),
    )
    return seq, x_of_t


@pytest.fixture
def make_run():
    """The `straight_run_sequence` factory."""
    return straight_run_sequence
