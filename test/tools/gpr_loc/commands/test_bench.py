"""`gpr-loc bench`: the README's Speed table rendered from bench.json, the stages through the command, and
bench.json keeping the parts a run did not measure."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gpr_loc import cli
from gpr_loc.commands import bench

README = Path(__file__).resolve().parents[4] / "README.md"


def _run(rate: float, p50: float, p99: float, dropped: int = 0, cpu_fusion: float = 21.0) -> dict:
    return {"rate": rate, "bag_duration_s": 60.0, "mode": "intermittent", "site": "nsh_h", "seed": 901,
            "latency_p50_ms": p50, "latency_p99_ms": p99,
            "delivery": {"/imu/data -> gpr_fusion": {"sent": 12000, "received": 12000 - dropped, "dropped": dropped},
                         "/gpr/trace -> gpr_preproc": {"sent": 1200, "received": 1200, "dropped": 0}},
            "cpu_percent": {"gpr_fusion": cpu_fusion, "gpr_odom": 4.2, "gpr_preproc": 5.4, "gpr_saliency": 2.6}}


DOC = {"targets": {"online_p99_ms": 20.0, "offline_real_time_factor": 20.0},
       "online": [_run(1.0, 3.6, 9.6), _run(5.0, 5.9, 18.3, cpu_fusion=43.0), _run(5.0, 7.3, 18.0, dropped=2),
                  _run(5.0, 6.2, 18.2, cpu_fusion=44.0)]}


def test_the_speed_table_has_a_row_per_rate_with_medians_and_the_spread_of_repeated_rates():
    assert bench.render_speed_table(DOC) == "\n".join([
        bench.SPEED_BEGIN,
        "",
        "Replay of 60 s of nsh_h (seed 901) through the graph in intermittent mode at each rate; medians where a rate",
        "ran more than once; target p99 <= 5 ms at 1x, < 20 ms faster.",
        "",
        "| replay | latency p50 | latency p99 | dropped (every link) | CPU fusion / odom / preproc / saliency |",
        "|---|---:|---:|---:|---|",
        "| 1x | 3.6 ms | 9.6 ms | 0 | 21 / 4 / 5 / 3 % of a core |",
        "| 5x | 6.2 ms (3 runs: 5.9-7.3) | 18.2 ms (3 runs: 18.0-18.3) | 2 | 43 / 4 / 5 / 3 % of a core |",
        "",
        bench.SPEED_END,
    ])


def test_the_speed_table_adds_the_offline_line_and_says_n_a_for_what_a_run_lacks():
    run = _run(2.0, 1.0, 2.0)
    run.update(latency_p50_ms=None, latency_p99_ms=None, delivery={}, cpu_percent={"gpr_fusion": 10.0})
    del run["site"]
    modes = {m: {"real_time_factor": rtf, "wall_s": 540.0 / rtf} for m, rtf in
             (("imu_we", 120.0), ("continuous", 90.0), ("intermittent", 80.0))}
    doc = {"online": [run], "offline": {"data_s": 540.0, "sequences": ["a", "b", "c"], "jobs": 2, "modes": modes}}
    text = bench.render_speed_table(doc)
    lines = text.splitlines()
    assert lines[2].startswith("Replay of 60 s through the graph in intermittent mode")
    assert "| 2x | n/a | n/a | n/a | 10 / - / - / - % of a core |" in lines
    assert ("Offline pipeline per mode, 540 s of data (3 sequences) on 2 worker(s): imu_we 120x, continuous 90x, "
            "intermittent 80x real time (target >= 50x).") in " ".join(text.split())
    assert "whole evaluation" not in text
    doc["offline"]["full_evaluation"] = {"wall_s": 36.0, "real_time_factor": 15.0}
    assert "The whole evaluation (every mode, the ceilings, the model-based reader, the ablation gates): 36.0 s, " \
        "15.0x." in " ".join(bench.render_speed_table(doc).split())


def test_no_online_figures_is_an_error_naming_the_file():
    from gpr_eval.errors import ResultsError

    with pytest.raises(ResultsError, match=r"^results/bench/bench.json: no online figures"):
        bench.render_speed_table({"offline": {}}, source="results/bench/bench.json")


def test_the_readme_block_is_replaced_between_its_markers_and_the_rest_kept(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(f"# title\n\n## Speed\n\nprose\n\n{bench.SPEED_BEGIN}\nold table\n{bench.SPEED_END}\n\nafter\n")
    bench.write_readme(readme, DOC)
    text = readme.read_text()
    assert text == f"# title\n\n## Speed\n\nprose\n\n{bench.render_speed_table(DOC)}\n\nafter\n"


def test_a_readme_without_the_markers_is_refused_before_anything_runs(tmp_path, capsys):
    readme = tmp_path / "README.md"
    readme.write_text("# no block\n")
    rc = cli.main(["bench", "--stage", "fusion", "--out", str(tmp_path / "out"), "--readme", str(readme)])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"gpr-loc bench: error: {readme}: no Speed block (the lines {bench.SPEED_BEGIN!r} ... "
                   f"{bench.SPEED_END!r})"]
    assert not (tmp_path / "out").exists()


def test_the_project_readme_holds_one_generated_speed_block_with_the_rendered_header():
    text = README.read_text()
    assert text.count(bench.SPEED_BEGIN) == 1 and text.count(bench.SPEED_END) == 1
    block = text.split(bench.SPEED_BEGIN)[1].split(bench.SPEED_END)[0]
    header = bench.render_speed_table(DOC).splitlines()[5]
    assert header in block.splitlines()
    assert text.index("## Speed") < text.index(bench.SPEED_BEGIN) < text.index("## The `gpr-loc` command")


def test_a_stage_run_adds_its_figures_and_keeps_the_online_ones_which_the_readme_renders(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "bench.json").write_text(json.dumps(DOC))
    readme = tmp_path / "README.md"
    readme.write_text(f"{bench.SPEED_BEGIN}\n{bench.SPEED_END}\n")
    rc = cli.main(["bench", "--stage", "fusion", "--minutes", "0.1", "--repeats", "1", "--set", "smoother_lag_s=9",
                   "--out", str(out), "--readme", str(readme)])
    assert rc == 0
    printed = capsys.readouterr().out
    assert "== stage fusion" in printed and "use_gpr=True, smoother_lag_s=9" in printed
    doc = json.loads((out / "bench.json").read_text())
    assert doc["online"] == DOC["online"]
    assert doc["stages"]["fusion"]["set"] == ["smoother_lag_s=9"] and doc["stages"]["fusion"]["updates"] > 0
    assert readme.read_text() == bench.render_speed_table(DOC) + "\n"


def test_without_offline_and_online_the_readme_is_rendered_from_the_figures_already_there(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "bench.json").write_text(json.dumps(DOC))
    readme = tmp_path / "README.md"
    readme.write_text(f"x\n{bench.SPEED_BEGIN}\nold\n{bench.SPEED_END}\ny\n")
    assert cli.main(["bench", "--no-offline", "--no-online", "--out", str(out), "--readme", str(readme)]) == 0
    assert readme.read_text() == f"x\n{bench.render_speed_table(DOC)}\ny\n"
    assert f"updated the Speed table in {readme}" in capsys.readouterr().out


def test_a_bad_set_item_or_an_unreadable_bench_json_is_a_one_line_error(tmp_path, capsys):
    rc = cli.main(["bench", "--stage", "preproc", "fusion", "--set", "no_such_field=1", "--out", str(tmp_path)])
    err = capsys.readouterr()
    assert rc == 2 and "== stage" not in err.out  # refused before the first stage ran
    assert err.err.startswith("gpr-loc bench: error: --set: unknown parameter(s) no_such_field for gpr_fusion")
    assert len(err.err.strip().splitlines()) == 1
    (tmp_path / "bench.json").write_text("{not json")
    assert cli.main(["bench", "--no-offline", "--no-online", "--out", str(tmp_path)]) == 2
    assert "bench.json: not a readable bench.json" in capsys.readouterr().err


def test_the_stage_names_of_the_command_are_the_stage_modules():
    from gpr_eval.stages import STAGES

    assert list(bench.STAGE_NAMES) == list(STAGES)


def test_the_help_documents_each_stage_option_with_its_unit_and_default(capsys):
    with pytest.raises(SystemExit):
        cli.main(["bench", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for phrase in ("--stage NAME [NAME ...]", "--minutes MIN fusion: length [min] of the generated cart run "
                   "(default 30)", "--set FIELD=VALUE", "--stage-duration S length [s]", "--repeats N",
                   "--pairs N saliency, odom: B-scan pairs timed per repeat (default 200)", "--readme FILE"):
        assert phrase in text


def test_the_latency_target_is_5_ms_up_to_real_time_and_20_ms_faster_unless_the_file_names_others():
    assert bench.p99_target_ms(1.0) == 5.0 and bench.p99_target_ms(0.5) == 5.0
    assert bench.p99_target_ms(5.0) == bench.p99_target_ms(10.0) == 20.0
    assert bench.p99_target_ms(1.0, {"online_p99_1x_ms": 7.0}) == 7.0
    assert bench.p99_target_ms(5.0, {"online_p99_ms": 30.0}) == 30.0
