"""The public benchmark definition: it loads, keeps its rules, and refuses broken files."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from gpr_sim.benchmark import (
    BENCHMARK_PATH,
    MIN_TEST_TRAVEL_M,
    BenchmarkSequence,
    ensure_folders,
    load_benchmark,
    parse_benchmark,
)
from gpr_sim.errors import BenchmarkError
from gpr_sim.sequence import trajectory_for


def test_the_shipped_benchmark_meets_its_rules() -> None:
    bench = load_benchmark()
    assert bench.sites == ("gates_g", "nsh_b", "nsh_h")
    for site in bench.sites:
        assert sum(s.duration_s for s in bench.select(split="train", site=site)) >= 900.0
        for split in ("val", "test"):
            held_out = bench.select(split=split, site=site)
            assert len(held_out) >= 6 and all(s.duration_s >= 150.0 for s in held_out)
        seeds = [s.seed for s in bench.select(site=site)]
        assert len(seeds) == len(set(seeds))


def test_every_validation_and_test_sequence_travels_at_least_60_m() -> None:
    for seq in load_benchmark().select(split="test") + load_benchmark().select(split="val"):
        assert trajectory_for(seq.config()).travelled_m >= MIN_TEST_TRAVEL_M, seq


def test_the_whole_benchmark_stays_small_enough_to_generate_quickly() -> None:
    total_s = sum(s.duration_s for s in load_benchmark().sequences)
    assert total_s <= 25000.0  # a few minutes to generate on one core


def test_a_benchmark_sequence_gives_its_generator_config() -> None:
    seq = load_benchmark().select(split="test", site="nsh_b")[0]
    cfg = seq.config()
    assert (cfg.site, cfg.seed, cfg.duration_s) == ("nsh_b", seq.seed, seq.duration_s)


def _doc() -> dict:
    return yaml.safe_load(BENCHMARK_PATH.read_text())


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d["sites"]["nsh_b"].update(train=[{"seed": 101, "duration_s": 80}]),
         "sites.nsh_b.train: 80 s, need >= 900 s"),
        (lambda d: d["sites"]["gates_g"]["test"].pop(), "sites.gates_g.test: 5 sequences"),
        (lambda d: d["sites"]["nsh_b"]["val"].pop(), "sites.nsh_b.val: 5 sequences"),
        (lambda d: d["sites"]["nsh_b"]["val"][0].update(seed=901), "seed 901 is used twice"),
        (lambda d: d["sites"]["nsh_h"].pop("val"), "must have exactly the splits train, val, test"),
        (lambda d: d["sites"]["nsh_h"]["test"][1].update(duration_s=100), "sites.nsh_h.test seed 902: 100 s"),
        (lambda d: d["sites"]["nsh_h"]["test"][0].update(seed=101), "seed 101 is used twice"),
        (lambda d: d["sites"].update(moon=d["sites"]["nsh_b"]), "unknown site 'moon'"),
        (lambda d: d["sites"]["nsh_b"]["train"][0].update(seeds=[-1, 3]), "sites.nsh_b.train[0]: seed must be"),
        (lambda d: d.update(version=2), "version: 1"),
        (lambda d: d["sites"]["nsh_b"]["train"].append({"seeds": [899, 901], "duration_s": 80}),
         "seed 901 is used twice"),
        (lambda d: d["sites"]["nsh_b"]["train"].append({"seeds": [300, 299], "duration_s": 80}), "LAST is below FIRST"),
        (lambda d: d["sites"]["nsh_b"]["train"].append({"seeds": [300], "duration_s": 80}), "seeds must be"),
        (lambda d: d["sites"]["nsh_b"]["train"].append({"seeds": [300, 301], "seed": 3, "duration_s": 80}),
         "expected {seed: N"),
    ],
)
def test_a_broken_benchmark_is_refused_with_the_place_named(change, message: str) -> None:
    doc = _doc()
    change(doc)
    with pytest.raises(BenchmarkError, match=message.replace("[", r"\[").replace("]", r"\]")):
        parse_benchmark(doc, source="bench.yaml")


def test_a_range_of_seeds_is_one_sequence_per_seed_its_last_included() -> None:
    doc = _doc()
    doc["sites"]["nsh_b"]["train"] = [{"seeds": [500, 519], "duration_s": 50}]
    train = parse_benchmark(doc).select(split="train", site="nsh_b")
    assert [s.seed for s in train] == list(range(500, 520))
    assert all(s.duration_s == 50.0 and s.split == "train" for s in train)


def test_a_missing_or_unparsable_file_is_a_benchmark_error(tmp_path: Path) -> None:
    with pytest.raises(BenchmarkError, match="no such benchmark file"):
        load_benchmark(tmp_path / "none.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("sites: [\n")
    with pytest.raises(BenchmarkError, match="not valid YAML"):
        load_benchmark(bad)


def test_ensure_folders_generates_what_is_missing_reuses_what_is_there_and_refuses_another_duration(tmp_path):
    entries = [BenchmarkSequence("nsh_b", 7, 4.0, "train"), BenchmarkSequence("gates_g", 7, 4.0, "train")]
    said: list[str] = []
    first = ensure_folders(entries, tmp_path, say=said.append)
    assert [f.parent for f in first] == [tmp_path, tmp_path] and all(f.is_dir() for f in first)
    assert len(said) == 2 and "generating nsh_b seed 7 (4 s)" in said[0]
    stamp = first[0].stat().st_mtime_ns
    assert ensure_folders(entries, tmp_path, say=said.append) == first and len(said) == 2
    assert first[0].stat().st_mtime_ns == stamp
    with pytest.raises(BenchmarkError, match=r"holds 4 s, the benchmark asks for 60 s"):
        ensure_folders([BenchmarkSequence("nsh_b", 7, 60.0, "train")], tmp_path)
