"""The public benchmark definition (``benchmark.yaml`` beside this module) and its rules.

    from gpr_sim.benchmark import load_benchmark
    for seq in load_benchmark().select(split="test", site="nsh_b"):
        cfg = seq.config()          # a SimConfig for gpr_sim.simulate
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from bag_convert.schema import SITES
from gpr_sim.config import SimConfig
from gpr_sim.errors import BenchmarkError

BENCHMARK_PATH = Path(__file__).with_name("benchmark.yaml")
SPLITS = ("train", "val", "test")
"""train: what models learn from; val: what every choice is made on; test: only reported."""
HELD_OUT_SPLITS = ("val", "test")
MIN_TRAIN_S_PER_SITE = 900.0
MIN_TEST_SEQUENCES = 6
"""Per site and held-out split (val, test)."""
MIN_TEST_DURATION_S = 150.0
MIN_TEST_TRAVEL_M = 60.0
"""Travel each validation and test sequence must cover; guaranteed by the trajectory's pace keeper (tested)."""


@dataclass(frozen=True)
class BenchmarkSequence:
    """One benchmark sequence: where, which seed, how long, and in which split."""

    site: str
    seed: int
    duration_s: float
    split: str

    def config(self, **overrides: Any) -> SimConfig:
        """The generator config of this sequence (``overrides`` change sensor figures)."""
        return SimConfig(site=self.site, seed=self.seed, duration_s=self.duration_s, **overrides)


@dataclass(frozen=True)
class Benchmark:
    """All benchmark sequences, in file order."""

    version: int
    sequences: tuple[BenchmarkSequence, ...]

    def select(self, *, split: str | None = None, site: str | None = None) -> list[BenchmarkSequence]:
        """The sequences of one split and/or site (None: all)."""
        return [s for s in self.sequences if split in (None, s.split) and site in (None, s.site)]

    @property
    def sites(self) -> tuple[str, ...]:
        """The sites, in file order."""
        return tuple(dict.fromkeys(s.site for s in self.sequences))


def _seed(where: str, seed: Any) -> int:
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise BenchmarkError(f"{where}: seed must be a non-negative integer, got {seed!r}")
    return seed


def _entries(where: str, raw: Any, site: str, split: str) -> list[BenchmarkSequence]:
    """One entry, ``{seed: N, duration_s: S}``, or a range of seeds, ``{seeds: [FIRST, LAST], duration_s: S}`` (one
    sequence per seed, LAST included)."""
    if not isinstance(raw, dict) or set(raw) not in ({"seed", "duration_s"}, {"seeds", "duration_s"}):
        raise BenchmarkError(f"{where}: expected {{seed: N, duration_s: S}} or {{seeds: [FIRST, LAST], duration_s: S}}"
                             f", got {raw!r}")
    duration = raw["duration_s"]
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or duration <= 0:
        raise BenchmarkError(f"{where}: duration_s must be a positive number, got {duration!r}")
    if "seed" in raw:
        seeds = [_seed(where, raw["seed"])]
    else:
        span = raw["seeds"]
        if not isinstance(span, list) or len(span) != 2:
            raise BenchmarkError(f"{where}: seeds must be [FIRST, LAST], got {span!r}")
        first, last = (_seed(where, s) for s in span)
        if last < first:
            raise BenchmarkError(f"{where}: seeds [{first}, {last}]: LAST is below FIRST")
        seeds = list(range(first, last + 1))
    return [BenchmarkSequence(site, seed, float(duration), split) for seed in seeds]


def parse_benchmark(data: Any, *, source: str = "benchmark") -> Benchmark:
    """Validate a loaded YAML document against the benchmark rules."""
    if not isinstance(data, dict) or data.get("version") != 1 or not isinstance(data.get("sites"), dict):
        raise BenchmarkError(f"{source}: expected 'version: 1' and a 'sites' mapping")
    sequences: list[BenchmarkSequence] = []
    seen: set[tuple[str, int]] = set()
    for site, splits in data["sites"].items():
        if site not in SITES:
            raise BenchmarkError(f"{source}: unknown site {site!r} (known: {', '.join(SITES)})")
        if not isinstance(splits, dict) or set(splits) != set(SPLITS):
            raise BenchmarkError(f"{source}: sites.{site} must have exactly the splits {', '.join(SPLITS)}")
        for split in SPLITS:
            entries = splits[split]
            if not isinstance(entries, list):
                raise BenchmarkError(f"{source}: sites.{site}.{split} must be a list")
            for i, raw in enumerate(entries):
                where = f"{source}: sites.{site}.{split}[{i}]"
                for seq in _entries(where, raw, site, split):
                    if (site, seq.seed) in seen:
                        raise BenchmarkError(f"{where}: seed {seq.seed} is used twice")
                    seen.add((site, seq.seed))
                    sequences.append(seq)
        train_s = sum(s.duration_s for s in sequences if s.site == site and s.split == "train")
        if train_s < MIN_TRAIN_S_PER_SITE:
            need = f"need >= {MIN_TRAIN_S_PER_SITE:.0f} s"
            raise BenchmarkError(f"{source}: sites.{site}.train: {train_s:.0f} s, {need}")
        for split in HELD_OUT_SPLITS:
            held = [s for s in sequences if s.site == site and s.split == split]
            if len(held) < MIN_TEST_SEQUENCES:
                need = f"need >= {MIN_TEST_SEQUENCES}"
                raise BenchmarkError(f"{source}: sites.{site}.{split}: {len(held)} sequences, {need}")
            for s in held:
                if s.duration_s < MIN_TEST_DURATION_S:
                    where = f"{source}: sites.{site}.{split} seed {s.seed}"
                    raise BenchmarkError(f"{where}: {s.duration_s:.0f} s, need >= {MIN_TEST_DURATION_S:.0f} s")
    return Benchmark(1, tuple(sequences))


def load_benchmark(path: str | Path | None = None) -> Benchmark:
    """Load and validate the benchmark file (default: the one shipped with gpr_sim)."""
    path = Path(path) if path is not None else BENCHMARK_PATH
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise BenchmarkError(f"{path}: no such benchmark file") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise BenchmarkError(f"{path}: not valid YAML ({exc})") from None
    return parse_benchmark(data, source=str(path))


def ensure_folders(
    entries: Sequence[BenchmarkSequence], data_dir: Path | str, *, say: Callable[[str], None] | None = print,
) -> list[Path]:
    """The sequence folders of `entries` under `data_dir`, in order, generating each one that is missing (or has
    no truth sidecar); `say` is told of each generation (None: silent).

    A folder's name depends on (site, seed) only: one that holds another duration than its entry's is refused
    (BenchmarkError), never silently used.
    """
    from gpr_sim.sequence import sequence_name, simulate_to
    from gpr_sim.truth import truth_path

    data_dir = Path(data_dir)
    out = []
    for entry in entries:
        cfg = entry.config()
        folder = data_dir / sequence_name(cfg)
        if folder.is_dir() and truth_path(folder).is_file():
            _refuse_stale(folder, entry.duration_s)
        else:
            if say is not None:
                say(f"generating {entry.site} seed {entry.seed} ({entry.duration_s:g} s) into {data_dir}")
            folder = simulate_to(data_dir, cfg, overwrite=folder.exists())
        out.append(folder)
    return out


def _refuse_stale(folder: Path, duration_s: float) -> None:
    import numpy as np

    from gpr_sim.truth import truth_path

    with np.load(truth_path(folder)) as z:
        span_s = float(z["t_ns"][-1] - z["t_ns"][0]) * 1e-9 if z["t_ns"].size else 0.0
    if abs(span_s - duration_s) > 2.0:
        raise BenchmarkError(f"{folder}: holds {span_s:.0f} s, the benchmark asks for {duration_s:g} s "
                             f"(regenerate: gpr-loc simulate --benchmark all --out {folder.parent} --force)")
