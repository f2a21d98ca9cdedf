"""The README's reliability table is rendered from the suite's JSON record, not typed."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from gpr_loc.reliability import BEGIN, END, SUITE_COMMAND, ReliabilityError, load_summary, render_table, update_readme

README = Path(__file__).resolve().parents[3] / "README.md"

SUMMARY = {
    "exit_status": 0,
    "trials": [
        {"area": "sensor outages", "component": "gpr_fusion", "case": "/imu/data silent 1 s", "tried": 1,
         "survived": 1, "test": "t1"},
        {"area": "bad messages", "component": "gpr_odom", "case": "NaN | speed", "tried": 3, "survived": 2,
         "test": "t2[a]"},
        {"area": "bad messages", "component": "gpr_odom", "case": "NaN | speed", "tried": 4, "survived": 4,
         "test": "t2[b]"},
    ],
}


def _write(tmp_path: Path, summary: object) -> Path:
    path = tmp_path / "summary.json"
    path.write_text(json.dumps(summary))
    return path


def test_the_table_sums_cases_per_area_and_component_and_lists_every_case_with_repeats_summed(tmp_path):
    table = render_table(load_summary(_write(tmp_path, SUMMARY)))
    summary, cases = table.split("<details>")
    rows = [line for line in summary.splitlines() if line.startswith("| ") and not line.startswith("| area")]
    assert rows == [
        "| bad messages | gpr_odom | 1 | 7 | 6 |",
        "| sensor outages | gpr_fusion | 1 | 1 | 1 |",
        "| **total** | | 2 | **8** | **7** |",
    ]
    rows = [line for line in cases.splitlines() if line.startswith("| ") and not line.startswith("| area")]
    assert rows == [
        "| bad messages | gpr_odom | NaN \\| speed | 7 | 6 |",
        "| sensor outages | gpr_fusion | /imu/data silent 1 s | 1 | 1 |",
    ]
    assert table.startswith(BEGIN) and table.endswith(END)
    assert f"`{SUITE_COMMAND}`" in table and "all tests passed" in table


def test_a_failed_suite_says_so_in_the_table(tmp_path):
    table = render_table(load_summary(_write(tmp_path, {**SUMMARY, "exit_status": 1})))
    assert "pytest exit status 1: some tests failed" in table


def test_rendering_replaces_only_the_marked_block_and_twice_gives_the_same_text():
    text = f"# T\n\n## Reliability\n\n{BEGIN}\nold table\n{END}\n\n## Development\n"
    once = update_readme(text, SUMMARY)
    assert once.startswith("# T\n\n## Reliability\n\n" + BEGIN) and once.endswith(END + "\n\n## Development\n")
    assert "old table" not in once and "| **total** |" in once
    assert update_readme(once, SUMMARY) == once


@pytest.mark.parametrize(("content", "message"), [
    (None, "no such file"),
    ("{not json", "not a readable JSON file"),
    ({"exit_status": 0}, "no 'trials' list"),
    ({"trials": [{"area": "a", "component": "c", "case": "x", "tried": 1}]}, r"trials\[0\] lacks survived"),
    ({"trials": [{"area": "a", "component": "c", "case": "x", "tried": 1, "survived": 2}]}, "survived 2 > tried 1"),
])
def test_a_missing_or_malformed_record_is_one_error_naming_the_file(tmp_path, content, message):
    path = tmp_path / "summary.json"
    if isinstance(content, str):
        path.write_text(content)
    elif content is not None:
        path.write_text(json.dumps(content))
    with pytest.raises(ReliabilityError, match=message) as info:
        load_summary(path)
    assert str(path) in str(info.value)


def test_the_command_rewrites_a_readme_in_place_and_fails_in_one_line_without_markers(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(f"## Reliability\n\n{BEGIN}\n{END}\n")
    json_path = _write(tmp_path, SUMMARY)
    cmd = [sys.executable, "-m", "gpr_loc.reliability", str(readme), "--json", str(json_path)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert "| sensor outages | gpr_fusion | /imu/data silent 1 s | 1 | 1 |" in readme.read_text()
    readme.write_text("no markers here\n")
    failed = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert failed.returncode == 2
    assert len(failed.stderr.strip().splitlines()) == 1 and str(readme) in failed.stderr
    assert readme.read_text() == "no markers here\n"


def test_the_readme_has_the_reliability_block_under_its_heading():
    text = README.read_text()
    assert text.count(BEGIN) == 1 and text.count(END) == 1
    assert text.index("## Reliability") < text.index(BEGIN) < text.index(END)
