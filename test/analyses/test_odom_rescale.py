"""analyses/odom_rescale.py: its help (the gated rule too), and a clear refusal when the weights' validation
sequences are missing."""

from __future__ import annotations


def test_its_help_names_the_threshold_the_weights_and_the_output(run_analysis):
    result = run_analysis("odom_rescale", "--help")
    assert result.returncode == 0, result.stderr
    assert "usage: python analyses/odom_rescale.py" in result.stdout
    for option in ("--weights FILE", "--min-m M", "--gated", "--saliency-weights-dir DIR", "--data-dir DIR",
                   "--out FILE"):
        assert option in result.stdout


def test_weights_whose_validation_sequences_are_not_in_the_data_folder_are_one_line_and_exit_2(run_analysis, tmp_path):
    result = run_analysis("odom_rescale", "--data-dir", str(tmp_path), "--out", str(tmp_path / "w.pt"))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "odomnet.pt: 18 validation sequences not in" in lines[0], result.stderr
    assert "gpr-loc simulate --benchmark train" in lines[0]
    assert not (tmp_path / "w.pt").exists()
