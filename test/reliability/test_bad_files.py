"""Bad files given to the command line and to the nodes: corrupted, truncated or foreign weights, params
YAML with an unknown key, an out-of-range value or broken syntax, sequences and bags lacking the IMU.

Each must end the program with one line on stderr that names the file and the problem, a non-zero
exit code (2) and no traceback. The weights cases start from copies of the shipped weights.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from gpr_odom.weights import shipped_weights_path as odom_weights
from gpr_saliency.weights import shipped_weights_path as saliency_weights

AREA = "bad files"
REPO = Path(__file__).resolve().parents[2]


def run(*cmd: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *cmd], capture_output=True, text=True, timeout=300, cwd=cwd,
                          stdin=subprocess.DEVNULL)


def check(trials, component: str, case: str, proc: subprocess.CompletedProcess, names: Path | str,  # noqa: ANN001
          problem: str) -> None:
    """Record and assert: exit code 2, one stderr line naming `names` and saying `problem`, no traceback."""
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    ok = (proc.returncode == 2 and len(lines) == 1 and str(names) in lines[0] and problem in lines[0]
          and "Traceback" not in proc.stdout + proc.stderr)
    trials.record(AREA, component, case, tried=1, survived=int(ok))
    assert ok, f"exit {proc.returncode}, stderr:\n{proc.stderr}\nstdout:\n{proc.stdout[-2000:]}"


def copy_weights(src: Path, dst_dir: Path) -> Path:
    """A copy of a weights file and its manifest, under the same name, in `dst_dir`."""
    dst_dir.mkdir(parents=True, exist_ok=True)
    shutil.copy(src, dst_dir / src.name)
    shutil.copy(src.with_suffix(".json"), dst_dir / src.with_suffix(".json").name)
    return dst_dir / src.name


def rehash(path: Path) -> None:
    """Make the manifest's sha256 match the (damaged) file, as a careless re-export would."""
    manifest = path.with_suffix(".json")
    doc = json.loads(manifest.read_text())
    doc["weights_sha256"] = hashlib.sha256(path.read_bytes()).hexdigest()
    manifest.write_text(json.dumps(doc))


def flip_bytes(path: Path) -> None:
    data = bytearray(path.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 64] = bytes(b ^ 0xFF for b in data[mid:mid + 64])
    path.write_bytes(bytes(data))


def truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


#: (case, damage(path) -> the path to pass, the file the message must name, the problem it must state)
WEIGHTS_CASES: dict[str, list[tuple[str, Callable[[Path], None], str, str]]] = {
    "odom": [
        ("bytes flipped in the middle", flip_bytes, "pt", "does not match the manifest"),
        ("truncated to half, manifest re-hashed", lambda p: (truncate(p), rehash(p)), "pt",
         "not a loadable weights file"),
        ("manifest missing", lambda p: p.with_suffix(".json").unlink(), "json", "manifest not found"),
    ],
    "saliency": [
        ("truncated to half", truncate, "pt", "does not match the manifest"),
        ("empty file, manifest re-hashed", lambda p: (p.write_bytes(b""), rehash(p)), "pt",
         "not a loadable weights file"),
        ("manifest not JSON", lambda p: p.with_suffix(".json").write_text("{\"format\": "), "json",
         "manifest is not valid JSON"),
    ],
}
NODES = {"odom": ("gpr_odom", "gpr_odom.ros.node", odom_weights), "saliency": (
    "gpr_saliency", "gpr_saliency.ros.node", saliency_weights)}


@pytest.mark.slow
@pytest.mark.parametrize(("model", "case", "damage", "names", "problem"),
                         [(model, *c) for model, cases in WEIGHTS_CASES.items() for c in cases],
                         ids=[f"{model}: {c[0]}" for model, cases in WEIGHTS_CASES.items() for c in cases])
def test_a_node_given_damaged_weights_stops_with_one_line_naming_the_file(
    tmp_path, trials, model, case, damage, names, problem
):
    name, module, shipped = NODES[model]
    path = copy_weights(shipped(), tmp_path / "w")
    damage(path)
    proc = run("-m", module, "--ros-args", "-p", f"weights:={path}")
    check(trials, f"{name} node", f"weights: {case}", proc, path.with_suffix("." + names), problem)


@pytest.mark.slow
@pytest.mark.parametrize(("model", "other"), [("odom", "saliency"), ("saliency", "odom")])
def test_a_node_given_the_other_networks_weights_says_so_in_one_line(tmp_path, trials, model, other):
    name, module, _ = NODES[model]
    path = copy_weights(NODES[other][2](), tmp_path / "w")
    proc = run("-m", module, "--ros-args", "-p", f"weights:={path}")
    check(trials, f"{name} node", f"weights of {NODES[other][0]}", proc, path.with_suffix(".json"),
          "weights of another model")


@pytest.fixture(scope="module")
def sequence(tmp_path_factory) -> Path:  # noqa: ANN001
    """A generated 8 s nsh_b sequence (CMU-GPR folder)."""
    from gpr_sim import SimConfig, simulate_to

    return simulate_to(tmp_path_factory.mktemp("data"), SimConfig(site="nsh_b", seed=5, duration_s=8.0))


@pytest.mark.slow
def test_evaluate_given_damaged_or_foreign_weights_stops_with_one_line_naming_the_file(tmp_path, trials, sequence):
    odom = copy_weights(odom_weights(), tmp_path / "odom")
    truncate(odom)
    proc = run("-m", "gpr_loc.cli", "evaluate", str(sequence), "--odom-weights", str(odom), "--no-plots",
               "--no-progress", "--jobs", "1", "--modes", "continuous", "--out", str(tmp_path / "out1"))
    check(trials, "gpr-loc evaluate", "--odom-weights truncated to half", proc, odom, "does not match the manifest")
    gates = tmp_path / "gates"
    foreign = copy_weights(odom_weights(), gates)
    foreign.rename(gates / "hvs.pt")
    foreign.with_suffix(".json").rename(gates / "hvs.json")
    proc = run("-m", "gpr_loc.cli", "evaluate", str(sequence), "--saliency-weights-dir", str(gates), "--no-plots",
               "--no-progress", "--jobs", "1", "--modes", "intermittent", "--out", str(tmp_path / "out2"))
    check(trials, "gpr-loc evaluate", "--saliency-weights-dir holding GPR-OdomNet weights", proc, gates / "hvs.json",
          "weights of another model")


# ------------------------------------------------------------------------------------- params files

PARAMS_CASES = [
    ("an unknown key", "gpr_preproc:\n  ros__parameters:\n    windw_traces: 64\n", "unknown parameter(s) windw_traces"),
    ("a value out of range", "gpr_preproc:\n  ros__parameters:\n    window_traces: 1\n", "below the minimum"),
    ("a value of the wrong type", "gpr_preproc:\n  ros__parameters:\n    window_traces: many\n", "expected int"),
    ("broken YAML", "gpr_preproc:\n  ros__parameters:\n    window_traces: [64\n", "not valid YAML"),
]


@pytest.mark.parametrize(("case", "text", "problem"), PARAMS_CASES, ids=[c[0] for c in PARAMS_CASES])
def test_launch_refuses_a_bad_params_file_in_one_line_before_starting_any_node(tmp_path, trials, case, text,
                                                                                problem):
    path = tmp_path / "params.yaml"
    path.write_text(text)
    proc = run("-m", "gpr_loc.cli", "launch", "--params", str(path), "--log-dir", str(tmp_path / "logs"))
    check(trials, "gpr-loc launch", f"params file with {case}", proc, path, problem)
    assert not (tmp_path / "logs").exists() or not any((tmp_path / "logs").iterdir())


def test_launch_refuses_a_params_file_for_an_unknown_node(tmp_path, trials):
    path = tmp_path / "params.yaml"
    path.write_text("gpr_odometry:\n  ros__parameters:\n    gate: true\n")
    proc = run("-m", "gpr_loc.cli", "launch", "--params", str(path), "--log-dir", str(tmp_path / "logs"))
    check(trials, "gpr-loc launch", "params file for an unknown node", proc, path, "unknown node 'gpr_odometry'")


NODE_PARAMS_CASES = [c for c in PARAMS_CASES if c[0] != "a value of the wrong type"]  # the same check as range


@pytest.mark.parametrize(("case", "text", "problem"), NODE_PARAMS_CASES, ids=[c[0] for c in NODE_PARAMS_CASES])
def test_a_node_refuses_a_bad_params_file_in_one_line(tmp_path, trials, case, text, problem):
    path = tmp_path / "params.yaml"
    path.write_text(text)
    proc = run("-m", "gpr_preproc.ros.node", "--ros-args", "--params-file", str(path))
    check(trials, "gpr_preproc node", f"--params-file with {case}", proc, path, problem)


def test_a_node_refuses_a_missing_params_file_in_one_line(tmp_path, trials):
    path = tmp_path / "nowhere.yaml"
    proc = run("-m", "gpr_preproc.ros.node", "--ros-args", "--params-file", str(path))
    check(trials, "gpr_preproc node", "--params-file that does not exist", proc, path, "cannot read")


def test_evaluate_refuses_a_params_file_with_a_value_out_of_range(tmp_path, trials, sequence):
    path = tmp_path / "params.yaml"
    path.write_text("gpr_fusion:\n  ros__parameters:\n    keyframe_imu_samples: 0\n")
    proc = run("-m", "gpr_loc.cli", "evaluate", str(sequence), "--params", str(path), "--no-plots", "--no-progress",
               "--jobs", "1", "--out", str(tmp_path / "out"))
    check(trials, "gpr-loc evaluate", "--params with a value out of range", proc, path, "below the minimum")


# --------------------------------------------------------------------------------- sequences and bags


@pytest.fixture
def no_imu_sequence(tmp_path, sequence) -> Path:  # noqa: ANN001
    seq = Path(shutil.copytree(sequence, tmp_path / "noimu" / sequence.name))
    (seq / "imu_meas.csv").unlink()
    return seq


def test_bag_convert_and_evaluate_refuse_a_sequence_without_imu_data_in_one_line(tmp_path, trials, no_imu_sequence):
    missing = no_imu_sequence / "imu_meas.csv"
    proc = run("-m", "gpr_loc.cli", "bag-convert", str(no_imu_sequence), "-o", str(tmp_path / "bag"), "--no-progress")
    check(trials, "gpr-loc bag-convert", "sequence without imu_meas.csv", proc, missing, "missing file")
    proc = run("-m", "gpr_loc.cli", "evaluate", str(no_imu_sequence), "--no-plots", "--no-progress", "--jobs", "1",
               "--out", str(tmp_path / "out"))
    check(trials, "gpr-loc evaluate", "sequence without imu_meas.csv", proc, missing, "missing file")


def test_bag_convert_refuses_a_truncated_or_empty_imu_file_naming_the_line(tmp_path, trials, sequence):
    seq = Path(shutil.copytree(sequence, tmp_path / "cut" / sequence.name))
    imu = seq / "imu_meas.csv"
    data = imu.read_bytes()
    imu.write_bytes(data[: len(data) // 2])
    n_lines = imu.read_bytes().count(b"\n") + 1
    proc = run("-m", "gpr_loc.cli", "bag-convert", str(seq), "-o", str(tmp_path / "bag1"), "--no-progress")
    check(trials, "gpr-loc bag-convert", "imu_meas.csv cut off in the middle of a row", proc, f"{imu}:{n_lines}:",
          "truncated last line")
    imu.write_bytes(b"")
    proc = run("-m", "gpr_loc.cli", "bag-convert", str(seq), "-o", str(tmp_path / "bag2"), "--no-progress")
    check(trials, "gpr-loc bag-convert", "empty imu_meas.csv", proc, imu, "empty file")


def test_replay_waiting_for_a_topic_the_bag_lacks_stops_with_one_line_naming_the_bag(tmp_path, trials, sequence):
    from rosbags.rosbag2 import Writer

    from bag_convert import messages
    from bag_convert.csv_io import read_sequence
    from bag_convert.typestore import gpr_typestore

    seq = read_sequence(sequence)
    bag = tmp_path / "no_imu_bag"
    store = gpr_typestore()
    with Writer(bag, version=9) as writer:
        for batch in (messages.gpr_batch(seq.gpr), messages.wheel_batch(seq.wheel)):
            conn = writer.add_connection(batch.topic, messages.MSGTYPES[batch.topic], typestore=store)
            for t_ns, data in zip(batch.t_ns.tolist(), batch.data, strict=True):
                writer.write(conn, t_ns, data)
    proc = run("-m", "gpr_loc.cli", "replay", str(bag), "--wait-for", "/gpr/trace", "/imu/data", "--wait-timeout", "5")
    check(trials, "gpr-loc replay", "--wait-for /imu/data, a bag without it", proc, bag, "no /imu/data in the bag")


def test_replay_of_a_folder_that_is_no_bag_stops_with_one_line_naming_it(tmp_path, trials):
    bag = tmp_path / "not_a_bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [garbage\n")
    proc = run("-m", "gpr_loc.cli", "replay", str(bag))
    check(trials, "gpr-loc replay", "a folder with a broken metadata.yaml", proc, bag, "not a readable rosbag2 bag")
