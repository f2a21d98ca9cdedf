"""Speed of the offline pipeline and of the online graph (`gpr-loc bench`).

Offline, per mode (`mode_benchmark`): the pipeline the graph runs in one mode (read, preprocess, the networks
that mode needs, fusion, the final batch solve, the ATE) over the folders in ``jobs`` worker processes, with
nothing the evaluation adds for its tables (no ceilings, no model-based reader, no ablation gates). The whole
evaluation (`offline_benchmark`): every mode, the ceilings, the model-based reader and the ablations, as `gpr-loc
evaluate` runs them. Real-time factors: data seconds / wall seconds in total, per stage data seconds / the
stage's seconds summed over the sequences (each worker times its own stages).

Online: one bag is replayed through the launched graph (`gpr_graph.online.run_online`) with two
observers beside it:

- the probe node (`gpr_eval.ros.probe`): arrival times of IMU messages and /odometry, hence
  the /odometry latency from the arrival of the IMU message that triggered the keyframe (an
  IMU-count keyframe carries that message's stamp), and the nodes' final /diagnostics
  counters: messages a node received against what its publisher sent (the replayer's counts
  for the bag's topics, the publishing node's counter for the graph's own links);
- a sampler of /proc/<pid>/stat for each node process (pids from the launcher's log): CPU
  seconds over the replay, as a percentage of one core.
"""

from __future__ import annotations

import dataclasses
import json
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gpr_eval.pipeline import ModelPaths, PipelineConfig

#: The graph's topics and which node receives them (the diagnostics key is "received TOPIC").
RECEIVERS = {
    "/gpr/trace": ("gpr_preproc",),
    "/imu/data": ("gpr_fusion",),
    "/wheel/odometry": ("gpr_fusion", "gpr_odom"),
    "/gpr/bscan_pair": ("gpr_saliency", "gpr_odom"),
    "/gpr/saliency": ("gpr_odom",),
    "/gpr/velocity": ("gpr_fusion",),
}
#: Who publishes the graph's own links (the diagnostics key is "published TOPIC").
LINK_PUBLISHERS = {"/gpr/bscan_pair": "gpr_preproc", "/gpr/saliency": "gpr_saliency", "/gpr/velocity": "gpr_odom"}
_STARTED = re.compile(r"started (\S+) \(pid (\d+)")


def mode_job(folder: Path, config: PipelineConfig, paths: ModelPaths, mode: str):  # noqa: ANN201 - SequenceResult
    """One sequence through the pipeline of ``mode`` alone, with only the networks the graph runs in that mode
    (GPR-OdomNet for the GPR modes, the gate for intermittent); a module-level function for the worker processes."""
    from gpr_eval.config import GPR_FUSED_MODES
    from gpr_eval.pipeline import evaluate_prepared, prepare_sequence

    variants = (config.eval.gate_variant,) if mode == "intermittent" else ()
    prepared = prepare_sequence(folder, config, paths, variants=variants, odometry=mode in GPR_FUSED_MODES)
    return evaluate_prepared(prepared, config, modes=(mode,))


def mode_benchmark(
    folders: Sequence[Path], config: PipelineConfig, paths: ModelPaths, *, jobs: int = 2, progress: bool = False
) -> dict[str, dict[str, Any]]:
    """Per mode of `MODES`: `speed_figures` of its pipeline over ``folders`` on ``jobs`` workers (wall time from
    the first worker's start to the last result, so process start-up counts)."""
    from gpr_eval.config import MODES
    from gpr_training.jobs import run_jobs

    lean = config.eval.replace(references=False, model_based_reader=False)
    config = dataclasses.replace(config, eval=lean)
    out: dict[str, dict[str, Any]] = {}
    for mode in MODES:
        t0 = time.perf_counter()
        results = run_jobs(mode_job, [(Path(f), config, paths, mode) for f in folders],
                           names=[Path(f).name for f in folders], jobs=jobs, progress=progress, desc=mode)
        out[mode] = speed_figures(results, time.perf_counter() - t0, jobs)
    return out


def offline_benchmark(
    folders: Sequence[Path], config: PipelineConfig, paths: ModelPaths, *, jobs: int = 2, progress: bool = False
) -> dict[str, Any]:
    """`speed_figures` of the whole evaluation over ``folders``, as `gpr-loc evaluate` runs it."""
    from gpr_eval.batch import evaluate_folders

    t0 = time.perf_counter()
    results = evaluate_folders(folders, config, paths, jobs=jobs, progress=progress)
    return speed_figures(results, time.perf_counter() - t0, jobs)


def speed_figures(results: Sequence[Any], wall_s: float, jobs: int) -> dict[str, Any]:
    """Real-time factors of evaluated sequences (`SequenceResult`) that took ``wall_s`` on ``jobs`` workers: in
    total, per core of worker CPU, per stage (the workers' stage seconds summed), and the modes skipped."""
    from gpr_eval.batch import run_seconds

    data_s, cpu_s, stages = run_seconds(results)
    return {
        "sequences": [r.name for r in results],
        "data_s": data_s,
        "wall_s": wall_s,
        "cpu_s": cpu_s,
        "real_time_factor_per_core": data_s / cpu_s if cpu_s > 0 else None,
        "jobs": jobs,
        "real_time_factor": data_s / wall_s if wall_s > 0 else float("nan"),
        "stage_s": stages,
        "stage_real_time_factor": {k: data_s / v if v > 0 else None for k, v in stages.items()},
        "sequential_s": sum(stages.values()),
        "skipped_modes": sorted({m for r in results for m in r.skipped}),
    }


class CpuSampler(threading.Thread):
    """Samples the CPU seconds of the node processes named in a launcher log, every ``period_s``."""

    def __init__(self, launch_log: Path, *, period_s: float = 0.25) -> None:
        super().__init__(daemon=True)
        self.launch_log, self.period_s = Path(launch_log), period_s
        self.pids: dict[str, int] = {}
        self.samples: dict[str, list[tuple[int, float]]] = {}  # node -> [(monotonic ns, cpu s)]
        self._halt = threading.Event()
        try:
            import os

            self._tick = os.sysconf("SC_CLK_TCK")
        except (ValueError, OSError, AttributeError):
            self._tick = 100

    def stop(self) -> None:
        self._halt.set()
        self.join(timeout=5)

    def run(self) -> None:
        while not self._halt.is_set():
            if self.launch_log.is_file():
                for name, pid in _STARTED.findall(self.launch_log.read_text(errors="replace")):
                    self.pids[name] = int(pid)
            for name, pid in self.pids.items():
                cpu = self._cpu_s(pid)
                if cpu is not None:
                    self.samples.setdefault(name, []).append((time.monotonic_ns(), cpu))
            self._halt.wait(self.period_s)

    def _cpu_s(self, pid: int) -> float | None:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            return None
        return (int(fields[11]) + int(fields[12])) / self._tick  # utime, stime

    def cpu_percent(self, t0_ns: int, t1_ns: int) -> dict[str, float]:
        """Per node: CPU seconds between the samples nearest t0 and t1, over that wall time, in %."""
        out = {}
        for name, rows in self.samples.items():
            t = np.array([r[0] for r in rows])
            c = np.array([r[1] for r in rows])
            inside = (t >= t0_ns) & (t <= t1_ns)
            if inside.sum() >= 2:
                i, j = np.flatnonzero(inside)[[0, -1]]
                out[name] = 100.0 * (c[j] - c[i]) / ((t[j] - t[i]) * 1e-9)
        return out


def latency_ms(probe: dict[str, Any]) -> np.ndarray:
    """Latencies [ms] of every /odometry whose stamp is an IMU stamp the probe saw arrive.

    Rows are (stamp, handled, received): the middleware's reception times (the last column) are
    compared; rows of two columns (an older probe) compare the probe's handling times.
    """
    arrival = {int(row[0]): int(row[-1]) for row in probe["imu"]}
    lat = [(int(row[-1]) - arrival[int(row[0])]) * 1e-6 for row in probe["odometry"] if int(row[0]) in arrival]
    return np.array(lat)


def delivery(probe: dict[str, Any], replay_output: str) -> dict[str, dict[str, int]]:
    """Per topic and receiving node: sent, received and dropped (sent - received)."""
    sent_by_replay = {topic: int(n) for n, topic in re.findall(r"published\s+(\d+)\s+(\S+)", replay_output)}
    diag = {name.split("/")[-1]: values for name, values in probe.get("diagnostics", {}).items()}
    out: dict[str, dict[str, int]] = {}
    for topic, receivers in RECEIVERS.items():
        if topic in LINK_PUBLISHERS:
            sent = diag.get(LINK_PUBLISHERS[topic], {}).get(f"published {topic}")
            sent = int(sent) if sent is not None else None
        else:
            sent = sent_by_replay.get(topic)
        for node in receivers:
            got = diag.get(node, {}).get(f"received {topic}")
            if sent is None or got is None:
                continue
            out[f"{topic} -> {node}"] = {"sent": sent, "received": int(got), "dropped": sent - int(got)}
    return out


def online_benchmark(
    bag: Path, params: Path, work_dir: Path, *, rate: float, duration_s: float
) -> dict[str, Any]:
    """One replay of ``bag`` at ``rate`` through the graph with the probe and the CPU sampler."""
    from gpr_graph.online import run_online

    work_dir = Path(work_dir)
    if work_dir.exists():
        import shutil

        shutil.rmtree(work_dir)
    work_dir.mkdir(parents=True)
    probe_file = work_dir / "probe.json"
    probe_log = open(work_dir / "probe.log", "wb")  # noqa: SIM115 - closed below
    probe_proc = subprocess.Popen([sys.executable, "-m", "gpr_eval.ros.probe", "--out", str(probe_file)],
                                  stdout=probe_log, stderr=subprocess.STDOUT, start_new_session=True)
    sampler = CpuSampler(work_dir / "launch.log")
    sampler.start()
    wall0 = time.monotonic()
    try:
        run = run_online(bag, work_dir, params=params, rate=rate)
    finally:
        sampler.stop()
        if probe_proc.poll() is None:
            probe_proc.send_signal(signal.SIGINT)
        try:
            probe_proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            probe_proc.kill()
            probe_proc.wait()
        probe_log.close()
    wall_s = time.monotonic() - wall0
    probe = json.loads(probe_file.read_text())
    lat = latency_ms(probe)
    imu_t = [int(row[1]) for row in probe["imu"]]
    cpu = sampler.cpu_percent(min(imu_t), max(imu_t)) if imu_t else {}
    return {
        "rate": rate,
        "bag_duration_s": duration_s,
        "wall_s": wall_s,
        "odometry_received": len(probe["odometry"]),
        "latency_matched": int(lat.size),
        "latency_p50_ms": float(np.percentile(lat, 50)) if lat.size else None,
        "latency_p99_ms": float(np.percentile(lat, 99)) if lat.size else None,
        "latency_max_ms": float(lat.max()) if lat.size else None,
        "delivery": delivery(probe, run.replay_output),
        "cpu_percent": cpu,
        "work_dir": str(work_dir),
    }
