"""One synthetic CMU-GPR sequence: simulate every sensor from one trajectory and write it.

`simulate` is pure (config in, tables and truth out); `write_simulation` writes the folder
``<out>/<time_s>-<time_ns>-<site>-cmu-gpr/`` through the project's CSV writer and the truth
sidecar beside it. Every random stream derives from (site, seed), so the same config gives
byte-identical files.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from bag_convert import schema
from bag_convert.csv_io import write_sequence
from bag_convert.tables import CmuGprSequence, GprTable
from gpr_sim.config import SimConfig
from gpr_sim.radar import TracePath, synthesize, time_zero_ns
from gpr_sim.sensors import (
    WheelSim,
    rel_seconds,
    sample_stamps_ns,
    simulate_imu,
    simulate_total_station,
    simulate_wheel,
)
from gpr_sim.sites import WaveSpeedField, site_model
from gpr_sim.subsurface import Subsurface
from gpr_sim.trajectory import Trajectory, make_trajectory
from gpr_sim.truth import Truth, save_truth, truth_path

EPOCH_S = 1_600_000_000


@dataclass(frozen=True, eq=False)
class Simulation:
    """A simulated sequence (what a real recording would hold) and its truth."""

    sequence: CmuGprSequence
    truth: Truth
    subsurface: Subsurface


def start_time_ns(cfg: SimConfig, rng: np.random.Generator) -> int:
    """A plausible recording start (2020-2026) that differs between sites and seeds."""
    key = site_model(cfg.site).key
    seconds = EPOCH_S + key * 7919 + (cfg.seed % 50_000) * 3613
    return seconds * schema.NS_PER_S + int(rng.integers(0, schema.NS_PER_S))


def _spans_ns(spans_s: np.ndarray, start_ns: int) -> np.ndarray:
    return (start_ns + np.rint(np.asarray(spans_s).reshape(-1, 2) * 1e9)).astype(np.int64)


def _streams(cfg: SimConfig) -> list[np.random.Generator]:
    streams = np.random.SeedSequence([site_model(cfg.site).key, cfg.seed, 0x51A]).spawn(8)
    return [np.random.default_rng(s) for s in streams]


def sequence_name(cfg: SimConfig) -> str:
    """The folder name `simulate` gives this config's sequence (without simulating it)."""
    return schema.format_folder_name(start_time_ns(cfg, _streams(cfg)[0]), cfg.site)


def trajectory_for(cfg: SimConfig) -> Trajectory:
    """The trajectory `simulate` uses for this config (cheap: no sensors, no radar)."""
    return make_trajectory(_streams(cfg)[1], cfg)


def wheel_for(cfg: SimConfig) -> WheelSim:
    """The wheel encoder `simulate` gives this config (cheap: no radar). The wheel has its own random stream, so
    two configs that differ only in the wheel's settings give the same data from every other sensor."""
    rng = _streams(cfg)
    start_ns = start_time_ns(cfg, rng[0])
    return _wheel(make_trajectory(rng[1], cfg), start_ns, rng[5], cfg)


def _wheel(traj: Trajectory, start_ns: int, rng: np.random.Generator, cfg: SimConfig) -> WheelSim:
    wheel_ns = sample_stamps_ns(rng, start_ns=start_ns, duration_s=cfg.duration_s, rate_hz=cfg.wheel_rate_hz,
                                jitter_s=2e-4)
    return simulate_wheel(traj, wheel_ns, start_ns, rng, cfg)


def simulate(cfg: SimConfig, *, progress: bool = False) -> Simulation:
    """Simulate one sequence; ``progress`` shows a bar over the stages on stderr."""
    model = site_model(cfg.site)
    rng = _streams(cfg)
    stages = tqdm(total=5, desc=f"simulate {cfg.site} seed {cfg.seed}", unit="stage", disable=not progress)

    start_ns = start_time_ns(cfg, rng[0])
    traj = make_trajectory(rng[1], cfg)
    stages.update()

    gpr_ns = sample_stamps_ns(
        rng[2],
        start_ns=start_ns,
        duration_s=cfg.duration_s,
        rate_hz=cfg.gpr_rate_hz,
        jitter_s=cfg.gpr_jitter_s,
        drop_prob=cfg.gpr_drop_prob,
    )
    t_gpr = rel_seconds(gpr_ns, start_ns)
    at_trace = traj.sample(t_gpr)
    antenna_xy = at_trace.p_world_m[:, :2]
    if any(cfg.gpr_lever_arm_m):  # the traces are taken where the antenna is
        rx, ry = cfg.gpr_lever_arm_m[0], cfg.gpr_lever_arm_m[1]
        c, s = np.cos(at_trace.yaw_rad), np.sin(at_trace.yaw_rad)
        antenna_xy = antenna_xy + np.stack([c * rx - s * ry, s * rx + c * ry], axis=1)
    speed = WaveSpeedField(model)
    v_local = speed(antenna_xy[:, 0], antenna_xy[:, 1])
    subsurface = Subsurface(model, cfg.seed)
    path = TracePath(antenna_xy, at_trace.yaw_rad, v_local, time_zero_ns(rng[3], t_gpr))
    traces = synthesize(path, subsurface, rng[3], t_gpr)
    stages.update()

    imu_ns = sample_stamps_ns(
        rng[4],
        start_ns=start_ns,
        duration_s=cfg.duration_s,
        rate_hz=cfg.imu_rate_hz,
        jitter_s=cfg.imu_jitter_s,
    )
    imu = simulate_imu(traj, imu_ns, start_ns, rng[4], cfg)
    stages.update()
    wheel = _wheel(traj, start_ns, rng[5], cfg)
    stages.update()
    ts_ns = sample_stamps_ns(
        rng[6], start_ns=start_ns, duration_s=cfg.duration_s, rate_hz=cfg.ts_rate_hz, jitter_s=5e-3
    )
    ts = simulate_total_station(traj, ts_ns, start_ns, rng[6], cfg)
    stages.update()
    stages.close()

    sequence = CmuGprSequence(
        name=schema.format_folder_name(start_ns, cfg.site),
        site=cfg.site,
        gpr=GprTable(gpr_ns, traces.counts),
        imu=imu.table,
        wheel=wheel.table,
        total_station=ts.table,
    )
    k = traj.sample(rel_seconds(imu_ns, start_ns))
    yaw = k.yaw_rad
    n = yaw.size
    truth = Truth(
        site=cfg.site,
        seed=cfg.seed,
        t_ns=imu_ns,
        p_world_m=k.p_world_m,
        quat_xyzw=np.stack([np.zeros(n), np.zeros(n), np.sin(yaw / 2), np.cos(yaw / 2)], axis=1),
        v_world_mps=k.v_world_mps,
        v_body_mps=np.stack([k.v_fwd_mps, np.zeros(n), np.zeros(n)], axis=1),
        omega_body_radps=np.stack([np.zeros(n), np.zeros(n), k.yaw_rate_radps], axis=1),
        dist_m=k.dist_m,
        gyro_bias_radps=imu.gyro_bias_radps,
        accel_bias_mps2=imu.accel_bias_mps2,
        trace_t_ns=gpr_ns,
        trace_p_world_m=at_trace.p_world_m,
        trace_dist_m=at_trace.dist_m,
        trace_abs_dist_m=at_trace.abs_dist_m,
        trace_reflector_energy=traces.reflector_energy,
        trace_interface_energy=traces.interface_energy,
        trace_wave_speed_mpns=v_local,
        noise_sigma_counts=model.noise_counts,
        wave_speed_mean_mpns=model.wave_speed_mpns,
        rebar_spacing_m=subsurface.rebar_spacing_m,
        wheel_scale_error=wheel.scale_error,
        wheel_slip_spans_ns=_spans_ns(wheel.slip_spans_s, start_ns),
        ts_dropout_spans_ns=_spans_ns(ts.dropout_spans_s, start_ns),
        prism_lever_body_m=ts.prism_lever_body_m,
        imu_yaw_offset_rad=imu.yaw_offset_rad,
    )
    return Simulation(sequence, truth, subsurface)


def write_simulation(sim: Simulation, out_dir: str | Path, *, overwrite: bool = False) -> Path:
    """Write the sequence folder and its truth sidecar under ``out_dir``; returns the folder."""
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    folder = write_sequence(sim.sequence, out_dir, overwrite=overwrite)
    save_truth(sim.truth, truth_path(folder))
    return folder


def simulate_to(
    out_dir: str | Path, cfg: SimConfig, *, overwrite: bool = False, progress: bool = False
) -> Path:
    """`simulate` then `write_simulation`; returns the sequence folder."""
    return write_simulation(simulate(cfg, progress=progress), out_dir, overwrite=overwrite)
