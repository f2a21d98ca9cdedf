"""results.json holds what the issue lists; the tables are computed and laid out as the paper's."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gpr_eval.config import MODES, REFERENCE_MODES
from gpr_eval.errors import ResultsError
from gpr_eval.pairs import PairTable
from gpr_eval.report import (
    PAPER_TABLE_TWO,
    above_imu_we_line,
    bias_table,
    build_results,
    difference_sentence,
    gain_captured,
    gain_line,
    intervals,
    load_results,
    ordering,
    reader_summary_lines,
    reading_slope,
    render_markdown,
    steps_line,
    weighted_table,
    wheel_scale_line,
    wheel_scale_table,
    write_results,
)


def entry(name: str, site: str, length: float, ate: dict[str, float | None]) -> dict:
    return {"name": name, "site": site, "length_m": length, "ate_m": ate, "ate_causal_m": ate}


def test_weighted_ate_per_site_and_overall_is_eq_7_by_hand():
    entries = [
        entry("a", "nsh_b", 100.0, {"imu_we": 1.0, "continuous": 0.5, "intermittent": 0.4}),
        entry("b", "nsh_b", 300.0, {"imu_we": 2.0, "continuous": 0.9, "intermittent": 0.8}),
        entry("c", "gates_g", 50.0, {"imu_we": 0.6, "continuous": 0.3, "intermittent": None}),
    ]
    table = weighted_table(entries)
    assert list(table) == ["gates_g", "nsh_b", "overall"]
    assert table["nsh_b"]["imu_we"] == pytest.approx((100 * 1.0 + 300 * 2.0) / 400)
    assert table["overall"]["continuous"] == pytest.approx((100 * 0.5 + 300 * 0.9 + 50 * 0.3) / 450)
    assert table["gates_g"]["intermittent"] is None and table["overall"]["intermittent"] is None
    assert table["nsh_b"]["intermittent"] == pytest.approx((100 * 0.4 + 300 * 0.8) / 400)


def test_ordering_says_where_intermittent_below_continuous_below_imu_we_holds():
    got = ordering({"x": {"imu_we": 1.0, "continuous": 0.5, "intermittent": 0.4},
                    "y": {"imu_we": 1.0, "continuous": 0.5, "intermittent": 0.6},
                    "z": {"imu_we": 1.0, "continuous": None, "intermittent": 0.6}})
    assert got["x"]["holds"] is True
    assert got["y"] == {"intermittent_below_continuous": False, "continuous_below_imu_we": True, "holds": False}
    assert got["z"]["holds"] is None


def test_a_difference_below_the_tables_resolution_is_a_tie_not_an_ordering():
    got = ordering({"x": {"imu_we": 0.4480, "continuous": 0.4476, "intermittent": 0.4472},
                    "y": {"imu_we": 0.4480, "continuous": 0.4465, "intermittent": 0.4450}})
    assert got["x"] == {"intermittent_below_continuous": False, "continuous_below_imu_we": False, "holds": False}
    assert got["y"]["holds"] is True


def test_gain_captured_is_the_share_of_the_way_from_imu_we_down_to_exact_gpr():
    weighted = {"a": {"imu_we": 0.5, "continuous": 0.45, "intermittent": 0.55, "oracle_gpr": 0.3},
                "b": {"imu_we": 0.5, "continuous": 0.45, "intermittent": 0.4, "oracle_gpr": 0.5},
                "overall": {"imu_we": 0.5, "continuous": None, "intermittent": 0.4, "oracle_gpr": 0.3,
                            "imu_we_exact_wheel": 0.28}}
    got = gain_captured(weighted)
    assert got["a"] == {"continuous": pytest.approx(0.25), "intermittent": pytest.approx(-0.25), "oracle_gpr": 1.0}
    assert got["b"] == {"continuous": None, "intermittent": None, "oracle_gpr": None}  # nothing to gain there
    assert got["overall"]["continuous"] is None and got["overall"]["intermittent"] == pytest.approx(0.5)
    line = gain_line({"gain_captured": got, "weighted_ate_m": weighted})
    assert "a 25 % / -25 %" in line and "overall n/a / 50 %" in line and "0.280 m" in line
    assert gain_line({"gain_captured": {}, "weighted_ate_m": {"overall": {"imu_we": 0.5}}}) == ""


@pytest.fixture(scope="module")
def doc(evaluated) -> dict:
    return build_results([evaluated], config={"gpr_eval": {"gate_variant": "hvs"}}, data={"source": "test"},
                         timing={"wall_s": 1.0})


@pytest.mark.slow
def test_results_hold_the_keys_the_issue_lists(doc: dict):
    seq = doc["sequences"][0]
    assert {"name", "site", "length_m", "ate_m", "ate_causal_m"} <= set(seq)
    assert set(seq["ate_m"]) == set(seq["ate_causal_m"]) == set(MODES + REFERENCE_MODES)
    assert all(isinstance(seq["ate_m"][m], float) for m in MODES)
    assert all(seq["ate_m"][m] is None for m in REFERENCE_MODES)  # `evaluated` ran the three modes only
    for mode in MODES:
        assert set(seq["lateral_steps"][mode]) == {"final", "published"}
        assert set(seq["lateral_steps"][mode]["final"]) == {"max_lateral_step_m", "steps_over_10cm"}
        assert seq["batch"][mode]["failure"] == "" and seq["batch"][mode]["iterations"] >= 1
    assert doc["gpr_nees"]["overall"]["continuous"]["n"] > 0 and doc["gpr_nees"]["overall"]["continuous"]["mean"] > 0
    assert seq["wheel_scale_true"] is not None and set(seq["wheel_scale"]) == set(MODES)
    assert set(doc["wheel_scale_error_pct"]["overall"]) == {"as_read", *MODES}
    site = seq["site"]
    for key in ("weighted_ate_m", "displacement_rmse_cm", "odometry_bias_pct", "odometry_reading", "gpr_nees"):
        assert set(doc[key]) == {site, "overall"}
    assert set(doc["weighted_ate_m"]["overall"]) == set(MODES + REFERENCE_MODES)
    assert doc["reference_modes"] == [] and doc["gain_captured"]["overall"]["continuous"] is None
    for row in doc["displacement_rmse_cm"].values():
        assert set(row) == {"odomnet", "odomnet_paper", "hvs", "hv", "hs", "vs", "model_based", "model_based_read",
                            "wheel_encoder"}
        assert row["odomnet_paper"] == row["odomnet"]  # the shipped reader has the paper's architecture
        assert all({"rmse_cm", "kept_fraction"} <= set(cell) for cell in row.values())
        assert row["odomnet"]["kept_fraction"] == 1.0 and 0.0 < row["hvs"]["kept_fraction"] < 1.0
    for row in doc["odometry_bias_pct"].values():
        assert set(row) == {"gpr", "gpr_signed", "gpr_signed_se", "wheel_encoder_salient_pairs", "gpr_all_pairs",
                            "wheel_encoder"}
        assert row["wheel_encoder"] >= 0.0
    # one sequence: the weighted ATE is its ATE
    assert doc["weighted_ate_m"]["overall"]["imu_we"] == seq["ate_m"]["imu_we"]


@pytest.mark.slow
def test_table_one_rmse_is_the_rmse_of_the_signed_displacements(doc: dict, evaluated):
    p = evaluated.pairs
    err = (p.signed_m - p.true_m)[p.valid]
    assert doc["displacement_rmse_cm"]["overall"]["odomnet"]["rmse_cm"] == pytest.approx(
        100 * np.sqrt(np.mean(err**2)), rel=1e-5)
    kept = p.salient["hvs"][p.valid]
    assert doc["displacement_rmse_cm"]["overall"]["hvs"]["kept_fraction"] == pytest.approx(kept.mean(), abs=1e-4)


@pytest.mark.slow
def test_the_bias_table_compares_gpr_and_the_encoder_on_the_same_salient_pairs(doc: dict, evaluated):
    p = evaluated.pairs
    kept = p.valid & p.salient["hvs"]

    def bias_pct(est: np.ndarray) -> float:  # one sequence: sum of est along the true direction / sum |true| - 1
        true = p.true_m[kept]
        return 100 * ((np.sign(true) * est[kept]).sum() / np.abs(true).sum() - 1)

    row = doc["odometry_bias_pct"]["overall"]
    assert row["gpr"] == pytest.approx(abs(bias_pct(p.signed_m)), abs=1e-3)
    assert row["gpr_signed"] == pytest.approx(bias_pct(p.signed_m), abs=1e-3) and row["gpr_signed_se"] is None
    assert row["wheel_encoder_salient_pairs"] == pytest.approx(abs(bias_pct(p.wheel_m)), abs=1e-3)
    assert row["wheel_encoder_salient_pairs"] != row["wheel_encoder"]


@pytest.mark.slow
def test_results_round_trip_through_json_and_the_markdown_shows_both_tables(doc: dict, tmp_path):
    json_path, md_path = write_results(doc, tmp_path)
    assert load_results(json_path) == json.loads(json.dumps(doc))
    text = md_path.read_text()
    assert "## Table I" in text and "## Table II" in text
    assert "not the real CMU-GPR data set" in text
    assert f"{PAPER_TABLE_TWO['intermittent']['overall']:.3f}" in text  # the paper's number beside ours
    assert f"{doc['weighted_ate_m']['overall']['imu_we']:.3f}" in text


def test_the_reading_slope_is_the_least_squares_slope_of_the_estimate_on_the_truth():
    true = np.array([0.1, 0.2, 0.3])
    assert reading_slope(0.5 * true + 0.1, true) == pytest.approx(0.5)
    assert reading_slope(-true, true) == pytest.approx(1.0)  # of the unsigned distances
    assert reading_slope(np.full(3, 0.2), true) == pytest.approx(0.0)  # a reader of its prior follows nothing
    assert reading_slope(np.array([0.1, 0.1, 0.4]), true) == pytest.approx(1.5)  # by hand: 0.03 / 0.02
    assert reading_slope(np.zeros(1), np.ones(1)) is None


@pytest.mark.slow
def test_the_reading_diagnostics_are_computed_from_the_pairs_by_their_definition(doc: dict, evaluated):
    p = evaluated.pairs
    true = np.abs(p.true_m)
    moving, standing = p.valid & (true >= 0.05), p.valid & (true < 0.01)
    kept = moving & p.salient["hvs"]
    row = doc["odometry_reading"]["overall"]
    assert set(row) == {"odomnet", "odomnet_paper", "model_based", "wheel_encoder"}
    est = np.abs(p.signed_m)
    tc = true[moving] - true[moving].mean()
    assert row["odomnet"]["slope_all"] == pytest.approx(np.sum(est[moving] * tc) / np.sum(tc * tc), abs=1e-4)
    assert row["odomnet"]["slope_salient"] == pytest.approx(reading_slope(est[kept], true[kept]), abs=1e-4)
    assert row["odomnet"]["n_salient_moving"] == int(kept.sum())
    if standing.any():
        assert row["wheel_encoder"]["standstill_mean_cm"] == pytest.approx(
            100 * np.mean(np.abs(p.wheel_m[standing])), abs=1e-3)
    model = doc["displacement_rmse_cm"]["overall"]["model_based"]
    err = (p.reader_signed_m("model_based") - p.true_m)[p.valid]
    assert model["rmse_cm"] == pytest.approx(100 * np.sqrt(np.mean(err**2)), rel=1e-5)


def test_the_above_imu_we_line_counts_each_gpr_mode_and_the_ceiling_per_sequence_with_the_worst_excess():
    a = entry("a", "nsh_b", 100.0, {"imu_we": 0.5, "continuous": 0.55, "intermittent": 0.45, "oracle_gpr": 0.4})
    b = entry("b", "nsh_h", 100.0, {"imu_we": 0.2, "continuous": 0.21, "intermittent": 0.2, "oracle_gpr": None})
    line = above_imu_we_line({"sequences": [a, b]})
    assert line == ("Sequences whose final ATE is above IMU+WE's: continuous on 2 of 2 (by at most 10.0 %); "
                    "intermittent on 0 of 2; exact GPR (the ceiling) on 0 of 1.")
    assert above_imu_we_line({"sequences": [entry("c", "nsh_b", 1.0, {"imu_we": 0.5})]}) == ""


def test_the_steps_line_counts_every_run_and_where_final_is_worse_than_published():
    a = entry("a", "nsh_b", 100.0, {"imu_we": 0.5})
    a["ate_causal_m"] = {"imu_we": 0.4}
    a["lateral_steps"] = {"imu_we": {"final": {"max_lateral_step_m": 0.05, "steps_over_10cm": 0},
                                     "published": {"max_lateral_step_m": 0.3, "steps_over_10cm": 2}}}
    b = entry("b", "nsh_h", 100.0, {"imu_we": 0.3})
    b["lateral_steps"] = {"imu_we": {"final": {"max_lateral_step_m": 0.12, "steps_over_10cm": 1},
                                     "published": {"max_lateral_step_m": 0.2, "steps_over_10cm": 3}}}
    line = steps_line({"sequences": [a, b]})
    assert "final trajectory 1 (largest step 0.120 m), as published 5 (largest 0.300 m)" in line
    assert "in 1 of 2 runs" in line


def test_the_wheel_scale_table_is_the_mean_error_against_the_truth_as_read_and_per_mode():
    a = entry("a", "nsh_b", 100.0, {"imu_we": 0.5})
    a["wheel_scale"], a["wheel_scale_true"] = {"imu_we": 1.01, "continuous": 0.98}, 1.02  # read 1/1.02 - 1 short
    b = entry("b", "nsh_h", 100.0, {"imu_we": 0.3})
    b["wheel_scale"], b["wheel_scale_true"] = {"imu_we": 0.96}, 0.96
    real = entry("c", "nsh_h", 100.0, {"imu_we": 0.3})
    real["wheel_scale"], real["wheel_scale_true"] = {"imu_we": 1.0}, None  # no truth: left out
    table = wheel_scale_table([a, b, real])
    assert table["nsh_b"]["imu_we"] == pytest.approx(100 * (1 - 1.01 / 1.02), abs=1e-3)
    assert table["nsh_b"]["continuous"] == pytest.approx(100 * (1 - 0.98 / 1.02), abs=1e-3)
    assert table["nsh_h"] == {"as_read": pytest.approx(100 * (1 / 0.96 - 1), abs=1e-3), "imu_we": 0.0,
                              "continuous": None, "intermittent": None}
    assert table["overall"]["as_read"] == pytest.approx(50 * ((1 - 1 / 1.02) + (1 / 0.96 - 1)), abs=1e-3)
    line = wheel_scale_line({"wheel_scale_error_pct": table})
    assert line.startswith("The wheel's scale at the end of each run against the truth, mean |error|: as read 3.06 %")
    assert "IMU+WE 0.49 %" in line
    assert wheel_scale_table([real]) == {} and wheel_scale_line({"wheel_scale_error_pct": {}}) == ""


def test_a_file_of_another_format_is_refused(tmp_path):
    path = tmp_path / "results.json"
    path.write_text('{"format": "something else"}')
    with pytest.raises(ResultsError, match="not a gpr_eval.results/1 document"):
        load_results(path)


def test_the_markdown_of_an_imu_only_run_marks_missing_numbers():
    doc = {"sequences": [], "weighted_ate_m": {"overall": {"imu_we": 0.8, "continuous": None, "intermittent": None}},
           "ordering": ordering({"overall": {"imu_we": 0.8, "continuous": None, "intermittent": None}})}
    text = render_markdown(doc)
    assert "| IMU & Wheel Encoder | 0.800 | 0.743 |" in text
    assert "not decided" in text


def test_bootstrap_intervals_hold_the_weighted_ate_and_a_difference_that_never_changes_sign_excludes_0():
    entries = [entry(f"s{i}", site, 100.0 + 10 * i, {"imu_we": 0.5 + 0.05 * i, "continuous": 0.4 + 0.05 * i,
                                                     "intermittent": 0.4 + 0.05 * i + (0.02 if i % 2 else -0.02)})
               for i, site in enumerate(["gates_g", "gates_g", "gates_g", "nsh_b", "nsh_b", "nsh_b"])]
    ate, diff = intervals(entries)
    table = weighted_table(entries)
    for group in ("gates_g", "nsh_b", "overall"):
        for mode in MODES:
            lo, hi = ate[group][mode]
            assert lo <= table[group][mode] <= hi
        assert diff[group]["continuous-imu_we"] == [pytest.approx(-0.1), pytest.approx(-0.1)]  # every draw: -0.1
        lo, hi = diff[group]["intermittent-continuous"]
        assert lo < 0 < hi
    assert ate["overall"]["oracle_gpr"] is None and intervals(entries) == (ate, diff)  # seeded: the same again
    doc = {"weighted_ate_difference_interval_m": diff}
    assert "continuous − IMU+WE [-0.100, -0.100] m (excludes 0)" in difference_sentence(doc, "overall")
    assert "intermittent − continuous" in difference_sentence(doc, "overall")
    assert "(includes 0)" in difference_sentence(doc, "overall")


def _reading(name: str, true_m: np.ndarray, dist_m: np.ndarray, salient: np.ndarray):
    from types import SimpleNamespace

    n = true_m.size
    table = PairTable(pair_index=np.arange(n), t_prev_ns=np.arange(n), t_curr_ns=np.arange(n) + 1,
                      t_emit_ns=np.arange(n) + 2, dist_m=dist_m, variance_m2=np.full(n, 1e-4), sign=np.ones(n),
                      scores={"hvs": salient.astype(float)}, salient={"hvs": salient}, true_m=true_m,
                      wheel_m=true_m.copy(), valid=np.ones(n, bool))
    return SimpleNamespace(name=name, site="nsh_h", pairs=table)


def test_the_reader_summary_line_gives_a_reader_ten_per_cent_long_its_rmse_slope_and_scale_bias():
    true = np.linspace(0.1, 0.3, 40)
    kept = np.arange(40) % 2 == 0
    results = [_reading(name, true, 1.1 * true, kept) for name in ("a", "b")]
    lines = reader_summary_lines(results)
    assert [line.split()[0] for line in lines] == ["nsh_h", "overall"]
    rms_all, rms_kept = 10 * np.sqrt(np.mean(true**2)), 10 * np.sqrt(np.mean(true[kept] ** 2))  # cm: 10 % of it
    assert lines[1] == (f"  overall  all {rms_all:6.2f}  HVS-gated {rms_kept:5.2f}  slope 1.100  "
                        f"scale bias {10.0:5.2f} ({0.0:.2f})")


def test_the_signed_scale_bias_is_the_mean_of_the_sequences_biases_with_its_standard_error():
    true = np.linspace(0.1, 0.3, 40)
    kept = np.arange(40) % 2 == 0
    factors = [1.04, 0.98, 1.03]  # the sequences read 4 % long, 2 % short, 3 % long on the kept pairs
    results = [_reading(f"s{k}", true, f * true, kept) for k, f in enumerate(factors)]
    row = bias_table(results)["nsh_h"]
    biases = 100 * (np.array(factors) - 1)
    assert row["gpr_signed"] == pytest.approx(biases.mean(), abs=1e-3)  # +1.67 %, where the mean |bias| is 3 %
    assert row["gpr"] == pytest.approx(np.abs(biases).mean(), abs=1e-3)
    assert row["gpr_signed_se"] == pytest.approx(biases.std(ddof=1) / np.sqrt(3), abs=1e-3)
    assert bias_table(results[:1])["nsh_h"]["gpr_signed_se"] is None
