"""Whole sequences: deterministic files, the CSV round trip, and a truth sidecar that fits."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bag_convert import schema
from bag_convert.csv_io import read_sequence, write_sequence
from gpr_sim import SimConfig, load_truth, sequence_name, simulate, simulate_to, truth_path
from gpr_sim.errors import TruthError


def all_bytes(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def nsh_b_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return simulate_to(tmp_path_factory.mktemp("sim"), SimConfig(site="nsh_b", seed=11, duration_s=30.0))


def test_the_same_arguments_give_byte_identical_files(tmp_path: Path, nsh_b_folder: Path) -> None:
    again = simulate_to(tmp_path, SimConfig(site="nsh_b", seed=11, duration_s=30.0))
    assert again.name == nsh_b_folder.name
    assert all_bytes(tmp_path) == all_bytes(nsh_b_folder.parent)
    assert truth_path(again).is_file()


def test_another_seed_gives_other_data_and_another_folder(tmp_path: Path, nsh_b_folder: Path) -> None:
    other = simulate_to(tmp_path, SimConfig(site="nsh_b", seed=12, duration_s=30.0))
    assert other.name != nsh_b_folder.name
    assert (other / "gpr_meas.csv").read_bytes() != (nsh_b_folder / "gpr_meas.csv").read_bytes()


def test_generate_read_write_reproduces_the_files(tmp_path: Path, nsh_b_folder: Path) -> None:
    copy = write_sequence(read_sequence(nsh_b_folder), tmp_path)
    for spec in schema.FILES:
        assert (copy / spec.filename).read_bytes() == (nsh_b_folder / spec.filename).read_bytes()


def test_the_folder_is_named_after_start_and_site(nsh_b_folder: Path) -> None:
    name = schema.parse_folder_name(nsh_b_folder.name)
    assert name.site == "nsh_b"
    assert nsh_b_folder.name == sequence_name(SimConfig(site="nsh_b", seed=11, duration_s=30.0))
    seq = read_sequence(nsh_b_folder)
    first = min(int(t.t_ns[0]) for t in seq.tables().values() if len(t))
    last = max(int(t.t_ns[-1]) for t in seq.tables().values() if len(t))
    assert name.start_t_ns <= first and last < name.start_t_ns + 30 * 10**9


def test_the_sensor_rates_are_the_cmu_rigs(nsh_b_folder: Path) -> None:
    seq = read_sequence(nsh_b_folder)
    rates = {k: (len(t) - 1) / ((t.t_ns[-1] - t.t_ns[0]) / 1e9) for k, t in seq.tables().items()}
    assert rates["gpr"] == pytest.approx(20.0, rel=0.02)
    assert rates["imu"] == pytest.approx(200.0, rel=0.01)
    assert rates["wheel"] == pytest.approx(50.0, rel=0.01)
    assert 3.0 < rates["total_station"] <= 5.1


def test_the_truth_sidecar_matches_the_sequence(nsh_b_folder: Path) -> None:
    seq = read_sequence(nsh_b_folder)
    truth = load_truth(nsh_b_folder)
    assert truth.site == "nsh_b" and truth.seed == 11
    np.testing.assert_array_equal(truth.t_ns, seq.imu.t_ns)
    np.testing.assert_array_equal(truth.trace_t_ns, seq.gpr.t_ns)
    m, n = truth.t_ns.size, truth.trace_t_ns.size
    assert truth.p_world_m.shape == (m, 3) and truth.quat_xyzw.shape == (m, 4)
    assert truth.v_world_mps.shape == truth.v_body_mps.shape == (m, 3)
    np.testing.assert_allclose(np.linalg.norm(truth.quat_xyzw, axis=1), 1.0)
    speed = np.linalg.norm(truth.v_world_mps, axis=1)
    np.testing.assert_allclose(np.abs(truth.v_body_mps[:, 0]), speed, atol=1e-12)
    per_trace = ("trace_reflector_energy", "trace_interface_energy", "trace_wave_speed_mpns",
                 "trace_abs_dist_m")
    for name in per_trace:
        assert getattr(truth, name).shape == (n,)
    assert np.all(np.diff(truth.trace_abs_dist_m) >= 0)
    assert abs(truth.trace_wave_speed_mpns.mean() / truth.wave_speed_mean_mpns - 1) < 0.03
    # The total station sees the prism: truth position plus the lever arm, within mm noise.
    ts = seq.total_station
    p = np.stack([np.interp(ts.t_ns, truth.t_ns, truth.p_world_m[:, i]) for i in range(3)], axis=1)
    assert np.max(np.abs(ts.pos_m - p - truth.prism_lever_body_m)) < 0.012


def test_the_sidecar_loads_with_plain_numpy(nsh_b_folder: Path) -> None:
    with np.load(truth_path(nsh_b_folder)) as data:
        assert data["p_world_m"].ndim == 2 and str(data["site"]) == "nsh_b"


def test_a_missing_sidecar_is_a_truth_error(tmp_path: Path) -> None:
    with pytest.raises(TruthError, match="no truth sidecar"):
        load_truth(tmp_path / "1-2-nsh_b-cmu-gpr")


def test_the_simulation_keeps_the_site_material_and_the_seed_layout() -> None:
    a = simulate(SimConfig(site="nsh_h", seed=1, duration_s=5.0))
    b = simulate(SimConfig(site="nsh_h", seed=2, duration_s=5.0))
    assert a.truth.wave_speed_mean_mpns == b.truth.wave_speed_mean_mpns
    assert a.subsurface.tile(0, 0).points.depth_m.size != b.subsurface.tile(0, 0).points.depth_m.size


def test_the_wheel_alone_is_generated_again_and_its_settings_leave_every_other_sensor_alone():
    from gpr_sim import SimConfig
    from gpr_sim.sequence import simulate, wheel_for

    cfg = SimConfig(site="nsh_h", seed=11, duration_s=20.0)
    sim = simulate(cfg)
    wheel = wheel_for(cfg).table
    np.testing.assert_array_equal(wheel.t_ns, sim.sequence.wheel.t_ns)
    np.testing.assert_array_equal(wheel.dist_m, sim.sequence.wheel.dist_m)
    worse = cfg.replace(wheel_scale_error_min=0.06, wheel_scale_error_max=0.06, wheel_slips_per_min=4.0)
    other = simulate(worse)
    np.testing.assert_array_equal(other.sequence.gpr.counts, sim.sequence.gpr.counts)
    np.testing.assert_array_equal(other.sequence.imu.accel_mps2, sim.sequence.imu.accel_mps2)
    np.testing.assert_array_equal(other.sequence.wheel.t_ns, sim.sequence.wheel.t_ns)
    assert not np.array_equal(other.sequence.wheel.dist_m, sim.sequence.wheel.dist_m)
    assert abs(other.truth.wheel_scale_error) == pytest.approx(0.06)
